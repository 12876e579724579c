#include "server/service.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "server/job_request.hpp"
#include "server/routes.hpp"
// Last: httplib.h pulls in <resolv.h>, whose `_res` macro would break Eigen headers included after it.
#include "server/http_support.hpp"

namespace cdpr::server {

using nlohmann::json;

Service::Service(ServiceOptions options)
    : options_(std::move(options)), store_(options_.data_dir), http_(new HttpServer),
      // Evaluation computes at nice 10, as the job threads do: request handlers preempt it at once.
      broker_(options_.threads, [] { setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10); },
              options_.remote),
      runner_(store_, broker_, options_.workers, options_.max_queue, options_.max_candidates, [this](const std::string& id) { invalidate(id); }) {
  runner_.recover();
  configure();
  routes();
}

Service::~Service() { stop(); }

int Service::bind() {
  // cpp-httplib's library listens with a backlog of 5; 200 clients connecting at once would see SYNs
  // dropped and 1 s retries. Keep its socket options (SO_REUSEADDR) and raise the backlog afterwards.
  http_->set_socket_options([this](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<const char*>(&yes), sizeof yes);
    listen_socket_ = sock;
  });
  int port = options_.port;
  if (options_.port == 0) port = http_->bind_to_any_port(options_.host);
  else if (!http_->bind_to_port(options_.host, options_.port)) port = -1;
  if (port < 0) throw std::runtime_error("cannot listen on " + options_.host + ":" + std::to_string(options_.port));
  if (listen_socket_ >= 0) ::listen(listen_socket_, SOMAXCONN);
  return port;
}

void Service::run() {
  runner_.start();
  http_->listen_after_bind();
}

void Service::stop() {
  if (stopping_.exchange(true)) return;
  http_->stop();
  runner_.stop();
}

std::string Service::handle_raw(std::string_view request) { return answer_raw(*http_, request); }

void Service::invalidate(const std::string& id) {
  unsigned long long generation;
  {
    std::lock_guard lock(cache_mutex_);
    Cached& c = resources_[id];
    generation = ++c.generation;
    c.body.clear();
  }
  const auto job = store_.get(id);
  std::lock_guard lock(cache_mutex_);
  if (!job) {
    resources_.erase(id);
    return;
  }
  Cached& c = resources_[id];
  if (c.generation == generation) c.body = resource(*job).dump(-1, ' ', false, json::error_handler_t::replace);
}

namespace {

// RFC 7235: the scheme is case-insensitive; the token is compared in time independent of where it
// differs (no byte-by-byte timing oracle for the secret).
bool bearer_matches(const std::string& header, const std::string& token) {
  constexpr std::string_view scheme = "bearer ";
  if (header.size() < scheme.size()) return false;
  for (std::size_t i = 0; i < scheme.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(header[i])) != scheme[i]) return false;
  const std::string_view given = std::string_view(header).substr(scheme.size());
  unsigned char diff = given.size() == token.size() ? 0 : 1;
  for (std::size_t i = 0; i < token.size(); ++i) diff |= static_cast<unsigned char>(token[i] ^ (i < given.size() ? given[i] : 0));
  return diff == 0;
}

// The body a request announces: a Content-Length (nullopt if it is not a number) or chunked (-1).
std::optional<long long> announced_body(const httplib::Request& req) {
  if (req.has_header("Transfer-Encoding")) return -1;
  if (!req.has_header("Content-Length")) return 0;
  return parse_whole(req.get_header_value("Content-Length"), 10);
}

}  // namespace

