// The job resource (routes.cpp): submit, list, read, cancel, delete, its convergence curve and its
// event stream. The job itself runs in the job runner (job_runner.hpp), never here.
#include "server/service.hpp"

#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <mutex>
#include <random>
#include <span>
#include <sstream>
#include <thread>

#include "job/evaluate.hpp"
#include "job/optimize.hpp"
#include "job/work.hpp"
#include "job/report.hpp"
#include "server/events.hpp"
#include "server/job_request.hpp"
// Last: httplib.h pulls in <resolv.h>, whose `_res` macro would break Eigen headers included after it.
#include "server/http_support.hpp"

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

void Service::submit_job(const Req& req, Res& res, const Body& text) {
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
}

namespace {

// A whole-number query parameter `name` in [lo, hi] into `into` (kept when absent); false: answered
// with the 400 naming it (a bad value) or a repeated parameter's.
bool whole_param(const httplib::Request& req, httplib::Response& res, const char* name, long long lo, long long hi, long long& into) {
  bool repeated = false;
  const auto v = single_param(req, name, res, repeated);
  if (repeated) return false;
  if (!v) return true;
  const auto n = parse_whole(*v, 10);
  if (!n || *n < lo || *n > hi) {
    send_error(res, 400, name, "expected an integer from " + std::to_string(lo) + (hi == LLONG_MAX ? " up" : " to " + std::to_string(hi)) +
                                   ", found \"" + printable_utf8(v->substr(0, 40)) + "\"");
    return false;
  }
  into = *n;
  return true;
}

// What a listing shows of a job's document (what runs on what): its optimizer, problem, compare
// fields and the plant's preset or cable count, never its tables.
json document_summary(const json& request) {
  json out = json::object();
  if (!request.is_object()) return out;
  for (const char* k : {"optimizer", "problem", "algorithms", "seeds", "kind", "functions", "dims", "instances", "budget_per_dim"})
    if (request.contains(k)) out[k] = request[k];
  if (request.contains("plant") && request["plant"].is_object()) {
    const json& plant = request["plant"];
    json p = json::object();
    if (plant.contains("preset")) p["preset"] = plant["preset"];
    if (plant.contains("anchors") && plant["anchors"].is_array()) p["cables"] = plant["anchors"].size();
    if (plant.contains("platform")) p["platform"] = true;
    out["plant"] = p;
  }
  return out;
}

}  // namespace

