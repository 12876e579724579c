#include "server/http_support.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <cctype>
#include <cstring>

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

std::optional<long long> parse_whole(const std::string& text, int base) {
  if (text.empty() || text.size() > 15) return std::nullopt;
  for (char c : text)
    if (!(base == 16 ? std::isxdigit(static_cast<unsigned char>(c)) : std::isdigit(static_cast<unsigned char>(c))))
      return std::nullopt;
  return std::stoll(text, nullptr, base);
}

std::optional<std::string> single_param(const httplib::Request& req, const std::string& name, httplib::Response& res,
                                        bool& repeated) {
  repeated = req.get_param_value_count(name.c_str()) > 1;
  if (repeated) {
    send_error(res, 400, name, "expected " + name + " once, found it " + std::to_string(req.get_param_value_count(name.c_str())) + " times");
    return std::nullopt;
  }
  if (!req.has_param(name.c_str())) return std::nullopt;
  return req.get_param_value(name.c_str());
}

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

}  // namespace

std::string_view negotiate(const httplib::Request& req, std::initializer_list<std::string_view> offers) {
  const std::string accept = req.get_header_value("Accept");
  std::string_view best = *offers.begin();
  if (trim(accept).empty()) return best;
  // The q of an offer: that of the most specific range that matches it (type/sub, type/*, */*).
  double best_q = 0;
  for (std::string_view offer : offers) {
    const std::string o = lower(offer);
    const std::string type = o.substr(0, o.find('/'));
    double q = -1;
    int specificity = -1;
    std::string_view rest = accept;
    while (!rest.empty()) {
      const std::size_t comma = rest.find(',');
      std::string_view item = rest.substr(0, comma);
      rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 1);
      const std::size_t semi = item.find(';');
      const std::string range = lower(trim(item.substr(0, semi)));
      double item_q = 1;
      for (std::string_view params = semi == std::string_view::npos ? "" : item.substr(semi + 1); !params.empty();) {
        const std::size_t next = params.find(';');
        const std::string p = lower(trim(params.substr(0, next)));
        params = next == std::string_view::npos ? std::string_view() : params.substr(next + 1);
        if (p.rfind("q=", 0) == 0) item_q = std::strtod(p.c_str() + 2, nullptr);
      }
      const int s = range == o ? 2 : range == type + "/*" ? 1 : range == "*/*" ? 0 : -1;
      if (s > specificity) specificity = s, q = item_q;
    }
    if (q > best_q) best_q = q, best = offer;
  }
  return best;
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
  if (too_large) send_error(res, 413, "", "request body too large (--max-body " + std::to_string(max) + " bytes)");
  else if (request_timed_out()) send_error(res, 408, "", "the request body did not arrive within the request deadline (--request-timeout)");
  else send_error(res, 400, "", "the request body could not be read");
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

namespace {

using Clock = std::chrono::steady_clock;

// What the connection loop and the handlers on its thread tell each other (one connection a thread).
thread_local bool t_close_after = false;
thread_local bool t_timed_out = false;

// poll() for `events` for up to `ms` milliseconds (EINTR retried).
bool wait_for(socket_t sock, short events, int ms) {
  pollfd p{sock, events, 0};
  int r;
  while ((r = ::poll(&p, 1, std::max(ms, 0))) < 0 && errno == EINTR) {
  }
  return r > 0;
}

// A connection's socket as cpp-httplib's Stream: buffered reads under the request's deadline,
// writes that need only a writable socket (an answer reaches a client that shut its write side),
// and is_writable() — which only streamed answers ask — false once the client has gone.
class SocketConnection final : public httplib::Stream {
 public:
  SocketConnection(socket_t sock, int read_ms, int write_ms) : sock_(sock), read_ms_(read_ms), write_ms_(write_ms) {}
  void start_request(Clock::time_point deadline) { deadline_ = deadline; }
  bool buffered() const { return at_ < end_; }

