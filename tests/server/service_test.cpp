// End to end: a real `cdpr-tune serve` process on an ephemeral loopback port, a real HTTP client.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <set>
#include <span>
#include <sstream>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "job/benchmark.hpp"
#include "job/compare.hpp"
#include "job/optimize.hpp"
#include "job/presets.hpp"
#include "job/workspace_map.hpp"

#include "server/server_process.hpp"  // last: httplib's <resolv.h> macros must not meet Eigen

namespace {

using namespace cdpr::test;

// Every candidate a run evaluates, in its order, as the optimizer's own hook sees them in process.
json candidates_in_process(const json& doc) {
  cdpr::OptimizeHooks hooks;
  json out = json::array();
  hooks.control.on_evaluated = [&](std::span<const double> xs, std::span<const double> costs, std::span<const char>) {
    const std::size_t d = xs.size() / costs.size();
    for (std::size_t i = 0; i < costs.size(); ++i)
      out.push_back({{"evaluation", out.size() + 1}, {"cost", costs[i]},
                     {"x", std::vector<double>(xs.begin() + static_cast<std::ptrdiff_t>(i * d), xs.begin() + static_cast<std::ptrdiff_t>((i + 1) * d))}});
  };
  cdpr::run_optimize(cdpr::parse_job_document(doc), hooks);
  return out;
}

// GET /v1/jobs/{id}/candidates page after page (without the iteration, which the process does not see).
json candidates_over_http(httplib::Client& c, const std::string& id, int page_size) {
  json out = json::array();
  long long after = 0;
  for (;;) {
    const json page = get(c, "/v1/jobs/" + id + "/candidates?page_size=" + std::to_string(page_size) + "&after=" + std::to_string(after));
    for (json k : page["candidates"]) {
      k.erase("iteration");
      out.push_back(k);
    }
    if (page["next_after"].is_null()) return out;
    after = page["next_after"];
  }
}

TEST(Service, SubmitPollResultEqualsTheCli) {
  Server s = Server::start(fresh_dir("submit"));
  ASSERT_GT(s.port, 0);
  auto c = s.client();
  auto r = c.Post("/v1/jobs", kSmall.dump(), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const json accepted = json::parse(r->body);
  EXPECT_EQ(r->get_header_value("Location"), "/v1/jobs/" + accepted["id"].get<std::string>());
  EXPECT_EQ(accepted["status"], "queued");
  const json done = wait_finished(c, accepted["id"]);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_EQ(done["progress"]["iteration"], 6);
  EXPECT_EQ(done["progress"]["evaluations"], 48);
  const json cli = cdpr::run_optimize(cdpr::parse_job_document(kSmall));
  EXPECT_EQ(timeless(done["result"]), timeless(cli));
  ASSERT_EQ(done["result"]["gains"]["v"].size(), 3u);
  // The curve, as JSON and as CSV.
  const json curve = get(c, "/v1/jobs/" + accepted["id"].get<std::string>() + "/convergence");
  EXPECT_EQ(curve["points"].size(), 6u);
  auto csv = c.Get(("/v1/jobs/" + accepted["id"].get<std::string>() + "/convergence").c_str(), {{"Accept", "text/csv"}});
  ASSERT_TRUE(csv);
  EXPECT_EQ(csv->get_header_value("Content-Type"), "text/csv");
  EXPECT_EQ(csv->body.rfind("iteration,evaluations,best_cost,elapsed_s\n", 0), 0u);
  // Delete a finished job.
  EXPECT_EQ(c.Delete(("/v1/jobs/" + accepted["id"].get<std::string>()).c_str())->status, 204);
  get(c, "/v1/jobs/" + accepted["id"].get<std::string>(), 404);
}

// Issue 26: an early-stop job's result is the run's without (random search: exact) plus the count
// it stopped; the store keeps only the candidates it did not stop (their costs are lower bounds), at
// their own evaluation numbers.
TEST(Service, AnEarlyStopJobStoresOnlyTheCandidatesItDidNotStop) {
  Server s = Server::start(fresh_dir("early-stop"));
  auto c = s.client();
  json doc = kSmall;
  doc["optimizer"]["algorithm"] = "random";
  json early = doc;
  early["optimizer"]["early_stop"] = true;
  const std::string id = post(c, "/v1/jobs", early, 202)["id"];
  const json done = wait_finished(c, id);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  const json without = cdpr::run_optimize(cdpr::parse_job_document(doc));
  EXPECT_EQ(done["result"]["best_cost"], without["best_cost"]);
  EXPECT_EQ(done["result"]["gains"], without["gains"]);
  EXPECT_EQ(without["early_stopped"], 0);
  const long long stopped = done["result"]["early_stopped"];
  EXPECT_GT(stopped, 0);
  const json stored = candidates_over_http(c, id, 50);
  EXPECT_EQ(static_cast<long long>(stored.size()), 48 - stopped);
  // A compare job takes it only when every algorithm does: refused before it is queued.
  json compare = early;
  compare["kind"] = "compare";
  compare["algorithms"] = {"da", "cmaes"};
  compare["optimizer"].erase("algorithm");
  const json refused = post(c, "/v1/jobs", compare, 400);
  EXPECT_EQ(refused["error"]["field"], "algorithms[1]") << refused.dump();
  const json all = candidates_in_process(doc);  // every candidate with its true cost
  for (const json& k : stored) {
    const json& same = all[k["evaluation"].get<std::size_t>() - 1];
    EXPECT_EQ(k["x"], same["x"]);
    EXPECT_EQ(k["cost"], same["cost"]) << "a stored candidate's cost is its true cost";
  }
}

// Issue 28: every candidate an optimize job evaluates, stored with its iteration, paged as JSON and
// CSV, equal to what the run evaluates in process; past --max-candidates only those that improve.
TEST(Service, EveryCandidateIsStoredPagedAndEqualToTheRunsOwn) {
  Server s = Server::start(fresh_dir("candidates"));
  auto c = s.client();
  const std::string id = post(c, "/v1/jobs", kSmall, 202)["id"];
  ASSERT_EQ(wait_finished(c, id)["status"], "succeeded");
  const json first = get(c, "/v1/jobs/" + id + "/candidates?page_size=5");
  EXPECT_EQ(first["stored"], 48);
  EXPECT_EQ(first["candidates"].size(), 5u);
  EXPECT_EQ(first["next_after"], 5);
  ASSERT_EQ(first["parameters"].size(), 6u);
  EXPECT_EQ(first["parameters"][0]["name"], "v1");
  EXPECT_EQ(first["candidates"][0]["iteration"], 1);
  const json page = get(c, "/v1/jobs/" + id + "/candidates?page_size=48");
  for (std::size_t i = 0; i < 48; ++i) EXPECT_EQ(page["candidates"][i]["iteration"], 1 + static_cast<int>(i) / 8);
  const json all = candidates_over_http(c, id, 7);
  EXPECT_EQ(all, candidates_in_process(kSmall));
  // The best stored candidate is the result's.
  const json result = get(c, "/v1/jobs/" + id)["result"];
  double best = INFINITY;
  for (const json& k : all) best = std::min(best, k["cost"].get<double>());
  EXPECT_EQ(best, result["best_cost"].get<double>());
  // CSV: a header of the parameter names, %.17g values (they read back to the same doubles), a Link to the next page.
  auto csv = c.Get(("/v1/jobs/" + id + "/candidates?page_size=3").c_str(), {{"Accept", "text/csv"}});
  ASSERT_TRUE(csv);
  EXPECT_EQ(csv->body.rfind("evaluation,iteration,cost,v1,v2,v3,w1,w2,w3\n1,1,", 0), 0u) << csv->body;
  EXPECT_EQ(csv->get_header_value("Link"), "</v1/jobs/" + id + "/candidates?after=3&page_size=3>; rel=\"next\"");
  std::istringstream lines(csv->body);
  std::string line;
  std::getline(lines, line);
  std::getline(lines, line);
  EXPECT_EQ(std::stod(line.substr(line.find(',', line.find(',') + 1) + 1)), all[0]["cost"].get<double>());
  // One candidate with its metrics, its rollouts run again: at the best, the result's own.
  std::size_t best_at = 0;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (all[i]["cost"].get<double>() < all[best_at]["cost"].get<double>()) best_at = i;
  const json one = get(c, "/v1/jobs/" + id + "/candidates/" + std::to_string(best_at + 1));
  EXPECT_EQ(one["x"], all[best_at]["x"]);
  EXPECT_EQ(one["metrics"], result["metrics"]);
  EXPECT_EQ(one["controller"], result["best_controller"]);
  EXPECT_EQ(one["metrics"][0]["metrics"]["itae"], one["cost"]);  // (the paper's cost: ITAE of one scenario)
  get(c, "/v1/jobs/" + id + "/candidates/49", 404);
  get(c, "/v1/jobs/" + id + "/candidates/x", 400);
  get(c, "/v1/jobs/" + id + "/candidates?page_size=0", 400);
  get(c, "/v1/jobs/" + id + "/candidates?after=x", 400);
  get(c, "/v1/jobs/nope/candidates", 404);
}

// An algorithm named twice is two runs: each keeps its own improvements (numbered by its place).
TEST(Service, ACompareRunsImprovementsAreKeptPerRunEvenForARepeatedAlgorithm) {
  Server s = Server::start(fresh_dir("candidates-twice"));
  auto c = s.client();
  const json doc = {{"kind", "compare"}, {"algorithms", {"random", "random"}}, {"seeds", 1},
                    {"problem", {{"type", "function"}, {"name", "sphere"}, {"dim", 3}, {"shift", 1}}},
                    {"optimizer", {{"population", 5}, {"iterations", 4}}}};
  const std::string id = post(c, "/v1/jobs", doc, 202)["id"];
  ASSERT_EQ(wait_finished(c, id)["status"], "succeeded");
  const json stored = candidates_over_http(c, id, 100);
  std::set<int> runs;
  for (const json& k : stored) runs.insert(k["run"]["index"].get<int>());
  EXPECT_EQ(runs, (std::set<int>{0, 1}));
  // The same algorithm and seed twice: the same improvements twice.
  json first = json::array(), second = json::array();
  for (json k : stored) {
    const int run = k["run"]["index"];
    k.erase("run");
    (run == 0 ? first : second).push_back(k);
  }
  EXPECT_EQ(first, second);
}

// Issue 27: `cdpr-tune benchmark` as a job kind: its result is the CLI's summary, bit for bit; its
// fields are checked as the CLI's flags are, named as the request names them; its work is capped.
TEST(Service, ABenchmarkJobIsTheClisSummaryAndItsFieldsAreChecked) {
  Server s = Server::start(fresh_dir("benchmark"), {"--max-evaluations", "100000"});
  auto c = s.client();
  const json doc = {{"kind", "benchmark"}, {"suite", "bbob"}, {"algorithms", {"da", "cmaes"}}, {"functions", {1, 8, 15}},
                    {"dims", {2, 5}}, {"instances", {1, 2}}, {"budget_per_dim", 60}, {"name", "bbob smoke"}};
  const std::string id = post(c, "/v1/jobs", doc, 202)["id"];
  const json done = wait_finished(c, id);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_EQ(done["kind"], "benchmark");
  EXPECT_EQ(done["name"], "bbob smoke");
  EXPECT_EQ(done["progress"]["iteration"], 24);  // runs: 2 algorithms × 3 functions × 2 dims × 2 instances
  cdpr::BenchmarkOptions o;
  o.algorithms = {"da", "cmaes"};
  o.functions = {1, 8, 15};
  o.dims = {2, 5};
  o.instances = {1, 2};
  o.budget_per_dim = 60;
  ASSERT_FALSE(o.validate());
  EXPECT_EQ(done["result"], cdpr::benchmark_json(o, cdpr::run_benchmark(o)));
  // Bad fields, each a 400 naming it; a benchmark takes no job document; its work meets the caps.
  for (const auto& [body, field] : std::vector<std::pair<json, std::string>>{
           {{{"kind", "benchmark"}, {"dims", {1}}}, "dims"},
           {{{"kind", "benchmark"}, {"functions", {25}}}, "functions"},
           {{{"kind", "benchmark"}, {"algorithms", {"nsga2"}}}, "algorithms"},
           {{{"kind", "benchmark"}, {"instances", "1-15"}}, "instances"},
           {{{"kind", "benchmark"}, {"suite", "bbob-noisy"}}, "suite"},
           {{{"kind", "benchmark"}, {"plant", json::object()}}, "plant"},
           {{{"kind", "benchmark"}, {"budget_per_dim", 0}}, "budget_per_dim"},
           {{{"kind", "benchmark"}, {"functions", {1}}, {"dims", {2}}, {"instances", {1}}, {"budget_per_dim", 100000}}, "budget_per_dim"}}) {
    const json e = post(c, "/v1/jobs", body, 400);
    EXPECT_EQ(e["error"]["field"], field) << body.dump() << " → " << e.dump();
  }
}

TEST(Service, PastMaxCandidatesOnlyImprovementsAreStored) {
  Server s = Server::start(fresh_dir("candidates-cap"), {"--max-candidates", "10"});
  auto c = s.client();
  const std::string id = post(c, "/v1/jobs", kSmall, 202)["id"];
  ASSERT_EQ(wait_finished(c, id)["status"], "succeeded");
  const json all = candidates_in_process(kSmall);
  json expected = json::array();
  double best = INFINITY;
  for (const json& k : all) {
    const double cost = k["cost"];
    if (expected.size() < 10 || cost < best) expected.push_back(k);
    best = std::min(best, cost);
  }
  ASSERT_GT(expected.size(), 10u) << "the run improved after its tenth candidate";
  EXPECT_LT(expected.size(), 48u);
  EXPECT_EQ(candidates_over_http(c, id, 100), expected);
}

TEST(Service, CompareJobRunsEveryAlgorithmAndSeed) {
  Server s = Server::start(fresh_dir("compare"));
  auto c = s.client();
  const json doc = {{"kind", "compare"}, {"algorithms", {"da", "pso", "direct"}}, {"seeds", 2},
                    {"problem", {{"type", "function"}, {"name", "rastrigin"}, {"dim", 4}, {"shift", 1}}},
                    {"optimizer", {{"population", 10}, {"iterations", 20}}}};
  const json accepted = post(c, "/v1/jobs", doc, 202);
  EXPECT_EQ(accepted["kind"], "compare");
  const json done = wait_finished(c, accepted["id"]);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  ASSERT_EQ(done["result"]["algorithms"].size(), 3u);
  EXPECT_EQ(done["result"]["budget"], 200);
  EXPECT_EQ(done["result"]["algorithms"][1]["final_costs"].size(), 2u);
  EXPECT_EQ(done["progress"]["iteration"], 6);  // runs done
  EXPECT_EQ(done["progress"]["iterations"], 6);
  // Its candidates: each run's improvements of its best, run by run, as the runs make them in process.
  cdpr::CompareOptions options;
  options.algorithms = {"da", "pso", "direct"};
  options.seeds = 2;
  options.record_improvements = true;
  json request = doc;
  for (const char* k : {"kind", "algorithms", "seeds"}) request.erase(k);
  std::vector<cdpr::CompareRun> runs;
  cdpr::run_compare(cdpr::parse_job_document(request), options, &runs);
  json expected = json::array();
  for (const cdpr::CompareRun& r : runs)
    for (const auto& k : r.improvements)
      expected.push_back({{"evaluation", k.evaluation}, {"cost", k.cost}, {"x", k.x},
                          {"run", {{"index", 0}, {"algorithm", r.algorithm}, {"seed", r.seed}}}});  // (index: below)
  const json stored = candidates_over_http(c, accepted["id"], 13);
  ASSERT_EQ(stored.size(), expected.size());
  for (std::size_t i = 0; i < stored.size(); ++i) {
    json got = stored[i];
    got["run"]["index"] = 0;  // (checked below)
    EXPECT_EQ(got, expected[i]) << i;
  }
  EXPECT_EQ(stored.back()["run"]["index"], 5);
  auto csv = c.Get(("/v1/jobs/" + accepted["id"].get<std::string>() + "/candidates").c_str(), {{"Accept", "text/csv"}});
  EXPECT_EQ(csv->body.rfind("algorithm,seed,evaluation,iteration,cost,x1,x2,x3,x4\nda,1,1,", 0), 0u) << csv->body.substr(0, 200);
}

const json kLong = {{"simulation", {{"duration", 2.0}}}, {"optimizer", {{"population", 16}, {"iterations", 400}}}};

// A compare job over HTTP runs on the service's broker and computes what the CLI's compare does:
// the same final costs, evaluations and p-values (its runs concurrent in both).
TEST(Service, CompareJobOverHttpEqualsTheCliAndReportsItsLanes) {
  Server s = Server::start(fresh_dir("compare-cli"));
  auto c = s.client();
  const json doc = {{"simulation", {{"duration", 1.0}}}, {"optimizer", {{"population", 8}, {"iterations", 5}}}};
  json request = doc;
  request["kind"] = "compare";
  request["algorithms"] = {"da", "cmaes", "bobyqa", "crs2"};
  request["seeds"] = 2;
  const json done = wait_finished(c, post(c, "/v1/jobs", request, 202)["id"]);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  cdpr::CompareOptions o;
  o.algorithms = {"da", "cmaes", "bobyqa", "crs2"};
  o.seeds = 2;
  const json cli = cdpr::run_compare(cdpr::parse_job_document(doc), o);
  ASSERT_EQ(done["result"]["algorithms"].size(), 4u);
  for (std::size_t a = 0; a < 4; ++a) {
    const json& http = done["result"]["algorithms"][a];
    EXPECT_EQ(http["final_costs"], cli["algorithms"][a]["final_costs"]) << http["algorithm"];
    EXPECT_EQ(http["evaluations"], cli["algorithms"][a]["evaluations"]) << http["algorithm"];
    EXPECT_EQ(http["p_value_vs_da"], cli["algorithms"][a]["p_value_vs_da"]) << http["algorithm"];
  }
  EXPECT_GT(done["result"]["lanes"]["chunks"].get<long long>(), 0);
  EXPECT_LE(done["result"]["lanes"]["occupancy"].get<double>(), 1.0);
  EXPECT_EQ(done["result"]["concurrency"], 8);
}

// Two workers, two jobs at once, one broker: both give the CLI's bits, and /metrics shows the lanes.
TEST(Service, TwoJobsAtOnceShareOneBroker) {
  Server s = Server::start(fresh_dir("two-jobs"), {"--workers", "2"});
  auto c = s.client();
  json second = kSmall;
  second["optimizer"]["seed"] = 7;
  const std::string a = post(c, "/v1/jobs", kSmall, 202)["id"], b = post(c, "/v1/jobs", second, 202)["id"];
  const json da = wait_finished(c, a), db = wait_finished(c, b);
  ASSERT_EQ(da["status"], "succeeded") << da.dump();
  ASSERT_EQ(db["status"], "succeeded") << db.dump();
  EXPECT_EQ(timeless(da["result"]), timeless(cdpr::run_optimize(cdpr::parse_job_document(kSmall))));
  EXPECT_EQ(timeless(db["result"]), timeless(cdpr::run_optimize(cdpr::parse_job_document(second))));
  EXPECT_EQ(da["result"]["lanes"]["evaluations"], 48);  // 8 agents × 6 iterations, one scenario
  auto m = c.Get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_NE(m->body.find("cdpr_lane_evaluations_total 96\n"), std::string::npos) << m->body;
  EXPECT_NE(m->body.find("cdpr_broker_live_runs 0\n"), std::string::npos);
  EXPECT_NE(m->body.find("cdpr_lane_occupancy "), std::string::npos);
}

// Cancelling a compare job stops every one of its runs promptly.
TEST(Service, CancellingACompareJobStopsEveryRun) {
  Server s = Server::start(fresh_dir("compare-cancel"));
  auto c = s.client();
  json request = kLong;
  request["kind"] = "compare";
  request["algorithms"] = {"da", "cmaes", "direct", "sbplx"};
  request["seeds"] = 3;
  const std::string id = post(c, "/v1/jobs", request, 202)["id"];
  for (int i = 0; i < 500 && get(c, "/v1/jobs/" + id)["status"] != "running"; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto t0 = std::chrono::steady_clock::now();
  post(c, "/v1/jobs/" + id + ":cancel", json::object(), 200);
  const json done = wait_finished(c, id, 10);
  EXPECT_EQ(done["status"], "cancelled");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 3.0);
  auto m = c.Get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_NE(m->body.find("cdpr_broker_live_runs 0\n"), std::string::npos) << "every run's thread has left the broker";
}

TEST(Service, EventStreamHasOneProgressEventPerIterationThenStatusAndResumes) {
  Server s = Server::start(fresh_dir("sse"));
  auto c = s.client();
  const json job = post(c, "/v1/jobs", kSmall, 202);
  std::string body;
  auto r = c.Get(("/v1/jobs/" + job["id"].get<std::string>() + "/events").c_str(),
                 [&](const char* data, size_t n) { body.append(data, n); return true; });
  ASSERT_TRUE(r);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/event-stream");
  for (int i = 1; i <= 6; ++i) EXPECT_NE(body.find("id: " + std::to_string(i) + "\nevent: progress\n"), std::string::npos) << i;
  EXPECT_LT(body.find("id: 5\n"), body.find("id: 6\n"));
  EXPECT_NE(body.find("event: status\ndata: {\"id\":\"" + job["id"].get<std::string>() + "\",\"status\":\"succeeded\"}"),
            std::string::npos);
  std::string resumed;
  c.Get(("/v1/jobs/" + job["id"].get<std::string>() + "/events").c_str(), {{"Last-Event-ID", "4"}},
        [&](const char* data, size_t n) { resumed.append(data, n); return true; });
  EXPECT_EQ(resumed.find("id: 4\n"), std::string::npos);
  EXPECT_EQ(resumed.rfind("id: 5\n", 0), 0u) << resumed;
}

TEST(Service, CancelTakesEffectWithinAnIteration) {
  Server s = Server::start(fresh_dir("cancel"));
  auto c = s.client();
  const std::string id = post(c, "/v1/jobs", kLong, 202)["id"];
  for (int i = 0; i < 500 && get(c, "/v1/jobs/" + id)["status"] != "running"; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  post(c, "/v1/jobs/" + id + ":cancel", json::object(), 200);
  const json done = wait_finished(c, id, 10);
  EXPECT_EQ(done["status"], "cancelled");
  EXPECT_LT(done["progress"]["iteration"].get<int>(), 400);
  post(c, "/v1/jobs/" + id + ":cancel", json::object(), 409);  // already finished
}

TEST(Service, ListPagingNewestFirstAndStatusFilter) {
  Server s = Server::start(fresh_dir("list"));
  auto c = s.client();
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) {
    json doc = kSmall;
    doc["optimizer"]["seed"] = i + 1;
    ids.push_back(post(c, "/v1/jobs", doc, 202)["id"]);
  }
  for (const auto& id : ids) wait_finished(c, id);
  std::vector<std::string> seen;
  std::string next = "/v1/jobs?page_size=2";
  while (!next.empty()) {
    const json page = get(c, next);
    EXPECT_LE(page["jobs"].size(), 2u);
    for (const auto& j : page["jobs"]) seen.push_back(j["id"]);
    next = page.value("next", "");
  }
  std::reverse(ids.begin(), ids.end());
  EXPECT_EQ(seen, ids);  // all five, newest first, none twice
  EXPECT_EQ(get(c, "/v1/jobs?status=succeeded&page_size=100")["jobs"].size(), 5u);
  EXPECT_EQ(get(c, "/v1/jobs?status=running")["jobs"].size(), 0u);
  get(c, "/v1/jobs?status=done", 400);
}

// The same Idempotency-Key and body is the same job (200), another body a 409 naming the key, another
// key another job; a burst of one key from several connections at once is one job.
TEST(Service, AnIdempotencyKeyNamesOneJobAndABodyConflictIsA409) {
  Server s = Server::start(fresh_dir("idem"));
  auto c = s.client();
  const json a = post(c, "/v1/jobs", kSmall, 202, {{"Idempotency-Key", "k1"}});
  const json b = post(c, "/v1/jobs", kSmall, 200, {{"Idempotency-Key", "k1"}});
  EXPECT_EQ(a["id"], b["id"]);
  json other = kSmall;
  other["optimizer"]["seed"] = 9;
  const json conflict = post(c, "/v1/jobs", other, 409, {{"Idempotency-Key", "k1"}});
  EXPECT_NE(conflict["error"]["message"].get<std::string>().find("k1"), std::string::npos);
  EXPECT_NE(post(c, "/v1/jobs", kSmall, 202, {{"Idempotency-Key", "k2"}})["id"], a["id"]);
  // A double click: the same key at once from several connections is one job, never a 500 (the
  // look-up and the insert once raced to the store's UNIQUE key).
  for (int round = 0; round < 5; ++round) {
    const std::string key = "burst-" + std::to_string(round);
    std::vector<std::thread> clients;
    std::vector<int> codes(4);
    std::vector<std::string> ids(4);
    for (int i = 0; i < 4; ++i)
      clients.emplace_back([&, i] {
        auto own = s.client();
        auto r = own.Post("/v1/jobs", {{"Idempotency-Key", key}}, kSmall.dump(), "application/json");
        codes[i] = r ? r->status : -1;
        if (r && (r->status == 200 || r->status == 202)) ids[i] = json::parse(r->body)["id"];
      });
    for (auto& t : clients) t.join();
    EXPECT_EQ(std::count(codes.begin(), codes.end(), 202), 1) << key;
    EXPECT_EQ(std::count(codes.begin(), codes.end(), 200), 3) << key;
    for (const auto& id : ids) EXPECT_EQ(id, ids[0]) << key;
  }
}

TEST(Service, EveryClassOfBadDocumentIsA400WithItsPath) {
  Server s = Server::start(fresh_dir("bad"));
  auto c = s.client();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"plant": {"mas": 5}})", "plant.mas"},
      {R"({"plant": {"mass": "five"}})", "plant.mass"},
      {R"({"controller": {"type": "pid"}})", "controller.type"},
      {R"({"plant": {"anchors": [[0,0,3],[4,4,3]]}})", "plant.anchors"},
      {R"({"initial_state": {"position": [2, 2, 9]}})", "initial_state.position"},
      {R"({"simulation": {"duration": 20000}})", "simulation"},
      {R"({"optimizer": {"population": 1}})", "optimizer.population"},
      {R"({"kind": "tune"})", "kind"},
      {R"({"kind": "compare", "algorithms": ["da", "pso9"]})", "algorithms[1]"},
      {R"({"seeds": 3})", "seeds"},
      {R"({"sensing": {"position_noise": -1}})", "sensing.position_noise"},
      {R"({"plant": {"motor": {"time_constant": -1}}})", "plant.motor.time_constant"},
      {R"({"cost": {"constraints": {"min_tension": 9, "max_tension": 3}}})", "cost.constraints.min_tension"},
      {R"({"trajectory": {"type": "line", "start": [2, 2, 1.5], "end": [4.6, 2, 1.5], "duration": 4}})", "trajectory"},
      {R"({"kind": "compare", "trajectory": {"type": "line", "start": [2, 2, 1.5], "end": [2, 2, 3.2], "duration": 4}})",
       "trajectory"},
      {R"({"checks": {"force_box": [1, -1, 0]}})", "checks.force_box"},
      {R"({"plant": )", ""},
      {R"([1, 2])", ""}};
  for (const auto& [body, field] : cases) {
    auto r = c.Post("/v1/jobs", body, "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << body;
    const json e = json::parse(r->body);
    if (field.empty()) EXPECT_TRUE(e["error"]["field"].is_null()) << r->body;
    else EXPECT_EQ(e["error"]["field"], field) << r->body;
    EXPECT_FALSE(e["error"]["message"].get<std::string>().empty());
  }
  EXPECT_EQ(get(c, "/v1/jobs", 200)["jobs"].size(), 0u);  // nothing was accepted
}

