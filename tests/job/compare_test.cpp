#include "job/compare.hpp"
#include "optimizer/statistics.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "job/tuning_problem.hpp"
#include "optimizer/tracker.hpp"

#include "optimizer/test_functions.hpp"

namespace cdpr {
namespace {

// Throws after a few evaluations, or returns NaN: each run must be reported, the others finish.
class Faulty : public opt::Problem {
 public:
  explicit Faulty(bool nan) : nan_(nan) {}
  int dimension() const override { return 2; }
  std::vector<double> lower_bounds() const override { return {-1, -1}; }
  std::vector<double> upper_bounds() const override { return {1, 1}; }
  double evaluate_term(std::span<const double> x, int) const override {
    if (x[0] > 0.9) {
      if (nan_) return NAN;
      throw std::runtime_error("simulated crash at x0 > 0.9");
    }
    return x[0] * x[0] + x[1] * x[1];
  }

 private:
  bool nan_;
};

// The compare options' rules are written once (CompareOptions::validate), naming a compare request's
// fields; run_compare, the service and the CLI all go through them.
TEST(Compare, TheOptionsRulesNameTheRequestsFields) {
  CompareOptions o;
  EXPECT_FALSE(o.validate());
  const auto field_of = [](CompareOptions c) { return c.validate() ? c.validate()->field : std::string("(none)"); };
  CompareOptions none = o;
  none.algorithms.clear();
  EXPECT_EQ(field_of(none), "algorithms");
  CompareOptions unknown = o;
  unknown.algorithms = {"da", "pso9"};
  EXPECT_EQ(field_of(unknown), "algorithms[1]");
  EXPECT_EQ(unknown.validate()->found_text, "\"pso9\"");
  CompareOptions seeds = o;
  seeds.seeds = 0;
  EXPECT_EQ(field_of(seeds), "seeds");
  CompareOptions concurrency = o;
  concurrency.concurrency = -1;
  EXPECT_EQ(field_of(concurrency), "concurrency");
  try {
    run_compare(parse_job_document(nlohmann::json::object()), seeds);
    FAIL() << "seeds = 0 was run";
  } catch (const JobError& e) {
    EXPECT_EQ(e.path(), "seeds");
    EXPECT_NE(std::string(e.what()).find("expected an integer >= 1, found 0"), std::string::npos) << e.what();
  }
}

TEST(Compare, AFailingRunIsReportedAndTheOthersFinish) {
  for (bool nan : {false, true}) {
    Faulty p(nan);
    opt::AlgorithmOptions base;
    base.run.population = 10;
    base.run.iterations = 20;
    CompareOptions o;
    o.algorithms = {"da", "random", "bobyqa"};
    o.seeds = 3;
    std::vector<CompareRun> runs;
    opt::EvaluationBroker broker(1);
    const auto j = compare_on(p, base, broker, {{"type", "faulty"}}, o, &runs);
    ASSERT_EQ(j["algorithms"].size(), 3u);
    // bobyqa starts at the centre and never goes near x0 > 0.9: it succeeds.
    EXPECT_EQ(j["algorithms"][2]["failures"].size(), 0u);
    EXPECT_FALSE(j["algorithms"][2]["median"].is_null());
    // random sampling of 200 points hits x0 > 0.9 (probability 5 % each): every seed fails, with the reason.
    const auto& random = j["algorithms"][1];
    ASSERT_EQ(random["failures"].size(), 3u);
    EXPECT_NE(random["failures"][0]["reason"].get<std::string>().find(nan ? "NaN" : "simulated crash"), std::string::npos);
    EXPECT_TRUE(random["final_costs"][0].is_null());
    EXPECT_TRUE(random["median"].is_null());
  }
}

TEST(Compare, StatisticsOnAKnownProblem) {
  const opt::FunctionProblem p(opt::TestFunction::sphere, 5, std::vector<double>(5, 10.0), -100, 100);
  opt::AlgorithmOptions base;
  base.run.population = 20;
  base.run.iterations = 50;
  base.run.stop.target_cost = 100.0;
  CompareOptions o;
  o.algorithms = {"da", "random", "sade"};
  o.seeds = 5;
  std::vector<CompareRun> runs;
  opt::EvaluationBroker broker(2);
  const auto j = compare_on(p, base, broker, {{"type", "sphere"}}, o, &runs);
  EXPECT_EQ(j["budget"], 1000);
  ASSERT_EQ(runs.size(), 15u);
  for (const auto& row : j["algorithms"]) {
    ASSERT_EQ(row["final_costs"].size(), 5u);
    EXPECT_LE(row["min"].get<double>(), row["median"].get<double>());
    EXPECT_LE(row["median"].get<double>(), row["max"].get<double>());
    for (const auto& e : row["evaluations"]) EXPECT_LE(e.get<long long>(), 1000);
  }
  EXPECT_TRUE(j["algorithms"][0]["p_value_vs_da"].is_null());
  // The median curve: 100 points up to the budget, never rising, ending at the final costs' median
  // and quartiles (each run's best at the budget is its final cost).
  for (const auto& row : j["algorithms"]) {
    const auto& c = row["curve"];
    ASSERT_EQ(c["evaluations"].size(), 100u);
    EXPECT_EQ(c["evaluations"].back(), 1000.0);
    EXPECT_EQ(c["median"].back(), row["median"]);
    std::vector<double> finals;
    for (const auto& f : row["final_costs"]) finals.push_back(f.get<double>());
    EXPECT_EQ(c["q1"].back().get<double>(), opt::quantile(finals, 0.25));
    EXPECT_EQ(c["q3"].back().get<double>(), opt::quantile(finals, 0.75));
    for (std::size_t g = 1; g < 100; ++g) {
      if (c["median"][g - 1].is_number()) {
        EXPECT_LE(c["median"][g].get<double>(), c["median"][g - 1].get<double>());
      }
    }
  }
  // Random sampling of 1000 points in [−100, 100]^5 never gets below 100 (its expected best is ≈ 4e3):
  // it loses to DA clearly, and the rank test says so.
  EXPECT_EQ(j["algorithms"][1]["success_rate"], 0.0);
  EXPECT_LT(j["algorithms"][1]["p_value_vs_da"].get<double>(), 0.05);
  EXPECT_GT(j["algorithms"][0]["success_rate"].get<double>(), 0.0);
  // Runs were not stopped at the target: DA used its whole budget.
  for (const auto& e : j["algorithms"][0]["evaluations"]) EXPECT_EQ(e, 1000);

  const auto dir = std::filesystem::temp_directory_path() / ("cdpr-compare-" + std::to_string(::getpid()));
  write_compare_outputs(dir.string(), j, runs);
  for (const char* f : {"table.md", "table.csv", "curves.csv", "convergence.svg"}) {
    ASSERT_TRUE(std::filesystem::exists(dir / f)) << f;
    EXPECT_GT(std::filesystem::file_size(dir / f), 100u) << f;
  }
  std::ifstream svg(dir / "convergence.svg");
  const std::string text((std::istreambuf_iterator<char>(svg)), {});
  EXPECT_NE(text.find("<polyline"), std::string::npos);
  EXPECT_NE(text.find("sade"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// The tuning problem on the batched kernel: a compare of all 16 single-objective algorithms, its runs
// gathered into shared 8-lane chunks on 2 threads, computes what each run computes alone on 1
// thread, bit for bit.
TEST(Compare, TuningRunsUnderTheBrokerEqualEachRunAlone) {
  const JobDocument job = parse_job_text(R"({"simulation": {"duration": 2.0},
      "optimizer": {"population": 10, "iterations": 6, "seed": 3}})");
  CompareOptions o;
  o.algorithms.clear();
  for (const auto& info : opt::algorithm_registry())
    if (!info.multi_objective) o.algorithms.push_back(info.name);
  ASSERT_EQ(o.algorithms.size(), 16u);
  o.seeds = 2;
  std::vector<CompareRun> runs;
  opt::EvaluationBroker broker(2);
  const auto j = run_compare(job, o, &runs, {}, &broker);
  ASSERT_EQ(runs.size(), o.algorithms.size() * 2);
  EXPECT_GT(j["lanes"]["occupancy"].get<double>(), 0.0);  // how full: timing (results/ measure it)
  EXPECT_LE(j["lanes"]["occupancy"].get<double>(), 1.0);
  EXPECT_EQ(j["concurrency"], 32);  // every run at once: fewer than the default 4 × 8 × 2
  const auto problem = make_problem(job);
  for (const CompareRun& r : runs) {
    ASSERT_TRUE(r.ok) << r.algorithm << ": " << r.reason;
    opt::AlgorithmOptions a{r.algorithm, job.optimizer.run, job.optimizer.dragonfly};
    a.run.seed = r.seed;
    opt::BatchEvaluator alone(1);
    const opt::Summary s = opt::run_algorithm(*problem, alone, a);
    const std::string what = r.algorithm + " seed " + std::to_string(r.seed);
    EXPECT_EQ(s.best_cost, r.summary.best_cost) << what;
    EXPECT_EQ(s.best_x, r.summary.best_x) << what;
    ASSERT_EQ(s.convergence.size(), r.summary.convergence.size()) << what;
    for (std::size_t k = 0; k < s.convergence.size(); ++k) {
      EXPECT_EQ(s.convergence[k].evaluations, r.summary.convergence[k].evaluations) << what;
      EXPECT_EQ(s.convergence[k].best_cost, r.summary.convergence[k].best_cost) << what;
    }
  }
}

// A slow problem that checks the bound on live runs while it evaluates.
class Slow : public opt::Problem {
 public:
  explicit Slow(const opt::EvaluationBroker& broker, int bound) : broker_(broker), bound_(bound) {}
  int dimension() const override { return 2; }
  std::vector<double> lower_bounds() const override { return {-1, -1}; }
  std::vector<double> upper_bounds() const override { return {1, 1}; }
  int batch_width() const override { return 8; }
  double evaluate_term(std::span<const double> x, int) const override {
    if (broker_.live() > bound_) ++over_bound;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
    return x[0] * x[0] + x[1] * x[1];
  }
  mutable std::atomic<int> over_bound{0};

 private:
  const opt::EvaluationBroker& broker_;
  int bound_;
};

// Cancel mid-compare: every run stops within a chunk, every thread joins, StopRun reaches the
// caller. A progress callback that throws does the same with its exception. At most `concurrency`
// runs are live at any time.
TEST(Compare, CancelAndAThrowingProgressStopEveryRunAndJoin) {
  opt::AlgorithmOptions base;
  base.run.population = 20;
  base.run.iterations = 1000;  // 20 000 evaluations a run: minutes, were it not stopped
  CompareOptions o;
  o.algorithms = {"da", "crs2", "cmaes", "bobyqa"};
  o.seeds = 3;
  o.concurrency = 5;
  {
    opt::EvaluationBroker broker(2);
    Slow p(broker, 5);
    std::atomic<bool> cancel{false};
    o.cancel = &cancel;
    std::thread canceller([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      cancel = true;
    });
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_THROW(compare_on(p, base, broker, {{"type", "slow"}}, o), opt::StopRun);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    canceller.join();
    EXPECT_LT(s, 2.0);
    EXPECT_EQ(broker.live(), 0);
    EXPECT_EQ(p.over_bound.load(), 0);
  }
  {
    opt::EvaluationBroker broker(2);
    Slow p(broker, 5);
    o.cancel = nullptr;
    base.run.iterations = 5;  // 100 evaluations: the first run to finish reports, and throws
    int calls = 0;
    EXPECT_THROW(compare_on(p, base, broker, {{"type", "slow"}}, o, nullptr,
                            [&](const CompareRun&) {
                              ++calls;
                              throw std::runtime_error("progress failed");
                            }),
                 std::runtime_error);
    EXPECT_EQ(calls, 1);
    EXPECT_EQ(broker.live(), 0);
  }
}

}  // namespace
}  // namespace cdpr
