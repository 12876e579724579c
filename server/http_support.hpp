#pragma once
// The service's HTTP plumbing, which knows nothing of jobs: cpp-httplib's server with its request
// processing callable, JSON answers and errors, route templates for any path (405, metrics labels),
// strict query numbers, bodies read to a cap (chunked ones too), a connection pool that grows, and
// an in-memory connection (the fuzz target's).
// Include it last: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen headers after it.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <httplib.h>

namespace cdpr::server {

class HttpServer : public httplib::Server {
 public:
  using httplib::Server::process_request;
};

/// A JSON answer; strings that are not UTF-8 are replaced, never thrown on.
void send_json(httplib::Response& res, int status, const nlohmann::json& body);
/// {"error": {"field": <JSON path or null>, "message"}}.
void send_error(httplib::Response& res, int status, const std::string& field, const std::string& message);

/// Longest request path routed. Job ids are 16 hex digits, so every route's path is under 64 bytes;
/// cpp-httplib 0.11 matches routes with std::regex, whose matcher recurses once per character, so
/// this cap is also what bounds that recursion (an 8 000-character path overflowed a thread's stack).
inline constexpr std::size_t kMaxPath = 256;

/// The route template of a path ("/v1/jobs/{id}/events"), by plain string comparison.
std::string route_of(const std::string& path);
/// The methods a route answers (for 405 and its Allow header); empty for an unknown path.
std::string allowed_methods(const std::string& path);
/// A whole decimal (base 10) or hexadecimal (16) number, every character a digit; else nullopt.
std::optional<long long> parse_whole(const std::string& text, int base);
/// Reads a request body through cpp-httplib's content reader, stopping at `max` bytes. The library
/// applies its payload limit to a Content-Length only; a chunked body would otherwise be read whole.
/// False: the body is larger than `max` (413 sent, connection closed) or the read failed (400).
bool read_body(const httplib::ContentReader& reader, std::size_t max, std::string& body, httplib::Response& res);

/// A thread pool for cpp-httplib's connections that grows as connections arrive, up to `max`
/// threads. Each connection holds a thread while it is open (cpp-httplib 0.11 is thread-per-
/// connection), so a fixed pool lets idle or streaming clients starve everyone else, /healthz too;
/// threads that are never needed are never started. Beyond `max` connections wait in the queue.
class ConnectionPool : public httplib::TaskQueue {
 public:
  explicit ConnectionPool(std::size_t max) : max_(max < 1 ? 1 : max) {}
  void enqueue(std::function<void()> fn) override;
  void shutdown() override;

 private:
  void work();

  const std::size_t max_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> jobs_;
  std::vector<std::thread> threads_;
  std::size_t idle_ = 0;
  bool shutdown_ = false;
};

/// Answers one raw HTTP/1.1 request as a connection would, on an in-memory connection: the answer's
/// bytes. A streamed answer is cut after a few writes.
std::string answer_raw(HttpServer& server, std::string_view request);

}  // namespace cdpr::server
