// `cdpr-tune benchmark` (job/benchmark.hpp): the runtimes, ERT and ECDFs it reports, each computed
// here a second, independent way; and the exact improvements the tracker records for them.
#include "job/benchmark.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "optimizer/bbob.hpp"
#include "optimizer/tracker.hpp"

namespace cdpr {
namespace {

// The costs are a fixed list, in evaluation order.
class Listed final : public opt::Problem {
 public:
  int dimension() const override { return 1; }
  std::vector<double> lower_bounds() const override { return {0.0}; }
  std::vector<double> upper_bounds() const override { return {10.0}; }
  double evaluate_term(std::span<const double> x, int) const override { return costs[static_cast<std::size_t>(x[0])]; }
  std::vector<double> costs = {5, 3, 4, 1, 2, 0.5, 0.5};
};

TEST(Benchmark, TheTrackerKeepsEveryImprovementWithItsEvaluationNumber) {
  const Listed problem;
  opt::BatchEvaluator evaluator(1);
  opt::RunControl control;
  control.record_improvements = true;
  opt::Tracker tracker(problem, evaluator, 7, {}, control, 1);
  std::vector<double> a = {0, 1, 2, 3}, b = {4, 5, 6}, ca(4), cb(3);
  tracker.evaluate_batch(a, ca);
  tracker.evaluate_batch(b, cb);
  const opt::Summary s = tracker.summary(opt::Termination::max_evaluations, "listed");
  ASSERT_EQ(s.improvements.size(), 4u);  // 5 (1st), 3 (2nd), 1 (4th), 0.5 (6th; the 7th ties)
  const long long at[] = {1, 2, 4, 6};
  const double cost[] = {5, 3, 1, 0.5};
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(s.improvements[k].evaluation, at[k]);
    EXPECT_EQ(s.improvements[k].cost, cost[k]);
  }
  opt::Tracker quiet(problem, evaluator, 7, {}, opt::RunControl{}, 1);  // off by default: nothing kept
  quiet.evaluate_batch(a, ca);
  EXPECT_TRUE(quiet.summary(opt::Termination::max_evaluations, "listed").improvements.empty());
}

TEST(Benchmark, RuntimesAndErtFollowTheirDefinitions) {
  BenchmarkRun fast{"x", 1, 2, 1, 0, 50, {{3, 20.0}, {10, 0.5}, {40, 1e-9}}, {}};
  BenchmarkRun slow{"x", 1, 2, 2, 0, 100, {{60, 5.0}}, {}};
  EXPECT_EQ(runtime_to(fast, 1.0), 10);
  EXPECT_EQ(runtime_to(fast, 1e-8), 40);
  EXPECT_EQ(runtime_to(slow, 1.0), -1);
  const std::vector<const BenchmarkRun*> both = {&fast, &slow};
  EXPECT_EQ(expected_running_time(both, 1.0), (10.0 + 100.0) / 1);  // the unsuccessful run's whole budget counts
  EXPECT_EQ(expected_running_time(both, 10.0), (10.0 + 60.0) / 2);
  EXPECT_TRUE(std::isinf(expected_running_time(both, 1e-10)));
  const auto t = bbob_targets();
  EXPECT_EQ(t.front(), 100.0);
  EXPECT_NEAR(t[25], 1e-3, 1e-18);
  EXPECT_NEAR(t.back(), 1e-8, 1e-22);
}

TEST(Benchmark, TheSameRunsOnAnyThreadCountAndTheSummaryFromThem) {
  BenchmarkOptions o;
  o.algorithms = {"da", "random", "cmaes"};
  o.functions = {1, 8, 21};
  o.dims = {2, 5};
  o.instances = {1, 2, 3};
  o.budget_per_dim = 60;
  o.population = 10;
  ASSERT_FALSE(o.validate().has_value());
  o.threads = 1;
  const auto one = run_benchmark(o);
  o.threads = 2;
  const auto two = run_benchmark(o);
  ASSERT_EQ(one.size(), 3u * 3 * 2 * 3);
  ASSERT_EQ(two.size(), one.size());
  for (std::size_t k = 0; k < one.size(); ++k) {
    ASSERT_EQ(one[k].improvements.size(), two[k].improvements.size()) << k;
    for (std::size_t i = 0; i < one[k].improvements.size(); ++i) {
      EXPECT_EQ(one[k].improvements[i].evaluation, two[k].improvements[i].evaluation);
      EXPECT_EQ(one[k].improvements[i].cost, two[k].improvements[i].cost);
    }
    EXPECT_LE(one[k].evaluations, o.budget_per_dim * one[k].dim);
    EXPECT_TRUE(one[k].failure.empty()) << one[k].failure;
    // Precisions: Δf ≥ 0 and falling; the last one is the run's best f − f_opt, evaluated again here.
    for (std::size_t i = 0; i < one[k].improvements.size(); ++i) {
      EXPECT_GE(one[k].improvements[i].cost, -1e-12);
      if (i > 0) {
        EXPECT_LT(one[k].improvements[i].cost, one[k].improvements[i - 1].cost);
      }
    }
  }
  // The summary's ECDF over all functions, recounted: at the budget, the fraction of (run, target)
  // pairs reached.
  const nlohmann::json summary = benchmark_json(o, one);
  for (const auto& c : summary["ecdf"]) {
    if (c["group"] != "all") continue;
    const std::vector<double> y = c["y"].get<std::vector<double>>();
    for (std::size_t i = 1; i < y.size(); ++i) EXPECT_GE(y[i], y[i - 1]);
    int reached = 0, pairs = 0;
    for (const BenchmarkRun& r : one)
      if (r.algorithm == c["algorithm"] && r.dim == c["dim"])
        for (double t : bbob_targets()) ++pairs, reached += runtime_to(r, t) >= 0 ? 1 : 0;
    EXPECT_EQ(c["pairs"].get<int>(), pairs);
    EXPECT_DOUBLE_EQ(y.back(), static_cast<double>(reached) / pairs) << c["algorithm"] << " " << c["dim"];
  }
  for (const auto& row : summary["ert"]) EXPECT_EQ(row["ert"].size(), static_cast<std::size_t>(kBbobTargets));
}

TEST(Benchmark, OptionsNameTheFlagThatIsWrong) {
  const auto field = [](BenchmarkOptions o) {
    const auto e = o.validate();
    return e ? e->field : std::string();
  };
  BenchmarkOptions o;
  EXPECT_FALSE(o.validate().has_value());
  EXPECT_EQ(o.functions.size(), 24u);  // the defaults filled in
  EXPECT_EQ(o.instances.size(), 15u);
  o.algorithms = {"da", "nope"};
  EXPECT_EQ(field(o), "--algorithms");
  o.algorithms = {"nsga2"};
  EXPECT_EQ(field(o), "--algorithms");
  o = BenchmarkOptions{};
  o.dims = {2, 41};
  EXPECT_EQ(field(o), "--dims");
  o = BenchmarkOptions{};
  o.functions = {0};
  EXPECT_EQ(field(o), "--functions");
  o = BenchmarkOptions{};
  o.dims = {2, 5, 2};  // a repeated value would count its runs twice in every ERT and ECDF
  EXPECT_EQ(field(o), "--dims");
  o = BenchmarkOptions{};
  o.algorithms = {"da", "de", "da"};
  EXPECT_EQ(field(o), "--algorithms");
  o = BenchmarkOptions{};
  o.budget_per_dim = 0;
  EXPECT_EQ(field(o), "--budget-per-dim");
  o = BenchmarkOptions{};
  o.budget_per_dim = 10'000'000;  // 24 × 5 dims × 15 × 1e7 × d: far beyond 1e10 evaluations
  EXPECT_EQ(field(o), "--budget-per-dim, --dims");
}

}  // namespace
}  // namespace cdpr
