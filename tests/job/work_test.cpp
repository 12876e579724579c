// The service's work caps (job/work.hpp): saturating products, the paper's job within every default
// cap, each cap naming its field, and every algorithm's own cost (issue 29, D1).
#include <gtest/gtest.h>

#include <climits>

#include "job/job_document.hpp"
#include "job/work.hpp"
#include "optimizer/algorithms.hpp"

namespace {

TEST(WorkCaps, ProductsSaturateInsteadOfWrapping) {
  EXPECT_EQ(cdpr::saturating_mul(3, 4), 12);
  EXPECT_EQ(cdpr::saturating_mul(LLONG_MAX / 2 + 1, 2), LLONG_MAX);
  EXPECT_EQ(cdpr::saturating_mul(1LL << 32, 1LL << 32), LLONG_MAX);  // 2^64 used to wrap to 0
  EXPECT_EQ(cdpr::saturating_add(LLONG_MAX, 1), LLONG_MAX);
  EXPECT_EQ(cdpr::saturating_mul(0, LLONG_MAX), 0);
}

// A platform's step counts 16 point-mass steps, 24 with §8's sensing (its measure stage).
TEST(WorkCaps, APlatformStepCountsItsMeasuredCost) {
  const char* plain = R"({"plant": {"preset": "cogiro"}, "simulation": {"duration": 1}, "optimizer": {"population": 10, "iterations": 3}})";
  const char* sensed = R"({"plant": {"preset": "cogiro"}, "simulation": {"duration": 1}, "sensing": {"orientation_noise": 1e-4},
                           "optimizer": {"population": 10, "iterations": 3}})";
  EXPECT_EQ(cdpr::estimate_work(cdpr::parse_job_text(plain), {"da"}, 1).rollout_steps, 30LL * 1000 * cdpr::kPlatformStepCost);
  EXPECT_EQ(cdpr::estimate_work(cdpr::parse_job_text(sensed), {"da"}, 1).rollout_steps, 30LL * 1000 * cdpr::kSensedPlatformStepCost);
}