void Service::list_jobs(const Req& req, Res& res, const Body&) {
  bool repeated = false;
  const std::optional<std::string> status = single_param(req, "status", res, repeated);
  if (repeated) return;
  const std::optional<JobStatus> filter = status ? parse_status(*status) : std::nullopt;
  if (status && !filter)
    return send_error(res, 400, "status", "expected one of " + status_list() + ", found \"" + printable_utf8(status->substr(0, 40)) + "\"");
  long long page_size = 20, before = 0;
  if (!whole_param(req, res, "page_size", 1, 1000, page_size)) return;
  if (const auto v = single_param(req, "page_token", res, repeated)) {
    const auto n = parse_whole(*v, 16);
    if (!n || *n < 1)
      return send_error(res, 400, "page_token", "expected the page_token of a next link, found \"" + printable_utf8(v->substr(0, 40)) + "\"");
    before = *n;
  }
  if (repeated) return;
  auto rows = store_.list(filter, before, static_cast<int>(page_size) + 1);
  json jobs = json::array();
  for (std::size_t i = 0; i < rows.size() && static_cast<int>(i) < page_size; ++i) {
    json j = resource(rows[i]);
    j.erase("result");
    j.erase("document");
    j["summary"] = document_summary(rows[i].request);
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
}

void Service::get_job(const Req& req, Res& res, const Body&) {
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
}

void Service::job_convergence(const Req& req, Res& res, const Body&) {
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
}

namespace {

// How a job's stored candidates read (issue 28): its parameters' names and boxes, and, for a compare
// job, which run each row is of (its rows are numbered run × budget + evaluation: job_runner.cpp).
struct CandidateRows {
  std::vector<ParameterInfo> parameters;
  Request request;
  long long budget = 0, base_seed = 0;
  bool compare = false;

  explicit CandidateRows(const JobRecord& job) {
    if (job.corrupt.empty()) try {
        request = read_request(job.request);
        const JobDocument doc = parse_job_document(request.document);
        parameters = problem_parameters(doc);
        budget = doc.optimizer.run.budget();
        base_seed = static_cast<long long>(doc.optimizer.run.seed);
      } catch (const std::exception&) { /* a document this build no longer reads: the values without names */ }
    compare = job.kind == "compare" && budget > 0 && request.compare.seeds > 0;
  }
  long long evaluation(const StoredCandidate& k) const { return compare ? (k.evaluation - 1) % budget + 1 : k.evaluation; }
  json run(const StoredCandidate& k) const {
    const long long index = (k.evaluation - 1) / budget, seeds = request.compare.seeds;
    const auto a = static_cast<std::size_t>(index / seeds);
    if (a >= request.compare.algorithms.size()) return nullptr;
    return {{"index", index}, {"algorithm", request.compare.algorithms[a]}, {"seed", base_seed + index % seeds}};
  }

  void write_csv(std::ostream& csv, std::span<const StoredCandidate> rows) const {
    csv << (compare ? "algorithm,seed,evaluation,iteration,cost" : "evaluation,iteration,cost");
    for (const ParameterInfo& p : parameters) csv << ',' << p.name;
    csv << '\n';
    char buffer[32];
    auto value = [&](double v) { std::snprintf(buffer, sizeof buffer, "%.17g", v); return buffer; };  // exact
    for (const StoredCandidate& k : rows) {
      if (compare) {
        const json r = run(k);
        csv << (r.is_null() ? "" : r["algorithm"].get<std::string>()) << ',' << (r.is_null() ? "" : r["seed"].dump()) << ',';
      }
      csv << evaluation(k) << ',' << k.iteration << ',' << value(k.cost);
      for (double x : k.x) csv << ',' << value(x);
      csv << '\n';
    }
  }
  json rows_json(std::span<const StoredCandidate> rows) const {
    json list = json::array();
    for (const StoredCandidate& k : rows) {
      json c = {{"evaluation", evaluation(k)}, {"iteration", k.iteration}, {"cost", std::isfinite(k.cost) ? json(k.cost) : json(nullptr)}, {"x", k.x}};
      if (compare) c["run"] = run(k);
      if (k.corrupt) c["corrupt"] = true;
      list.push_back(std::move(c));
    }
    return list;
  }
};

}  // namespace

// Every candidate of a job (issue 28), a page at a time in evaluation order.
void Service::job_candidates(const Req& req, Res& res, const Body&) {
  const auto job = store_.get(req.matches[1]);
  if (!job) return send_error(res, 404, "", "no job " + printable_utf8(req.matches[1].str()));
  long long page_size = 1000, after = 0;
  if (!whole_param(req, res, "page_size", 1, 100000, page_size) || !whole_param(req, res, "after", 0, LLONG_MAX, after)) return;
  const CandidateRows reading(*job);
  const auto rows = store_.candidates(job->id, after, static_cast<int>(page_size) + 1);
  const bool more = static_cast<int>(rows.size()) > page_size;
  const std::span<const StoredCandidate> page(rows.data(), std::min(rows.size(), static_cast<std::size_t>(page_size)));
  if (negotiate(req, {"application/json", "text/csv"}) == "text/csv") {
    std::ostringstream csv;
    reading.write_csv(csv, page);
    if (more) res.set_header("Link", "</v1/jobs/" + job->id + "/candidates?after=" + std::to_string(page.back().evaluation) +
                                         "&page_size=" + std::to_string(page_size) + ">; rel=\"next\"");
    res.set_content(csv.str(), "text/csv");
    return;
  }
  json params = json::array();
  for (const ParameterInfo& p : reading.parameters) params.push_back({{"name", p.name}, {"lower", p.lower}, {"upper", p.upper}});
  const json& progress = job->progress;
  const long long evaluations = progress.is_object() && progress.contains("evaluations") && progress["evaluations"].is_number_integer()
                                    ? progress["evaluations"].get<long long>() : 0;
  send_json(res, 200, {{"id", job->id}, {"status", to_string(job->status)}, {"kind", job->kind}, {"parameters", params},
                       {"stored", store_.candidate_count(job->id)}, {"evaluations", evaluations}, {"candidates", reading.rows_json(page)},
                       {"next_after", more ? json(page.back().evaluation) : json(nullptr)}});
}

// One candidate of an optimize job with its metrics, its rollouts run again (issue 28): the same
// bits the run saw, since a rollout depends on the document and x alone.
void Service::job_candidate(const Req& req, Res& res, const Body&) {
  const auto job = store_.get(req.matches[1]);
  if (!job) return send_error(res, 404, "", "no job " + printable_utf8(req.matches[1].str()));
  const auto evaluation = parse_whole(req.matches[2].str(), 10);
  if (!evaluation || *evaluation < 1)
    return send_error(res, 400, "evaluation", "expected an evaluation number (1 or more), found \"" + printable_utf8(req.matches[2].str().substr(0, 40)) + "\"");
  if (job->kind != "optimize") return send_error(res, 404, "", "job " + job->id + " is a " + job->kind + " job: its candidates have no metrics here");
  const auto rows = store_.candidates(job->id, *evaluation - 1, 1);
  if (rows.empty() || rows[0].evaluation != *evaluation || rows[0].corrupt)
    return send_error(res, 404, "", "job " + job->id + " stored no readable candidate " + std::to_string(*evaluation));
  JobDocument doc;
  try {
    doc = parse_job_document(read_request(job->request).document);
  } catch (const JobError& e) {
    return send_error(res, 404, "", "job " + job->id + "'s document no longer reads (" + std::string(e.what()) + ")");
  }
  const StoredCandidate& k = rows[0];
  if (!doc.problem.function) {  // one rollout per scenario: a synchronous simulation's cap
    const long long steps = saturating_mul(saturating_mul(saturating_mul(doc.model.simulation.steps(), doc.model.simulation.substeps),
                                                          static_cast<long long>(doc.scenarios.size())), doc.platform ? kPlatformStepCost : 1);
    if (steps > options_.max_simulate_steps)
      return send_error(res, 400, "evaluation", "this job's rollouts take " + std::to_string(steps) + " steps, more than --max-simulate-steps (" +
                                                    std::to_string(options_.max_simulate_steps) + ")");
  }
  json out = candidate_json(doc, k.x);
  out["evaluation"] = k.evaluation;
  out["iteration"] = k.iteration;
  out["cost"] = std::isfinite(k.cost) ? json(k.cost) : json(nullptr);
  out["x"] = k.x;
  send_json(res, 200, out);
}

void Service::job_events(const Req& req, Res& res, const Body&) {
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
}

void Service::cancel_job(const Req& req, Res& res, const Body&) {
  const std::string id = req.matches[1];
  auto job = store_.get(id);
  if (!job) return send_error(res, 404, "", "no job " + printable_utf8(id));
  if (finished(job->status)) return send_error(res, 409, "", "job " + id + " has already " + to_string(job->status));
  runner_.cancel(id);
  const auto now = store_.get(id);  // (a concurrent DELETE may have removed it meanwhile)
  if (!now) return send_error(res, 404, "", "no job " + printable_utf8(id));
  send_json(res, 200, resource(*now));
}

void Service::delete_job(const Req& req, Res& res, const Body&) {
  const std::string id = req.matches[1];
  const auto job = store_.get(id);
  if (!job) return send_error(res, 404, "", "no job " + printable_utf8(id));
  if (!finished(job->status))
    return send_error(res, 409, "", "job " + id + " is " + to_string(job->status) + "; cancel it first");
  store_.remove(id);
  invalidate(id);
  res.status = 204;
}

}  // namespace cdpr::server
