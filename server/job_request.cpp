#include "server/job_request.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <tuple>

#include "job/json_reader.hpp"
#include "job/workspace_check.hpp"
#include "optimizer/algorithms.hpp"

namespace cdpr::server {

using nlohmann::json;

namespace {

// A request's "algorithms": a non-empty array of names (the options' validate() checks the names).
std::vector<std::string> read_algorithms(const json& a) {
  if (!a.is_array() || a.empty()) fail("algorithms", "a non-empty array of algorithm names", a);
  std::vector<std::string> out;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!a[i].is_string()) fail(index_path("algorithms", i), "an algorithm name (" + opt::algorithm_list() + ")", a[i]);
    out.push_back(a[i].get<std::string>());
  }
  return out;
}

// A benchmark job (issue 27): `cdpr-tune benchmark`'s options as request fields, nothing else (it
// runs no job document). BenchmarkOptions' rules, named by these fields instead of its flags.
void read_benchmark(const json& body, Request& r) {
  BenchmarkOptions& o = r.benchmark;
  const auto integers = [&](const char* field, std::vector<int>& into) {
    const json& a = body[field];
    if (!a.is_array() || a.empty()) fail(field, "a non-empty array of integers", a);
    into.clear();
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!a[i].is_number_integer() || a[i].get<long long>() < INT_MIN || a[i].get<long long>() > INT_MAX)
        fail(index_path(field, i), "an integer", a[i]);
      into.push_back(a[i].get<int>());
    }
  };
  for (const auto& [key, value] : body.items()) {
    if (key == "kind" || key == "name" || key == "description") continue;
    if (key == "suite") {
      if (value != "bbob") fail("suite", "\"bbob\" (COCO's noiseless suite)", value);
    } else if (key == "algorithms") {
      o.algorithms = read_algorithms(value);
    } else if (key == "functions") {
      integers("functions", o.functions);
    } else if (key == "dims") {
      integers("dims", o.dims);
    } else if (key == "instances") {
      integers("instances", o.instances);
    } else if (key == "budget_per_dim" || key == "population") {
      if (!value.is_number_integer()) fail(key, "an integer", value);
      const long long v = value.get<long long>();
      if (key == "population") o.population = static_cast<int>(std::clamp<long long>(v, INT_MIN, INT_MAX));
      else o.budget_per_dim = v;
    } else {
      throw JobError(key, "not a field of a benchmark job (suite, algorithms, functions, dims, instances, budget_per_dim, "
                          "population, name, description)");
    }
  }
  o.threads = 0;  // the service's decision (job_runner.cpp), not the request's
  if (auto e = o.validate()) {
    // "--budget-per-dim, --dims" → "budget_per_dim, dims": the request's names for the same rule.
    std::string field = e->field, named;
    for (char c : field) named += c == '-' ? '_' : c;
    while (named.find("__") != std::string::npos) named.erase(named.find("__"), 2);
    throw JobError(named, e->message);
  }
  r.document = json::object();
}

}  // namespace

Request read_request(const json& body) {
  if (!body.is_object()) fail("", "a job document (a JSON object)", body);
  Request r;
  r.document = body;
  if (body.contains("kind")) {
    const json& k = body["kind"];
    if (!k.is_string() || (k != "optimize" && k != "compare" && k != "benchmark"))
      fail("kind", "one of \"optimize\", \"compare\", \"benchmark\"", k);
    r.kind = k.get<std::string>();
    r.document.erase("kind");
  }
  // What people call the job: printable text of bounded length (a listing shows every one); a
  // description may have line breaks.
  for (auto [field, into, most] : {std::tuple{"name", &r.name, 120}, std::tuple{"description", &r.description, 4000}}) {
    if (!body.contains(field)) continue;
    const json& v = body[field];
    std::string text = v.is_string() ? v.get<std::string>() : std::string();
    if (into == &r.description) std::replace(text.begin(), text.end(), '\n', ' ');
    const auto characters = std::count_if(text.begin(), text.end(), [](char c) { return (static_cast<unsigned char>(c) & 0xC0) != 0x80; });
    if (!v.is_string() || characters > most || printable_utf8(text) != text)
      fail(field, "a string of at most " + std::to_string(most) + " characters of printable UTF-8" +
                      (std::string_view(field) == "name" ? " on one line" : ""), v);
    *into = v.get<std::string>();
    r.document.erase(field);
  }
  if (r.kind == "benchmark") {
    read_benchmark(body, r);
    return r;
  }
  for (const char* f : {"algorithms", "seeds", "concurrency"}) {
    if (!body.contains(f)) continue;
    if (r.kind != "compare") throw JobError(f, "only compare jobs take this field (set \"kind\": \"compare\")");
    r.document.erase(f);
  }
  if (r.kind == "compare") {
    if (body.contains("algorithms")) r.compare.algorithms = read_algorithms(body["algorithms"]);
    if (body.contains("seeds")) {
      const json& s = body["seeds"];
      if (!s.is_number_integer() || s.get<long long>() < 1 || s.get<long long>() > 1000)
        fail("seeds", "an integer from 1 to 1000", s);
      r.compare.seeds = s.get<int>();
    }
    if (body.contains("concurrency")) {
      const json& c = body["concurrency"];
      if (!c.is_number_integer() || c.get<long long>() < 0 || c.get<long long>() > 256)
        fail("concurrency", "an integer from 0 (fill the lanes) to 256 (threads a job may start)", c);
      r.compare.concurrency = c.get<int>();
    }
    check_field(r.compare.validate());  // the rules (known names, …) are CompareOptions'; the bounds above the service's
  }
  return r;
}

JobDocument parse_checked(const Request& request, const WorkCaps& caps) {
  JobDocument job = parse_job_document(request.document);
  if (request.kind == "benchmark") {
    check_work(benchmark_work(request.benchmark), caps);
    return job;
  }
  const bool compare = request.kind == "compare";
  if (compare) check_field(request.compare.validate_early_stop(job.optimizer.run.stop.early_stop));
  check_work(estimate_work(job, compare ? request.compare.algorithms : std::vector<std::string>{job.optimizer.algorithm},
                           compare ? request.compare.seeds : 1),
             caps);
  run_checks(job);  // a trajectory out of the workspace is a 400 now, not a failed job later
  return job;
}


json resource(const JobRecord& r) {
  json j = {{"id", r.id}, {"kind", r.kind}, {"status", to_string(r.status)}, {"created_at", r.created_at},
            {"name", r.request.is_object() && r.request.contains("name") ? r.request["name"] : json(nullptr)},
            {"description", r.request.is_object() && r.request.contains("description") ? r.request["description"] : json(nullptr)},
            {"started_at", r.started_at.empty() ? json(nullptr) : json(r.started_at)},
            {"finished_at", r.finished_at.empty() ? json(nullptr) : json(r.finished_at)},
            {"progress", r.progress}, {"document", r.request}};
  if (!r.result.is_null()) j["result"] = r.result;
  if (!r.error.empty()) j["error"] = r.error;
  if (!r.note.empty()) j["note"] = r.note;
  return j;
}

json progress_json(int iteration, int iterations, long long evaluations, long long budget, double best, double elapsed) {
  const double eta = evaluations > 0 && budget > evaluations ? elapsed * static_cast<double>(budget - evaluations) / evaluations : 0.0;
  return {{"iteration", iteration}, {"iterations", iterations}, {"evaluations", evaluations}, {"budget", budget},
          {"best_cost", std::isfinite(best) ? json(best) : json(nullptr)}, {"elapsed_s", elapsed}, {"eta_s", eta}};
}

}  // namespace cdpr::server