TEST(WorkCaps, ThePaperJobIsWithinEveryDefaultCapAndEachCapNamesItsField) {
  const cdpr::JobDocument paper = cdpr::parse_job_text("{}");
  const cdpr::Work w = cdpr::estimate_work(paper, {"da"}, 1);
  EXPECT_EQ(w.evaluations, 25'000);
  EXPECT_EQ(w.steps_per_rollout, 20'000);
  EXPECT_EQ(w.rollout_steps, 25'000LL * 20'000);
  EXPECT_EQ(w.neighbour_pairs, 100LL * 100 * 250);
  EXPECT_EQ(w.state_values, 100 * 6);
  EXPECT_EQ(w.table_bytes, 20'001LL * 9 * 8);
  EXPECT_NO_THROW(cdpr::check_work(w, cdpr::WorkCaps{}));
  const auto field_of = [&](cdpr::WorkCaps caps) {
    try {
      cdpr::check_work(w, caps);
    } catch (const cdpr::JobError& e) {
      return e.path();
    }
    return std::string("accepted");
  };
  cdpr::WorkCaps c;
  c.max_evaluations = 24'999;
  EXPECT_EQ(field_of(c), "optimizer.iterations");
  c = {};
  c.max_neighbour_pairs = 1;
  EXPECT_EQ(field_of(c), "optimizer.population");
  c = {};
  c.max_steps = 19'999;
  EXPECT_EQ(field_of(c), "simulation");
  c = {};
  c.max_rollout_steps = 1;
  EXPECT_EQ(field_of(c), "optimizer.iterations");
  // A budget below population × iterations shortens DA's run, and its neighbour searches with it.
  const cdpr::JobDocument capped = cdpr::parse_job_text(R"({"optimizer": {"max_evaluations": 1000}})");
  EXPECT_EQ(cdpr::estimate_work(capped, {"da"}, 1).neighbour_pairs, 100LL * 100 * 10);
  EXPECT_EQ(cdpr::estimate_work(capped, {"da"}, 1).budget_field, "optimizer.max_evaluations");
  EXPECT_EQ(cdpr::estimate_work(paper, {"da", "random"}, 10).budget_field, "seeds");
  EXPECT_EQ(cdpr::estimate_work(paper, {"da", "random"}, 10).neighbour_pairs, 10 * 100LL * 100 * 250);
}

// Issue 29, D1: each algorithm's own cost counts (the registry's OwnCost). NSGA-II's sort is O(P²) in
// memory and in time a generation, CMA-ES's eigen-decomposition O(d³): the probe's documents were
// accepted and ran for minutes with a cancel unheard.
TEST(WorkCaps, EveryAlgorithmsOwnCostIsCounted) {
  const auto refusal = [](const std::string& text, const std::vector<std::string>& algorithms, long long seeds = 1) {
    try {
      const cdpr::JobDocument job = cdpr::parse_job_text(text);
      cdpr::check_work(cdpr::estimate_work(job, algorithms, seeds), cdpr::WorkCaps{});
    } catch (const cdpr::JobError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string nsga2 = R"({"simulation":{"duration":0.01},"optimizer":{"algorithm":"nsga2","objectives":["itae","iae"],)";
  EXPECT_NE(refusal(nsga2 + R"("population":1000000,"max_evaluations":2000000}})", {"nsga2"})
                .find("optimizer.population: expected at most 10000000 values held by one run (nsga2"),
            std::string::npos);
  // P = 4 000 took 1.8 s a generation and 414 MB; P = 1 000 is 0.1 s and 4·10⁶ indices.
  EXPECT_NE(refusal(nsga2 + R"("population":4000,"max_evaluations":40000}})", {"nsga2"}), "accepted");
  EXPECT_EQ(refusal(nsga2 + R"("population":1000,"max_evaluations":40000}})", {"nsga2"}), "accepted");
  // CMA-ES at d = 1 000: ≈ 3 s a generation; d = 100 is fine, at the default evaluation cap too.
  const std::string rastrigin = R"({"problem":{"type":"function","name":"rastrigin","dim":)";
  EXPECT_NE(refusal(rastrigin + R"(1000},"optimizer":{"algorithm":"cmaes","population":8,"max_evaluations":400}})", {"cmaes"})
                .find("cmaes's own work in one generation"),
            std::string::npos);
  EXPECT_EQ(refusal(rastrigin + R"(100},"optimizer":{"algorithm":"cmaes","population":8,"max_evaluations":400}})", {"cmaes"}),
            "accepted");
  // Weeks of CPU at the evaluation cap: CMA-ES at d = 300 over 10⁷ evaluations (≈ 1.25·10⁶ generations of 0.1 s).
  EXPECT_NE(refusal(rastrigin + R"(300},"optimizer":{"algorithm":"cmaes","population":8,"max_evaluations":10000000}})", {"cmaes"})
                .find("optimizer.max_evaluations: expected at most 3600000000000 ns of the algorithms' own work"),
            std::string::npos);
  // DIRECT keeps every rectangle: 10⁷ evaluations at d = 10 is 3·10⁸ values.
  EXPECT_NE(refusal(rastrigin + R"(10},"optimizer":{"algorithm":"direct","max_evaluations":10000000}})", {"direct"})
                .find("values held by one run (direct"),
            std::string::npos);
  // Every algorithm of the registry on the paper's job, and a compare of all of them, is accepted.
  EXPECT_EQ(refusal("{}", {"da"}), "accepted");
  std::vector<std::string> single;
  for (const auto& a : cdpr::opt::algorithm_registry())
    if (!a.multi_objective) single.emplace_back(a.name);
  EXPECT_EQ(refusal("{}", single, 20), "accepted");  // 16 × 20 × 25 000 evaluations
}

}  // namespace