// Before any body is read, authentication or a handler runs: the path's length, the body's size,
// the route and method, the token, and a body where the route reads none. Every refusal here leaves
// the body unread, so it closes the connection.
bool Service::admit(const httplib::Request& req, httplib::Response& res) {
  const auto refuse = [&](int status, const std::string& message) {
    res.set_header("Connection", "close");
    send_error(res, status, "", message);
    return true;
  };
  // (appended, not "…" + std::to_string(…): GCC 12's -Warray-bounds false positive on the insert)
  if (req.path.size() > kMaxPath) return refuse(414, std::string("request path longer than ").append(std::to_string(kMaxPath)).append(" bytes"));
  const std::optional<long long> body = announced_body(req);
  if (!body) return refuse(400, "expected a Content-Length of digits, found \"" + printable_utf8(req.get_header_value("Content-Length").substr(0, 40)) + "\"");
  if (*body > static_cast<long long>(options_.max_body))
    return refuse(413, "request body too large (--max-body " + std::to_string(options_.max_body) + " bytes)");
  const Route* route = find_route(req.method == "HEAD" ? "GET" : req.method, req.path);
  // Without the token only the open routes answer: anything else, a path no route has included, is
  // a 401 (what exists is not told to whoever has no token).
  if (!options_.token.empty() && !(route && route->open) && !bearer_matches(req.get_header_value("Authorization"), options_.token)) {
    res.set_header("WWW-Authenticate", "Bearer");
    if (*body != 0) res.set_header("Connection", "close");
    send_error(res, 401, "", "missing or wrong bearer token (Authorization: Bearer <token>)");
    return true;
  }
  if (!route) {
    const std::string allow = allowed_methods(req.path);
    if (allow.empty()) return refuse(404, "no route " + req.method + " " + printable_utf8(req.path));
    res.set_header("Allow", allow);
    return refuse(405, route_of(req.path) + " answers " + allow + ", not " + req.method);
  }
  // A route that reads no body: cpp-httplib reads a POST's or DELETE's (a Content-Length is held to
  // --max-body above, but a chunked body it would read whole, whatever its size) and never a GET's,
  // whose body would then be parsed as the next request on the connection.
  if (*body != 0 && !route->body && (*body < 0 || req.method == "GET" || req.method == "HEAD"))
    return refuse(413, std::string(route->method) + " " + route->path + " takes no request body");
  return false;
}

void Service::configure() {
  httplib::Server& s = *http_;
  const int pool = std::max(4, options_.http_threads);
  s.new_task_queue = [pool] { return new ConnectionPool(static_cast<std::size_t>(pool)); };
  ConnectionLimits limits;
  limits.request_timeout_s = options_.request_timeout_s;
  limits.max_connections = static_cast<std::size_t>(options_.connection_cap());
  http_->set_connection_limits(limits);
  s.set_tcp_nodelay(true);  // no Nagle: a response's headers and body must not wait for a delayed ACK
  s.set_payload_max_length(options_.max_body);
  s.set_keep_alive_max_count(1000);
  s.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    return admit(req, res) ? httplib::Server::HandlerResponse::Handled : httplib::Server::HandlerResponse::Unhandled;
  });
  // No request, however malformed, escapes as a crash: every handler's exception becomes a 500.
  s.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    std::string what = "internal error";
    try {
      std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what += std::string(": ") + e.what();
    } catch (...) {
    }
    send_error(res, 500, "", printable_utf8(what));
  });
  s.set_error_handler([](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return;
    if (res.status == 413) send_error(res, 413, "", "request body too large");
    else send_error(res, res.status, "", "HTTP " + std::to_string(res.status));
  });
  s.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    // Labels from fixed lists only: the route table's templates, and HTTP's methods (cpp-httplib
    // sets an unparsed request line's first word as the method: any other word is "(other)").
    static constexpr std::string_view kMethods[] = {"GET", "HEAD", "POST", "PUT", "DELETE", "OPTIONS", "PATCH", "CONNECT", "TRACE"};
    const bool known = std::find(std::begin(kMethods), std::end(kMethods), req.method) != std::end(kMethods);
    requests_.count(known ? req.method : "(other)", route_of(req.path), res.status);
    if (res.get_header_value("Connection") == "close") close_after_response();
  });
}

// Every row of the route table with its handler: a body route's handler gets the body read to
// --max-body (a chunked one too), every other's an empty one.
void Service::routes() {
  httplib::Server& s = *http_;
  for (const Route& r : route_table()) {
    const std::string pattern = route_pattern(r.path);
    const std::string_view method = r.method;
    if (r.body) {
      if (method != "POST") throw std::logic_error(std::string("route ") + r.method + " " + r.path + ": only a POST reads a body");
      s.Post(pattern, [this, &r](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
        std::string body;
        if (read_body(reader, options_.max_body, body, res)) (this->*r.handler)(req, res, body);
      });
      continue;
    }
    auto handler = [this, &r](const httplib::Request& req, httplib::Response& res) {
      static const std::string none;
      (this->*r.handler)(req, res, none);
    };
    if (method == "GET") s.Get(pattern, handler);
    else if (method == "POST") s.Post(pattern, handler);
    else if (method == "DELETE") s.Delete(pattern, handler);
    else throw std::logic_error(std::string("route ") + r.method + " " + r.path + ": no such method");
  }
}

}  // namespace cdpr::server
