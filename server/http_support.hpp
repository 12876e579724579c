#pragma once
// The service's HTTP plumbing, which knows nothing of jobs: cpp-httplib's server with its own
// connection loop (a deadline per request, a cap on open connections, answers that reach half-closed
// clients), JSON answers and errors, strict query values, bodies read to a cap (chunked ones too), a
// connection pool that grows, and an in-memory connection (the fuzz target's).
// Include it last: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen headers after it.
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <list>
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

/// What a connection may take (ServiceOptions sets them from `serve` flags).
struct ConnectionLimits {
  /// A request's headers and body together, from its first byte; then it is closed (with a 400 if
  /// its headers were cut, a 408 if its body was). (cpp-httplib's own timeout is per read: a byte
  /// every 4 s held a thread for ever.)
  double request_timeout_s = 30;
  /// Connections open at once; one more closes the one that has waited longest for its next
  /// request (never one being answered), so idle and slow clients cannot keep anyone out.
  std::size_t max_connections = 1000;
};

/// Connections and what became of them, for /metrics.
struct ConnectionCounts {
  long long open = 0, evicted = 0, timed_out = 0;
};

/// cpp-httplib's server with its request processing callable and its own connection loop
/// (process_and_close_socket): the request deadline and the connection cap of ConnectionLimits; a
/// request without Content-Length or Transfer-Encoding has no body (RFC 9112 §6.3; cpp-httplib
/// 0.11 read such a POST until the client closed: `curl -X POST` waited 5 s for a 400); and an
/// answer reaches a client that has shut its write side (cpp-httplib took the end of its input for
/// a closed connection and wrote nothing).
class HttpServer : public httplib::Server {
 public:
  using httplib::Server::process_request;
  void set_connection_limits(const ConnectionLimits& limits) { limits_ = limits; }
  ConnectionCounts connection_counts();

 private:
  bool process_and_close_socket(socket_t sock) override;

  struct Open {
    socket_t sock;
    bool waiting;  // for its next request's headers (evictable), not being answered
    std::chrono::steady_clock::time_point since;
  };
  ConnectionLimits limits_;
  std::mutex connections_mutex_;
  std::list<Open> connections_;
  ConnectionCounts counts_;
};

/// Ends the current connection once this answer is written (its request's body was not read).
void close_after_response();
/// Whether the current request ran out of its deadline (a read then failed: 408, not 400).
bool request_timed_out();

/// A JSON answer; strings that are not UTF-8 are replaced, never thrown on.
void send_json(httplib::Response& res, int status, const nlohmann::json& body);
/// {"error": {"field": <JSON path or null>, "message"}}.
void send_error(httplib::Response& res, int status, const std::string& field, const std::string& message);

/// Longest request path routed. Job ids are 16 hex digits, so every route's path is under 64 bytes;
/// cpp-httplib 0.11 matches routes with std::regex, whose matcher recurses once per character, so
/// this cap is also what bounds that recursion (an 8 000-character path overflowed a thread's stack).
inline constexpr std::size_t kMaxPath = 256;

/// A whole decimal (base 10) or hexadecimal (16) number, every character a digit; else nullopt.
std::optional<long long> parse_whole(const std::string& text, int base);
/// The query parameter `name`: nullopt if absent; an error answered (400 naming it) and nullopt if
/// it is given more than once (`?status=a&status=b`: which one would count?). `repeated` tells.
std::optional<std::string> single_param(const httplib::Request& req, const std::string& name, httplib::Response& res,
                                        bool& repeated);
/// Of `offers` (media types, the first the default), the one the request's Accept prefers: the
/// highest q (RFC 9110 §12.5.1; "*/*" and "text/*" count, names case-insensitive), ties to the
/// earlier offer; with no Accept, or none acceptable, the first.
std::string_view negotiate(const httplib::Request& req, std::initializer_list<std::string_view> offers);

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