TEST(Service, BearerTokenGuardsEverythingButHealthz) {
  Server s = Server::with_token(fresh_dir("auth"));
  auto c = s.client();
  EXPECT_EQ(c.Get("/healthz")->status, 200);
  EXPECT_EQ(c.Get("/v1/jobs")->status, 401);
  EXPECT_EQ(c.Get("/v1/jobs", {{"Authorization", "Bearer wrong"}})->status, 401);
  EXPECT_EQ(c.Post("/v1/jobs", kSmall.dump(), "application/json")->status, 401);
  EXPECT_EQ(c.Get("/v1/jobs", {{"Authorization", "Bearer s3cret"}})->status, 200);
  EXPECT_EQ(c.Get("/metrics", {{"Authorization", "Bearer s3cret"}})->status, 200);
  // The dashboard's page and files load without it (the page asks for the token); nothing else does.
  EXPECT_EQ(c.Get("/")->status, 200);
  EXPECT_EQ(c.Get("/assets/app.js")->status, 200);
  EXPECT_EQ(c.Get("/openapi.json")->status, 401);
  EXPECT_EQ(c.Get("/v1/presets")->status, 401);
}

// The dashboard is embedded in the binary: / is its page, /assets/ its files with an ETag that a
// browser revalidates; unknown files are 404s and other methods 405s.
TEST(Service, ServesTheEmbeddedDashboard) {
  Server s = Server::start(fresh_dir("dashboard"));
  auto c = s.client();
  auto page = c.Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_EQ(page->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(page->body.find("cdpr-tune"), std::string::npos);
  for (const char* file : {"/assets/app.js", "/assets/app.css"}) {
    auto r = c.Get(file);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200) << file;
    const std::string etag = r->get_header_value("ETag");
    ASSERT_FALSE(etag.empty());
    auto again = c.Get(file, {{"If-None-Match", etag}});
    EXPECT_EQ(again->status, 304) << file;
  }
  EXPECT_EQ(c.Get("/assets/nothing.js")->status, 404);
  EXPECT_EQ(c.Post("/", "{}", "application/json")->status, 405);
}

