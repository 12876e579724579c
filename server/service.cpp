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
#include "job/workspace_map.hpp"
#include "server/events.hpp"
#include "server/job_request.hpp"
#include "server/metrics.hpp"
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
  if (c.generation == generation) c.body = resource(*job).dump();
}

void Service::routes() {
  httplib::Server& s = *http_;
  const int pool = std::max(4, options_.http_threads);
  s.new_task_queue = [pool] { return new ConnectionPool(static_cast<std::size_t>(pool)); };
  s.set_tcp_nodelay(true);  // no Nagle: a response's headers and body must not wait for a delayed ACK
  s.set_payload_max_length(options_.max_body);
  s.set_keep_alive_max_count(1000);
  s.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    if (req.path.size() > kMaxPath) {
      res.set_header("Connection", "close");  // its body (if any) is not read
      send_error(res, 414, "", "request path longer than " + std::to_string(kMaxPath) + " bytes");
      return httplib::Server::HandlerResponse::Handled;
    }
    // The dashboard's page and assets load without the token: the page asks for it (web/src/api.js).
    const bool open = req.path == "/healthz" || req.path == "/" || req.path.rfind("/assets/", 0) == 0;
    if (options_.token.empty() || open) return httplib::Server::HandlerResponse::Unhandled;
    if (req.get_header_value("Authorization") == "Bearer " + options_.token) return httplib::Server::HandlerResponse::Unhandled;
    res.set_header("WWW-Authenticate", "Bearer");
    send_error(res, 401, "", "missing or wrong bearer token (Authorization: Bearer <token>)");
    return httplib::Server::HandlerResponse::Handled;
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
    send_error(res, 500, "", what);
  });
  s.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    const std::string allow = res.status == 404 ? allowed_methods(req.path) : "";
    if (res.status == 413) send_error(res, 413, "", "request body too large");
    else if (!allow.empty()) {
      res.set_header("Allow", allow);
      send_error(res, 405, "", route_of(req.path) + " answers " + allow + ", not " + req.method);
    } else if (res.status == 404) send_error(res, 404, "", "no route " + req.method + " " + printable_utf8(req.path));
    else send_error(res, res.status, "", "HTTP " + std::to_string(res.status));
  });
  s.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    requests_.count(req.method, route_of(req.path), res.status);
  });

  s.Get("/healthz", [](const httplib::Request&, httplib::Response& res) { send_json(res, 200, {{"status", "ok"}}); });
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
  s.Get("/", [serve_asset](const httplib::Request& req, httplib::Response& res) { serve_asset(req, res, "/index.html"); });
  s.Get(R"(/assets/(.*))", [serve_asset](const httplib::Request& req, httplib::Response& res) {
    std::string file = "/";  // (not "/" + …: GCC 12's -Wrestrict false positive, bug 105651)
    file += req.matches[1].str();
    serve_asset(req, res, file);  // an exact name of the table, or 404
  });
  s.Get("/v1/presets", [](const httplib::Request&, httplib::Response& res) {  // the same as `cdpr-tune presets`
    json list = json::array();
    for (const FramePreset& p : frame_presets()) list.push_back(preset_json(p));
    send_json(res, 200, {{"presets", list}});
  });
  s.Get("/openapi.json", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(openapi_document(), "application/json");
  });

  s.Post("/v1/jobs", [this](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
    std::string text;
    if (!read_body(reader, options_.max_body, text, res)) return;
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

  s.Get("/v1/jobs", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string status = req.get_param_value("status");
    const std::optional<JobStatus> filter = parse_status(status);
    if (!status.empty() && !filter) {
      send_error(res, 400, "status", "expected one of " + status_list() + ", found \"" + printable_utf8(status.substr(0, 40)) + "\"");
      return;
    }
    int page_size = 20;
    long long before = 0;
    if (req.has_param("page_size")) {
      const std::string v = req.get_param_value("page_size");
      const auto n = parse_whole(v, 10);
      if (!n || *n < 1 || *n > 1000)
        return send_error(res, 400, "page_size", "expected an integer from 1 to 1000, found \"" + printable_utf8(v.substr(0, 40)) + "\"");
      page_size = static_cast<int>(*n);
    }
    if (req.has_param("page_token")) {
      const std::string v = req.get_param_value("page_token");
      const auto n = parse_whole(v, 16);
      if (!n || *n < 1)
        return send_error(res, 400, "page_token", "expected the page_token of a next link, found \"" + printable_utf8(v.substr(0, 40)) + "\"");
      before = *n;
    }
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
                     (status.empty() ? "" : "&status=" + status);
    }
    send_json(res, 200, body);
  });

  s.Get(R"(/v1/jobs/([^/:]+))", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    std::string body;
    unsigned long long generation = 0;
    {
      std::lock_guard lock(cache_mutex_);
      if (auto it = resources_.find(id); it != resources_.end()) body = it->second.body, generation = it->second.generation;
    }
    if (body.empty()) {
      const auto job = store_.get(id);
      if (!job) return send_error(res, 404, "", "no job " + id);
      body = resource(*job).dump();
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

  s.Get(R"(/v1/jobs/([^/:]+)/convergence)", [this](const httplib::Request& req, httplib::Response& res) {
    const auto job = store_.get(req.matches[1]);
    if (!job) return send_error(res, 404, "", "no job " + std::string(req.matches[1]));
    const auto points = store_.convergence(job->id, 0);
    if (req.get_header_value("Accept").find("text/csv") != std::string::npos) {
      std::ostringstream csv;
      write_curve_csv(csv, points);
      res.set_content(csv.str(), "text/csv");
      return;
    }
    send_json(res, 200, {{"id", job->id}, {"status", to_string(job->status)}, {"points", convergence_json(points)}});
  });

  s.Get(R"(/v1/jobs/([^/:]+)/events)", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    if (!store_.get(id)) return send_error(res, 404, "", "no job " + id);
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
        const std::string out = next_events(store_, id, *last, done);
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

  s.Post(R"(/v1/jobs/([^/:]+):cancel)", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    auto job = store_.get(id);
    if (!job) return send_error(res, 404, "", "no job " + id);
    if (finished(job->status)) return send_error(res, 409, "", "job " + id + " has already " + to_string(job->status));
    runner_.cancel(id);
    const auto now = store_.get(id);  // (a concurrent DELETE may have removed it meanwhile)
    if (!now) return send_error(res, 404, "", "no job " + id);
    send_json(res, 200, resource(*now));
  });

  s.Delete(R"(/v1/jobs/([^/:]+))", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    const auto job = store_.get(id);
    if (!job) return send_error(res, 404, "", "no job " + id);
    if (!finished(job->status))
      return send_error(res, 409, "", "job " + id + " is " + to_string(job->status) + "; cancel it first");
    store_.remove(id);
    invalidate(id);
    res.status = 204;
  });

  s.Post("/v1/simulate", [this](const httplib::Request&, httplib::Response& res, const httplib::ContentReader& reader) {
    std::string text;
    if (!read_body(reader, options_.max_body, text, res)) return;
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
    const long long steps = saturating_mul(saturating_mul(K, job.model.simulation.substeps),
                                           static_cast<long long>(job.scenarios.size()));
    if (steps > options_.max_simulate_steps)
      return send_error(res, 400, "simulation", "expected at most " + std::to_string(options_.max_simulate_steps) +
                                                    " steps × substeps × scenarios for a synchronous simulation, found " +
                                                    std::to_string(steps) + " (submit a job instead)");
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

  s.Post("/v1/workspace", [this](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
    std::string text;
    if (!read_body(reader, options_.max_body, text, res)) return;
    WorkspaceMapOptions map_options;
    map_options.max_points = options_.max_workspace_points;
    std::string answer;
    const std::string accept = req.get_header_value("Accept");
    const bool csv = accept.find("text/csv") != std::string::npos, svg = accept.find("image/svg+xml") != std::string::npos;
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
  s.Get("/v1/ranks", [this](const httplib::Request&, httplib::Response& res) {
    std::vector<opt::RankWork> ranks = per_rank_since(broker_.remote(), {}, broker_.threads(), broker_.thread_work());
    json list = per_rank_json(ranks);
    list[0]["pid"] = static_cast<long long>(getpid());
    send_json(res, 200, {{"ranks", list}});
  });

  s.Get("/metrics", [this](const httplib::Request&, httplib::Response& res) {
    const ServiceCounters counters{store_.count_by_status(), runner_.evaluations_total(), runner_.rollouts_total(),
                                   runner_.running_rates(), requests_.snapshot(), broker_.counts(), broker_.live(),
                                   broker_.remote() ? broker_.remote()->rank_work() : std::vector<opt::RankWork>{}};
    res.set_content(prometheus_text(counters), "text/plain; version=0.0.4");
  });
}

}  // namespace cdpr::server
