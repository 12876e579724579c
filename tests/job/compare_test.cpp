#include "job/compare.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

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

TEST(Compare, AFailingRunIsReportedAndTheOthersFinish) {
  for (bool nan : {false, true}) {
    Faulty p(nan);
    opt::AlgorithmOptions base;
    base.dragonfly.population = 10;
    base.dragonfly.iterations = 20;
    CompareOptions o;
    o.algorithms = {"da", "random", "bobyqa"};
    o.seeds = 3;
    std::vector<CompareRun> runs;
    const auto j = compare_on(p, base, 1, {{"type", "faulty"}}, o, &runs);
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
  base.dragonfly.population = 20;
  base.dragonfly.iterations = 50;
  base.dragonfly.stop.target_cost = 100.0;
  CompareOptions o;
  o.algorithms = {"da", "random", "sade"};
  o.seeds = 5;
  std::vector<CompareRun> runs;
  const auto j = compare_on(p, base, 2, {{"type", "sphere"}}, o, &runs);
  EXPECT_EQ(j["budget"], 1000);
  ASSERT_EQ(runs.size(), 15u);
  for (const auto& row : j["algorithms"]) {
    ASSERT_EQ(row["final_costs"].size(), 5u);
    EXPECT_LE(row["min"].get<double>(), row["median"].get<double>());
    EXPECT_LE(row["median"].get<double>(), row["max"].get<double>());
    for (const auto& e : row["evaluations"]) EXPECT_LE(e.get<long long>(), 1000);
  }
  EXPECT_TRUE(j["algorithms"][0]["p_value_vs_da"].is_null());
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

}  // namespace
}  // namespace cdpr