TEST(Service, LimitsAnswerWithTheirCodes) {
  Server s = Server::start(fresh_dir("limits"),
                           {"--max-body", "2000", "--max-queue", "1", "--max-evaluations", "5000", "--max-steps", "50000"});
  auto c = s.client();
  const std::string big = R"({"plant": {"mass": 5.0)" + std::string(3000, ' ') + "}}";
  EXPECT_EQ(c.Post("/v1/jobs", big, "application/json")->status, 413);
  json many = kSmall;
  many["optimizer"]["iterations"] = 1000;  // 8 000 evaluations
  EXPECT_EQ(post(c, "/v1/jobs", many, 400)["error"]["field"], "optimizer.iterations");
  json longer = kSmall;
  longer["simulation"]["duration"] = 100.0;  // 100 000 steps
  EXPECT_EQ(post(c, "/v1/jobs", longer, 400)["error"]["field"], "simulation");
  const json running = {{"simulation", {{"duration", 2.0}}}, {"optimizer", {{"population", 16}, {"iterations", 300}}}};
  const std::string first = post(c, "/v1/jobs", running, 202)["id"];
  for (int i = 0; i < 500 && get(c, "/v1/jobs/" + first)["status"] != "running"; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  post(c, "/v1/jobs", kSmall, 202);                      // queued: the queue holds one
  auto full = c.Post("/v1/jobs", kSmall.dump(), "application/json");
  EXPECT_EQ(full->status, 429);
  EXPECT_FALSE(full->get_header_value("Retry-After").empty());
  EXPECT_EQ(c.Delete(("/v1/jobs/" + first).c_str())->status, 409);  // running: cancel first
  post(c, "/v1/jobs/" + first + ":cancel", json::object(), 200);
  // Synchronous simulation is bounded too.
  const json sim = post(c, "/v1/simulate", json{{"simulation", {{"duration", 0.5}}}, {"series", true}}, 200);
  EXPECT_EQ(sim["series"]["t"].size(), 501u);
  EXPECT_EQ(sim["scenarios"].size(), 1u);
  EXPECT_EQ(post(c, "/v1/simulate", json{{"simulation", {{"duration", 2000.0}}}}, 400)["error"]["field"], "simulation");
  const json outside = {{"trajectory", {{"type", "line"}, {"start", {2, 2, 1.5}}, {"end", {4.6, 2, 1.5}}, {"duration", 1}}}};
  EXPECT_EQ(post(c, "/v1/simulate", outside, 400)["error"]["field"], "trajectory");
  json warned = outside;
  warned["checks"] = {{"workspace", "warn"}};
  EXPECT_EQ(post(c, "/v1/simulate", warned, 200)["checks"]["workspace"]["status"], "failed");
  // A rigid platform (model.md §9): the orientation's metrics and series; a 3-entry gain is a 400.
  const json platform = post(c, "/v1/simulate", json{{"plant", {{"preset", "cogiro"}}}, {"simulation", {{"duration", 0.2}}}, {"series", true}}, 200);
  EXPECT_TRUE(platform["scenarios"][0]["metrics"].contains("itae_orientation"));
  EXPECT_EQ(platform["series"]["orientation"].size(), 201u);
  EXPECT_EQ(platform["series"]["tensions"][0].size(), 8u);
  EXPECT_EQ(post(c, "/v1/simulate", json{{"plant", {{"preset", "cogiro"}}}, {"controller", {{"v", {1, 2, 3}}}}}, 400)["error"]["field"],
            "controller.v");
}

// kill -9 in the middle of a DA job; a new process on the same store resumes it from its last
// checkpoint and finishes with exactly the result an uninterrupted run gives.
TEST(Service, KillNineMidJobThenRestartGivesTheUninterruptedResult) {
  const fs::path dir = fresh_dir("kill");
  const json doc = {{"simulation", {{"duration", 2.0}}}, {"optimizer", {{"population", 16}, {"iterations", 120}, {"seed", 4}}}};
  std::string id;
  {
    Server s = Server::start(dir);
    auto c = s.client();
    id = post(c, "/v1/jobs", doc, 202)["id"];
    const int iteration = wait_iteration(c, id, 30);
    ASSERT_GE(iteration, 30);
    ASSERT_LT(iteration, 120) << "the job finished before it could be killed";
    s.kill9();
  }
  Server again = Server::start(dir);
  ASSERT_GT(again.port, 0);
  auto c = again.client();
  EXPECT_EQ(get(c, "/v1/jobs")["jobs"].size(), 1u);  // still listed
  // Resumed, it shows its checkpoint's progress at once, not iteration 0 until the next one.
  for (int i = 0; i < 400; ++i) {
    const json j = get(c, "/v1/jobs/" + id);
    if (j["status"] == "queued") {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      continue;
    }
    EXPECT_GE(j["progress"]["iteration"].get<int>(), 30) << j["progress"].dump();
    break;
  }
  const json done = wait_finished(c, id);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  const json uninterrupted = cdpr::run_optimize(cdpr::parse_job_document(doc));
  EXPECT_EQ(timeless(done["result"]), timeless(uninterrupted));
  EXPECT_EQ(get(c, "/v1/jobs/" + id + "/convergence")["points"].size(), 120u);
  // Every candidate kept exactly: none lost with the killed iteration, none twice, the same bits.
  const json stored = candidates_over_http(c, id, 700);
  EXPECT_EQ(stored.size(), 1920u);
  EXPECT_EQ(stored, candidates_in_process(doc));
}

TEST(Service, ACleanShutdownLeavesRunningJobsToResume) {
  const fs::path dir = fresh_dir("term");
  const json doc = {{"simulation", {{"duration", 2.0}}}, {"optimizer", {{"population", 16}, {"iterations", 120}, {"seed", 6}}}};
  std::string id;
  {
    Server s = Server::start(dir);
    auto c = s.client();
    id = post(c, "/v1/jobs", doc, 202)["id"];
    const int iteration = wait_iteration(c, id, 20);
    ASSERT_LT(iteration, 120);
    // SIGTERM mid-iteration: a clean stop, exit 0 (it used to abort with 134 while workers joined).
    const int status = s.terminate();
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "wait status " << status;
  }
  Server again = Server::start(dir);
  auto c = again.client();
  const json done = wait_finished(c, id);
  EXPECT_EQ(done["status"], "succeeded");
  EXPECT_EQ(timeless(done["result"]), timeless(cdpr::run_optimize(cdpr::parse_job_document(doc))));
}

TEST(Service, ACorruptStoreIsAClearStartUpError) {
  const fs::path dir = fresh_dir("corrupt");
  fs::create_directories(dir);
  std::ofstream(dir / "jobs.db") << std::string(8192, 'x');
  Server s = Server::start(dir);
  EXPECT_LT(s.pid, 0) << "the server must refuse to start";
  EXPECT_EQ(-s.pid, 1);
}

TEST(Service, PresetsAreTheClisList) {
  Server s = Server::start(fresh_dir("presets"));
  auto c = s.client();
  const json listed = get(c, "/v1/presets");
  ASSERT_GE(listed["presets"].size(), 3u);
  EXPECT_EQ(listed["presets"][0]["name"], "paper-4");
  json cli = json::array();  // what `cdpr-tune presets` prints (tests/cli/cli_test.cpp runs it)
  for (const auto& p : cdpr::frame_presets()) cli.push_back(cdpr::preset_json(p));
  EXPECT_EQ(listed["presets"], cli);
}

// POST /v1/workspace gives the library's map in each format, and 400s at the field it names.
TEST(Service, WorkspaceMapsAsJsonCsvAndSvg) {
  Server s = Server::start(fresh_dir("workspace"));
  auto c = s.client();
  const json body = {{"plant", {{"preset", "rectangle-6"}}}, {"grid", 0.5}};
  const json map = post(c, "/v1/workspace", body, 200);
  cdpr::WorkspaceMapOptions options;
  options.step = 0.5;
  const cdpr::JobDocument job = cdpr::parse_job_document({{"plant", {{"preset", "rectangle-6"}}}});
  EXPECT_EQ(map, cdpr::workspace_json(job, cdpr::workspace_map(job, options, "grid")));
  auto csv = c.Post("/v1/workspace", {{"Accept", "text/csv"}}, body.dump(), "application/json");
  ASSERT_TRUE(csv);
  EXPECT_EQ(csv->status, 200);
  EXPECT_EQ(csv->get_header_value("Content-Type"), "text/csv");
  EXPECT_EQ(csv->body.rfind("x,y,z,margin\n", 0), 0u);
  auto svg = c.Post("/v1/workspace", {{"Accept", "image/svg+xml"}}, body.dump(), "application/json");
  ASSERT_TRUE(svg);
  EXPECT_EQ(svg->get_header_value("Content-Type"), "image/svg+xml");
  EXPECT_EQ(svg->body.rfind("<svg", 0), 0u);
  EXPECT_EQ(post(c, "/v1/workspace", {{"grid", -1}}, 400)["error"]["field"], "grid");
  EXPECT_EQ(post(c, "/v1/workspace", {{"grid", 0.001}}, 400)["error"]["field"], "grid") << "over --max-workspace-points";
  EXPECT_EQ(post(c, "/v1/workspace", {{"slices", {1, "two"}}}, 400)["error"]["field"], "slices[1]");
  EXPECT_EQ(post(c, "/v1/workspace", {{"plant", {{"preset", "cube"}}}}, 400)["error"]["field"], "plant.preset");
}

// A plain process is rank 0 alone (under mpirun, tests/distributed/mpi_cli_test.py): its pid, its
// threads, and the rollouts its jobs ran.
TEST(Service, RanksListThisProcessAlone) {
  Server s = Server::start(fresh_dir("ranks"), {"--threads", "2"});
  auto c = s.client();
  json ranks = get(c, "/v1/ranks")["ranks"];
  ASSERT_EQ(ranks.size(), 1u);
  EXPECT_EQ(ranks[0]["rank"], 0);
  EXPECT_EQ(ranks[0]["pid"], s.pid);
  EXPECT_EQ(ranks[0]["threads"], 2);
  EXPECT_EQ(ranks[0]["term_evaluations"], 0);
  const std::string id = post(c, "/v1/jobs", kSmall, 202)["id"];
  const json done = wait_finished(c, id);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  ranks = get(c, "/v1/ranks")["ranks"];
  EXPECT_EQ(ranks[0]["term_evaluations"], 48);  // 8 candidates x 6 iterations, one scenario
  EXPECT_EQ(done["result"]["per_rank"][0]["term_evaluations"], 48);
  EXPECT_EQ(done["result"]["per_rank"].size(), 1u);
}

TEST(Service, OpenApiDescribesEveryRouteAndEveryDescribedRouteAnswers) {
  Server s = Server::start(fresh_dir("openapi"));
  auto c = s.client();
  const json doc = get(c, "/openapi.json");
  EXPECT_EQ(doc["openapi"], "3.1.0");
  ASSERT_TRUE(doc["paths"].is_object());
  const std::vector<std::pair<std::string, std::string>> served = {
      {"get", "/healthz"}, {"get", "/metrics"}, {"get", "/openapi.json"}, {"post", "/v1/jobs"}, {"get", "/v1/jobs"},
      {"get", "/v1/jobs/{id}"}, {"delete", "/v1/jobs/{id}"}, {"post", "/v1/jobs/{id}:cancel"},
      {"get", "/v1/jobs/{id}/convergence"}, {"get", "/v1/jobs/{id}/candidates"}, {"get", "/v1/jobs/{id}/candidates/{evaluation}"}, {"get", "/v1/jobs/{id}/events"}, {"post", "/v1/simulate"},
      {"get", "/v1/presets"}, {"post", "/v1/workspace"}, {"get", "/v1/ranks"}, {"get", "/"}, {"get", "/assets/{file}"}};
  for (const auto& [method, path] : served) EXPECT_TRUE(doc["paths"][path].contains(method)) << method << " " << path;
  std::size_t described = 0;
  for (const auto& [path, item] : doc["paths"].items())
    for (const auto& [method, op] : item.items()) {
      if (method == "parameters") continue;
      ++described;
      EXPECT_TRUE(op.contains("responses")) << path;
      // Every response reference resolves.
      for (const auto& [code, resp] : op["responses"].items())
        if (resp.contains("$ref")) {
          EXPECT_EQ(resp["$ref"], "#/components/responses/Error");
        }
      std::string p = path;
      if (auto at = p.find("{id}"); at != std::string::npos) p.replace(at, 4, "nosuchjob");
      httplib::Result r = method == "get"    ? c.Get(p.c_str())
                          : method == "post" ? c.Post(p.c_str(), "{}", "application/json")
                                             : c.Delete(p.c_str());
      ASSERT_TRUE(r) << method << " " << path;
      const bool routed = !(r->status == 404 && r->body.find("no route") != std::string::npos);
      EXPECT_TRUE(routed) << method << " " << path << " is described but not served";
    }
  EXPECT_EQ(described, served.size());
  EXPECT_EQ(json::parse(c.Get("/no/such/route")->body)["error"]["message"], "no route GET /no/such/route");
}

}  // namespace