  bool is_readable() const override { return buffered() || wait_for(sock_, POLLIN, read_ms_); }
  bool is_writable() const override {
    if (!wait_for(sock_, POLLOUT, write_ms_)) return false;
    char c;
    const ssize_t n = ::recv(sock_, &c, 1, MSG_PEEK | MSG_DONTWAIT);  // 0: the client closed
    return n > 0 || (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK));
  }
  ssize_t read(char* p, std::size_t n) override {
    if (!buffered()) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline_ - Clock::now()).count();
      if (left <= 0) return fail_timed_out();
      if (!wait_for(sock_, POLLIN, static_cast<int>(std::min<long long>(read_ms_, left))))
        return Clock::now() >= deadline_ ? fail_timed_out() : -1;
      const ssize_t got = ::recv(sock_, buffer_, sizeof buffer_, 0);
      if (got <= 0) return got;
      at_ = 0, end_ = static_cast<std::size_t>(got);
    }
    n = std::min(n, end_ - at_);
    std::memcpy(p, buffer_ + at_, n);
    at_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* p, std::size_t n) override {
    if (!wait_for(sock_, POLLOUT, write_ms_)) return -1;
    return ::send(sock_, p, n, MSG_NOSIGNAL);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override { address(::getpeername, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { address(::getsockname, ip, port); }
  socket_t socket() const override { return sock_; }

 private:
  ssize_t fail_timed_out() {
    t_timed_out = true;
    return -1;
  }
  void address(int (*get)(int, sockaddr*, socklen_t*), std::string& ip, int& port) const {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    ip.clear(), port = 0;
    if (get(sock_, reinterpret_cast<sockaddr*>(&a), &len) != 0) return;
    char text[INET6_ADDRSTRLEN] = {0};
    if (a.ss_family == AF_INET) {
      const auto* v4 = reinterpret_cast<const sockaddr_in*>(&a);
      inet_ntop(AF_INET, &v4->sin_addr, text, sizeof text), port = ntohs(v4->sin_port);
    } else if (a.ss_family == AF_INET6) {
      const auto* v6 = reinterpret_cast<const sockaddr_in6*>(&a);
      inet_ntop(AF_INET6, &v6->sin6_addr, text, sizeof text), port = ntohs(v6->sin6_port);
    }
    ip = text;
  }

  socket_t sock_;
  int read_ms_, write_ms_;
  Clock::time_point deadline_ = Clock::time_point::max();
  char buffer_[4096];
  std::size_t at_ = 0, end_ = 0;
};

}  // namespace

void close_after_response() { t_close_after = true; }
bool request_timed_out() { return t_timed_out; }

ConnectionCounts HttpServer::connection_counts() {
  std::lock_guard lock(connections_mutex_);
  ConnectionCounts c = counts_;
  c.open = static_cast<long long>(connections_.size());
  return c;
}

bool HttpServer::process_and_close_socket(socket_t sock) {
  std::list<Open>::iterator self;
  {
    std::lock_guard lock(connections_mutex_);
    self = connections_.insert(connections_.end(), Open{sock, true, Clock::now()});
    if (connections_.size() > limits_.max_connections) {
      // Over the cap: the one that has waited longest for a request goes (its thread wakes at once).
      auto oldest = connections_.end();
      for (auto it = connections_.begin(); it != self; ++it)
        if (it->waiting && (oldest == connections_.end() || it->since < oldest->since)) oldest = it;
      if (oldest != connections_.end()) {
        ::shutdown(oldest->sock, SHUT_RDWR);
        oldest->waiting = false;  // (not chosen twice)
        ++counts_.evicted;
      }
    }
  }
  auto set_waiting = [&](bool waiting) {
    std::lock_guard lock(connections_mutex_);
    self->waiting = waiting;
    self->since = Clock::now();
  };
  const auto ms = [](time_t s, time_t us) { return static_cast<int>(s * 1000 + us / 1000); };
  SocketConnection stream(sock, ms(read_timeout_sec_, read_timeout_usec_), ms(write_timeout_sec_, write_timeout_usec_));
  const auto request_timeout = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(limits_.request_timeout_s));
  bool ok = false;
  for (std::size_t count = keep_alive_max_count_; count > 0; --count) {
    // The wait for the next request: in slices, so a stopping server is noticed.
    const auto idle_until = Clock::now() + std::chrono::seconds(keep_alive_timeout_sec_);
    bool ready = stream.buffered();
    while (!ready && svr_sock_ != INVALID_SOCKET && Clock::now() < idle_until) ready = wait_for(sock, POLLIN, 100);
    if (!ready || svr_sock_ == INVALID_SOCKET) break;
    stream.start_request(Clock::now() + request_timeout);
    t_close_after = t_timed_out = false;
    bool closed = false;
    ok = process_request(stream, count == 1, closed, [&](httplib::Request& req) {
      set_waiting(false);  // headers read: it is being answered now
      // RFC 9112 §6.3: neither Content-Length nor Transfer-Encoding means no body.
      if (!req.has_header("Content-Length") && !req.has_header("Transfer-Encoding")) req.set_header("Content-Length", "0");
    });
    if (t_timed_out) {
      std::lock_guard lock(connections_mutex_);
      ++counts_.timed_out;
    }
    if (!ok || closed || t_close_after || t_timed_out) break;
    set_waiting(true);
  }
  std::lock_guard lock(connections_mutex_);  // closed under the lock: an eviction never meets a reused descriptor
  ::shutdown(sock, SHUT_RDWR);
  ::close(sock);
  connections_.erase(self);
  return ok;
}

std::string answer_raw(HttpServer& server, std::string_view request) {
  MemoryStream stream(request);
  bool closed = false;
  server.process_request(stream, true, closed, [](httplib::Request&) {});
  return std::move(stream.out_);
}

}  // namespace cdpr::server
