#include "server/http_support.hpp"

#include <algorithm>
#include <cctype>

namespace cdpr::server {

using nlohmann::json;

void send_json(httplib::Response& res, int status, const json& body) {
  res.status = status;
  // replace: a string that is not UTF-8 can never turn an answer into an exception (JobError and
  // the parser already keep messages valid; this is the last line of defence).
  res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& field, const std::string& message) {
  send_json(res, status, {{"error", {{"field", field.empty() ? json(nullptr) : json(field)}, {"message", message}}}});
}

// No regex: the metrics' label and the 405 check need this for any path, including ones no handler
// matches.
std::string route_of(const std::string& path) {
  static const std::string prefix = "/v1/jobs/";
  if (path.size() > kMaxPath) return "(long path)";
  if (path.rfind("/assets/", 0) == 0) return "/assets/{file}";
  if (path.compare(0, prefix.size(), prefix) != 0 || path.size() == prefix.size()) return path;
  const std::size_t end = path.find_first_of("/:", prefix.size());
  return "/v1/jobs/{id}" + (end == std::string::npos ? std::string() : path.substr(end));
}

std::string allowed_methods(const std::string& path) {
  const std::string route = route_of(path);
  if (route == "/healthz" || route == "/metrics" || route == "/openapi.json" || route == "/v1/jobs/{id}/convergence" ||
      route == "/v1/jobs/{id}/events" || route == "/v1/presets" || route == "/" || route == "/assets/{file}")
    return "GET";
  if (route == "/v1/jobs") return "GET, POST";
  if (route == "/v1/jobs/{id}") return "GET, DELETE";
  if (route == "/v1/jobs/{id}:cancel" || route == "/v1/simulate" || route == "/v1/workspace") return "POST";
  return "";
}

std::optional<long long> parse_whole(const std::string& text, int base) {
  if (text.empty() || text.size() > 15) return std::nullopt;
  for (char c : text)
    if (!(base == 16 ? std::isxdigit(static_cast<unsigned char>(c)) : std::isdigit(static_cast<unsigned char>(c))))
      return std::nullopt;
  return std::stoll(text, nullptr, base);
}

bool read_body(const httplib::ContentReader& reader, std::size_t max, std::string& body, httplib::Response& res) {
  bool too_large = false;
  const bool ok = reader([&](const char* data, std::size_t length) {
    if (length > max - std::min(max, body.size())) return !(too_large = true);
    body.append(data, length);
    return true;
  });
  if (ok && !too_large) return true;
  too_large = too_large || res.status == 413;  // cpp-httplib's own check of a Content-Length
  res.set_header("Connection", "close");
  send_error(res, too_large ? 413 : 400, "", too_large ? "request body too large (--max-body " + std::to_string(max) + " bytes)"
                                                       : "the request body could not be read");
  return false;
}

void ConnectionPool::enqueue(std::function<void()> fn) {
  {
    std::lock_guard lock(mutex_);
    jobs_.push_back(std::move(fn));
    if (idle_ < jobs_.size() && threads_.size() < max_) threads_.emplace_back([this] { work(); });
  }
  wake_.notify_one();
}

void ConnectionPool::shutdown() {
  {
    std::lock_guard lock(mutex_);
    shutdown_ = true;
  }
  wake_.notify_all();
  for (auto& t : threads_) t.join();  // enqueue() is not called any more: the listener has stopped
}

void ConnectionPool::work() {
  std::unique_lock lock(mutex_);
  while (true) {
    ++idle_;
    wake_.wait(lock, [this] { return shutdown_ || !jobs_.empty(); });
    --idle_;
    if (jobs_.empty()) return;  // shutting down, nothing left
    auto fn = std::move(jobs_.front());
    jobs_.pop_front();
    lock.unlock();
    fn();
    lock.lock();
  }
}

namespace {

// A connection in memory: reads the request's bytes, collects the answer's. Writable for a bounded
// number of writes, so a streamed answer (events) ends after its first chunk.
class MemoryStream : public httplib::Stream {
 public:
  explicit MemoryStream(std::string_view in) : in_(in) {}
  bool is_readable() const override { return true; }
  bool is_writable() const override { return writes_ < 16; }
  ssize_t read(char* p, std::size_t n) override {
    n = std::min(n, in_.size() - at_);
    std::copy_n(in_.data() + at_, n, p);
    at_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* p, std::size_t n) override {
    ++writes_;
    out_.append(p, n);
    return static_cast<ssize_t>(n);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override { ip = "127.0.0.1", port = 0; }
  void get_local_ip_and_port(std::string& ip, int& port) const override { ip = "127.0.0.1", port = 0; }
  socket_t socket() const override { return INVALID_SOCKET; }
  std::string out_;

 private:
  std::string_view in_;
  std::size_t at_ = 0;
  int writes_ = 0;
};

}  // namespace

std::string answer_raw(HttpServer& server, std::string_view request) {
  MemoryStream stream(request);
  bool closed = false;
  server.process_request(stream, true, closed, [](httplib::Request&) {});
  return std::move(stream.out_);
}

}  // namespace cdpr::server
