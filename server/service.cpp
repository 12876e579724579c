#include "server/service.hpp"

#include <malloc.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <chrono>
#include <climits>
#include <random>
#include <sstream>
#include <thread>

#include "job/optimize.hpp"
#include "job/presets.hpp"
#include "job/report.hpp"
#include "job/work.hpp"
#include "job/workspace_map.hpp"
#include "server/events.hpp"
#include "server/job_request.hpp"
#include "server/metrics.hpp"
#include "server/routes.hpp"
// Last: httplib.h pulls in <resolv.h>, whose `_res` macro would break Eigen headers included after it.
#include "server/http_support.hpp"
#include "server/web_assets.hpp"

namespace cdpr::server {

using nlohmann::json;

namespace {

std::string new_id() {
  static std::mutex m;
  static std::mt19937_64 rng(std::random_device{}());
  std::lock_guard lock(m);
  char b[20];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(rng()));
  return b;
}

std::string fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  char b[20];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return b;
}
}  // namespace

Service::Service(ServiceOptions options)
    : options_(std::move(options)), store_(options_.data_dir), http_(new HttpServer),
      // Evaluation computes at nice 10, as the job threads do: request handlers preempt it at once.
      broker_(options_.threads, [] { setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10); },
              options_.remote),
      runner_(store_, broker_, options_.workers, options_.max_queue, [this](const std::string& id) { invalidate(id); }) {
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
  if (req.path.size() > kMaxPath) return refuse(414, "request path longer than " + std::to_string(kMaxPath) + " bytes");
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

void Service::on(const char* method, const char* path, Handler handler) {
  const Route& route = registered(method, path, false);
  const std::string pattern = route_pattern(route.path);
  httplib::Server& s = *http_;
  if (route.method == std::string_view("GET")) s.Get(pattern, std::move(handler));
  else if (route.method == std::string_view("POST")) s.Post(pattern, std::move(handler));
  else s.Delete(pattern, std::move(handler));
}

void Service::on_body(const char* method, const char* path, BodyHandler handler) {
  const Route& route = registered(method, path, true);
  http_->Post(route_pattern(route.path), [this, handler = std::move(handler)](const httplib::Request& req, httplib::Response& res,
                                                                               const httplib::ContentReader& reader) {
    std::string body;
    if (read_body(reader, options_.max_body, body, res)) handler(req, res, body);
  });
}

// The table's row for a handler about to be registered; each row gets exactly one (checked at the end
// of routes(), so a row without a handler cannot start).
const Route& Service::registered(const char* method, const char* path, bool body) {
  for (const Route& r : route_table())
    if (r.method == std::string_view(method) && r.path == std::string_view(path)) {
      if (r.body != body || !registered_.insert(&r).second)
        throw std::logic_error(std::string("route ") + method + " " + path + " registered twice or with the wrong body rule");
      return r;
    }
  throw std::logic_error(std::string("route ") + method + " " + path + " is not in the route table (server/routes.cpp)");
}

void Service::routes() {
  on("GET", "/healthz", [](const httplib::Request&, httplib::Response& res) { send_json(res, 200, {{"status", "ok"}}); });
  // The dashboard (web/, embedded by scripts/embed_web.cmake): / is its page, /assets/ its files.
  // ETag and no-cache: a browser revalidates, and a rebuilt binary's new assets are seen at once.
  auto serve_asset = [](const httplib::Request& req, httplib::Response& res, std::string_view path) {
    for (const WebAsset& a : web_assets()) {
      if (a.path != path) continue;
      res.set_header("ETag", std::string(a.etag));
      res.set_header("Cache-Control", "no-cache");
      res.set_header("X-Content-Type-Options", "nosniff");
      // Only our own files, never inside another site's frame (uPlot sets inline styles).
      res.set_header("Content-Security-Policy",
                     "default-src 'self'; img-src 'self' data:; style-src 'self' 'unsafe-inline'; frame-ancestors 'none'");
      res.set_header("X-Frame-Options", "DENY");
      if (req.get_header_value("If-None-Match") == a.etag) {
        res.status = 304;
        return;
      }
      res.status = 200;
      res.set_content(a.body.data(), a.body.size(), (std::string(a.content_type) + "; charset=utf-8").c_str());
      return;
    }
    send_error(res, 404, "", "no dashboard file " + printable_utf8(path));
  };
  on("GET", "/", [serve_asset](const httplib::Request& req, httplib::Response& res) { serve_asset(req, res, "/index.html"); });
  on("GET", "/assets/{file}", [serve_asset](const httplib::Request& req, httplib::Response& res) {
    std::string file = "/";  // (not "/" + …: GCC 12's -Wrestrict false positive, bug 105651)
    file += req.matches[1].str();
    serve_asset(req, res, file);  // an exact name of the table, or 404
  });
  on("GET", "/v1/presets", [](const httplib::Request&, httplib::Response& res) {  // the same as `cdpr-tune presets`
    json list = json::array();
    for (const FramePreset& p : frame_presets()) list.push_back(preset_json(p));
    send_json(res, 200, {{"presets", list}});
  });
  on("GET", "/openapi.json", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(openapi_document(), "application/json");
  });

  on_body("POST", "/v1/jobs", [this](const httplib::Request& req, httplib::Response& res, const std::string& text) {
    Request request;
    json body;
    try {
      body = parse_json_strict(text);
      request = read_request(body);
      parse_checked(request, options_.caps);  // the document, then its cost against the caps (job/work.hpp)
    } catch (const JobError& e) {
      send_error(res, 400, e.path(), e.what());
      return;
    }
    const std::string key = req.get_header_value("Idempotency-Key");
    const std::string hash = fnv1a(body.dump());
    // Two requests with one key at once (a double click): the second must find the first's job, not
    // race it to the store's UNIQUE key (a 500).
    std::unique_lock<std::mutex> submitting(submit_mutex_, std::defer_lock);
    if (!key.empty()) submitting.lock();
    if (!key.empty()) {
      std::string old_hash;
      if (const auto old = store_.find_by_idempotency_key(key, &old_hash)) {
        if (old_hash != hash) {
          send_error(res, 409, "", "Idempotency-Key \"" + key + "\" was used with a different body");
          return;
        }
        res.set_header("Location", "/v1/jobs/" + old->id);
        send_json(res, 200, resource(*old));
        return;
      }
    }
    if (runner_.queue_full()) {
      res.set_header("Retry-After", "10");
      send_error(res, 429, "", "the queue is full (" + std::to_string(options_.max_queue) + " jobs, --max-queue); retry later");
      return;
    }
    const JobRecord rec = store_.insert(new_id(), request.kind, body, key, hash, now_utc());
    runner_.enqueue(rec.id);
    res.set_header("Location", "/v1/jobs/" + rec.id);
    res.set_header("Retry-After", "1");
    send_json(res, 202, resource(rec));
  });

  on("GET", "/v1/jobs", [this](const httplib::Request& req, httplib::Response& res) {
    bool repeated = false;
    const std::optional<std::string> status = single_param(req, "status", res, repeated);
    if (repeated) return;
    const std::optional<JobStatus> filter = status ? parse_status(*status) : std::nullopt;
    if (status && !filter)
      return send_error(res, 400, "status", "expected one of " + status_list() + ", found \"" + printable_utf8(status->substr(0, 40)) + "\"");
    int page_size = 20;
    long long before = 0;
    if (const auto v = single_param(req, "page_size", res, repeated)) {
      const auto n = parse_whole(*v, 10);
      if (!n || *n < 1 || *n > 1000)
        return send_error(res, 400, "page_size", "expected an integer from 1 to 1000, found \"" + printable_utf8(v->substr(0, 40)) + "\"");
      page_size = static_cast<int>(*n);
    }
    if (repeated) return;
    if (const auto v = single_param(req, "page_token", res, repeated)) {
      const auto n = parse_whole(*v, 16);
      if (!n || *n < 1)
        return send_error(res, 400, "page_token", "expected the page_token of a next link, found \"" + printable_utf8(v->substr(0, 40)) + "\"");
      before = *n;
    }
    if (repeated) return;
    auto rows = store_.list(filter, before, page_size + 1);
    json jobs = json::array();
    for (std::size_t i = 0; i < rows.size() && static_cast<int>(i) < page_size; ++i) {
      json j = resource(rows[i]);
      j.erase("result");
      j.erase("document");
      jobs.push_back(j);
    }
    json body = {{"jobs", jobs}};
    if (static_cast<int>(rows.size()) > page_size) {
      char token[20];
      std::snprintf(token, sizeof token, "%llx", static_cast<unsigned long long>(rows[page_size - 1].seq));
      body["next"] = "/v1/jobs?page_size=" + std::to_string(page_size) + "&page_token=" + token +
                     (status ? "&status=" + *status : "");
    }
    send_json(res, 200, body);
  });

  on("GET", "/v1/jobs/{id}", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    std::string body;
    unsigned long long generation = 0;
    {
      std::lock_guard lock(cache_mutex_);
      if (auto it = resources_.find(id); it != resources_.end()) body = it->second.body, generation = it->second.generation;
    }
    if (body.empty()) {
      const auto job = store_.get(id);
      if (!job) return send_error(res, 404, "", "no job " + printable_utf8(id));
      body = resource(*job).dump(-1, ' ', false, json::error_handler_t::replace);
      // Cache only if the job did not change while we read it (else a stale copy could stick).
      std::lock_guard lock(cache_mutex_);
      Cached& c = resources_[id];
      if (c.generation == generation) c.body = body;
    }
    // Finished jobs carry "finished_at" with a value; only unfinished ones get Retry-After.
    if (body.find("\"finished_at\":null") != std::string::npos) res.set_header("Retry-After", "1");
    res.status = 200;
    res.set_content(body, "application/json");
  });

  on("GET", "/v1/jobs/{id}/convergence", [this](const httplib::Request& req, httplib::Response& res) {
    const auto job = store_.get(req.matches[1]);
    if (!job) return send_error(res, 404, "", "no job " + printable_utf8(req.matches[1].str()));
    const auto points = store_.convergence(job->id, 0);
    if (negotiate(req, {"application/json", "text/csv"}) == "text/csv") {
      std::ostringstream csv;
      write_curve_csv(csv, points);
      res.set_content(csv.str(), "text/csv");
      return;
    }
    send_json(res, 200, {{"id", job->id}, {"status", to_string(job->status)}, {"points", convergence_json(points)}});
  });

  on("GET", "/v1/jobs/{id}/events", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    if (!store_.get(id)) return send_error(res, 404, "", "no job " + printable_utf8(id));
    int after = 0;
    if (req.has_header("Last-Event-ID")) {
      const auto n = parse_whole(req.get_header_value("Last-Event-ID"), 10);
      if (!n || *n > INT_MAX) return send_error(res, 400, "Last-Event-ID", "expected the id of an earlier event (an iteration number)");
      after = static_cast<int>(*n);
    }
    // Each open stream holds a connection thread: past --max-streams a client is told to come back.
    if (++streams_ > options_.max_streams) {
      --streams_;
      res.set_header("Retry-After", "5");
      return send_error(res, 503, "", "too many open event streams (" + std::to_string(options_.max_streams) +
                                          ", --max-streams); retry later or poll GET /v1/jobs/" + id);
    }
    auto last = std::make_shared<int>(after);
    res.set_header("Cache-Control", "no-cache");
    res.set_chunked_content_provider("text/event-stream", [this, id, last](std::size_t, httplib::DataSink& sink) {
      // After ≤ 1 s of silence a call writes a keep-alive comment: a client that has gone is noticed
      // at that write, so its thread and stream slot come back within a second.
      for (int waited = 0; waited < 20 && !stopping_; ++waited) {
        bool done = false;
        std::string out;
        try {  // (outside cpp-httplib's try: an exception here would end the process)
          out = next_events(store_, id, *last, done);
        } catch (const std::exception&) {
          return false;  // a store error or an unreadable stored progress ends this stream alone
        }
        if (done) {
          if (!out.empty()) sink.write(out.data(), out.size());
          sink.done();
          return true;
        }
        if (!out.empty()) return sink.write(out.data(), out.size());
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      const std::string ping = ": keep-alive\n\n";
      return sink.write(ping.data(), ping.size());
    }, [this](bool) { --streams_; });
  });

  on("POST", "/v1/jobs/{id}:cancel", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    auto job = store_.get(id);
    if (!job) return send_error(res, 404, "", "no job " + printable_utf8(id));
    if (finished(job->status)) return send_error(res, 409, "", "job " + id + " has already " + to_string(job->status));
    runner_.cancel(id);
    const auto now = store_.get(id);  // (a concurrent DELETE may have removed it meanwhile)
    if (!now) return send_error(res, 404, "", "no job " + printable_utf8(id));
    send_json(res, 200, resource(*now));
  });

  on("DELETE", "/v1/jobs/{id}", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    const auto job = store_.get(id);
    if (!job) return send_error(res, 404, "", "no job " + printable_utf8(id));
    if (!finished(job->status))
      return send_error(res, 409, "", "job " + id + " is " + to_string(job->status) + "; cancel it first");
    store_.remove(id);
    invalidate(id);
    res.status = 204;
  });

  on_body("POST", "/v1/simulate", [this](const httplib::Request&, httplib::Response& res, const std::string& text) {
    json body;
    bool series = false;
    JobDocument job;
    try {
      body = parse_json_strict(text);
      if (body.is_object() && body.contains("series")) {
        if (!body["series"].is_boolean()) fail("series", "true or false", body["series"]);
        series = body["series"].get<bool>();
        body.erase("series");
      }
      job = parse_job_document(body);
    } catch (const JobError& e) {
      return send_error(res, 400, e.path(), e.what());
    }
    const long long K = job.model.simulation.steps();
    // A platform's step (its rollout and its 6-D workspace check) counts kPlatformSimulateCost.
    const long long weight = job.platform ? kPlatformSimulateCost : 1;
    const long long steps = saturating_mul(saturating_mul(saturating_mul(K, job.model.simulation.substeps),
                                                          static_cast<long long>(job.scenarios.size())), weight);
    if (steps > options_.max_simulate_steps)
      return send_error(res, 400, "simulation", "expected at most " + std::to_string(options_.max_simulate_steps) +
                                                    " steps × substeps × scenarios for a synchronous simulation" +
                                                    (job.platform ? " (a platform's step counts " + std::to_string(weight) + ")" : std::string()) +
                                                    ", found " + std::to_string(steps) + " (submit a job instead)");
    if (series && K + 1 > options_.max_series_samples)
      return send_error(res, 400, "series", "expected at most " + std::to_string(options_.max_series_samples) +
                                                " samples in a time series (--max-series-samples), found " +
                                                std::to_string(K + 1) + " (shorten simulation.duration or simulate from the CLI)");
    std::string answer;
    try {
      answer = simulate_text(job, series);  // the workspace check first (job/workspace_check.hpp)
    } catch (const JobError& e) {
      return send_error(res, 400, e.path(), e.what());
    }
    res.status = 200;
    res.set_content(answer, "application/json");
    malloc_trim(0);  // give the series' pages back to the system: repeated calls must not ratchet RSS up
  });

  on_body("POST", "/v1/workspace", [this](const httplib::Request& req, httplib::Response& res, const std::string& text) {
    WorkspaceMapOptions map_options;
    map_options.max_points = options_.max_workspace_points;
    std::string answer;
    const std::string_view type = negotiate(req, {"application/json", "text/csv", "image/svg+xml"});
    const bool csv = type == "text/csv", svg = type == "image/svg+xml";
    try {
      json body = parse_json_strict(text);
      if (body.is_object() && body.contains("grid")) {  // the map's own fields, then the job document
        map_options.step = read_number(body["grid"], "grid");
        body.erase("grid");
      }
      if (body.is_object() && body.contains("slices")) {
        map_options.slices = read_numbers(body["slices"], "slices", 0, 12);
        body.erase("slices");
      }
      map_options.validate("grid", "slices");
      const JobDocument job = parse_job_document(body);
      // The map samples the reference (the workspace check, the drawn path) at every control period.
      if (job.model.simulation.steps() > options_.max_simulate_steps)
        fail("simulation", "at most " + std::to_string(options_.max_simulate_steps) +
                               " control steps for a workspace map (duration / control_period; the CLI has no cap)",
             json(job.model.simulation.steps()));
      const WorkspaceMap map = workspace_map(job, map_options, "grid");
      if (csv) {
        std::ostringstream out;
        write_workspace_csv(out, map);
        answer = out.str();
      } else {
        answer = svg ? workspace_svg(job, map) : workspace_json(job, map).dump(-1, ' ', false, json::error_handler_t::replace);
      }
    } catch (const JobError& e) {
      return send_error(res, 400, e.path(), e.what());
    }
    res.status = 200;
    res.set_content(answer, csv ? "text/csv" : svg ? "image/svg+xml" : "application/json");
  });

  // The processes that evaluate: this one (rank 0) and, under mpirun, the other ranks, with what
  // each has done since the service started and, for a lost one, why.
  on("GET", "/v1/ranks", [this](const httplib::Request&, httplib::Response& res) {
    std::vector<opt::RankWork> ranks = per_rank_since(broker_.remote(), {}, broker_.threads(), broker_.thread_work());
    json list = per_rank_json(ranks);
    list[0]["pid"] = static_cast<long long>(getpid());
    send_json(res, 200, {{"ranks", list}});
  });

  on("GET", "/metrics", [this](const httplib::Request&, httplib::Response& res) {
    const ConnectionCounts connections = http_->connection_counts();
    const ServiceCounters counters{store_.count_by_status(), runner_.evaluations_total(), runner_.rollouts_total(),
                                   runner_.running_rates(), requests_.snapshot(), broker_.counts(), broker_.live(),
                                   broker_.remote() ? broker_.remote()->rank_work() : std::vector<opt::RankWork>{},
                                   connections.open, connections.evicted, connections.timed_out};
    res.set_content(prometheus_text(counters), "text/plain; version=0.0.4");
  });
  if (registered_.size() != route_table().size()) throw std::logic_error("a route of the table has no handler");

}

}  // namespace cdpr::server
