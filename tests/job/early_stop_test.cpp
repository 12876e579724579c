// Issue 26, item 4: optimizer.early_stop. A lane stops once its partial metric passes its bound, and
// only then; the lanes that do not stop keep their bits; a stopped candidate's cost is proven above
// its bound; the exact algorithms' runs are the runs without, bit for bit, on any thread count and
// through the broker; the document refuses what cannot stop.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <thread>

#include "job/compare.hpp"
#include "job/job_document.hpp"
#include "job/tuning_problem.hpp"
#include "optimizer/algorithms.hpp"
#include "optimizer/broker.hpp"
#include "rollout/platform_rollout.hpp"

namespace cdpr {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A short paper job (2 s) with the gains in their bounds; `extra` merges into the document.
JobDocument short_job(const std::string& extra = "") {
  return parse_job_text(R"({"simulation": {"duration": 2})" + extra + "}");
}

std::vector<double> random_candidates(const opt::Problem& p, int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  const auto lb = p.lower_bounds(), ub = p.upper_bounds();
  std::vector<double> xs;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < p.dimension(); ++j) xs.push_back(std::uniform_real_distribution<double>(lb[j], ub[j])(rng));
  return xs;
}

void expect_same(const Metrics& a, const Metrics& b, const std::string& what) {
  EXPECT_EQ(a.itae, b.itae) << what;
  EXPECT_EQ(a.iae, b.iae) << what;
  EXPECT_EQ(a.ise, b.ise) << what;
  EXPECT_EQ(a.rmse, b.rmse) << what;
  EXPECT_EQ(a.samples, b.samples) << what;
  EXPECT_EQ(a.diverged, b.diverged) << what;
  EXPECT_EQ(a.stopped, b.stopped) << what;
  EXPECT_EQ(a.stopped_at, b.stopped_at) << what;
  EXPECT_EQ(a.min_tension, b.min_tension) << what;
}

// The point mass's lanes: a bound at the full metric never stops a lane; one ulp below it stops it at
// the last sample or before; a lower one stops it earlier, with a partial sum above the bound and at
// most the full one. Lanes without a bound, beside stopped ones, keep their bits; each lane alone
// (the one-lane path) stops where it stops in the batch, to the bit.
TEST(EarlyStop, ALaneStopsOnceItsPartialMetricPassesItsBoundAndOnlyThen) {
  for (const char* metric : {"itae", "iae", "ise"}) {
    const JobDocument job = short_job(std::string(R"(, "cost": {"metric": ")") + metric + R"("})");
    const TuningProblem p(job);
    const ScenarioTables tables = make_tables(job.model, job.scenarios[0]);
    const std::vector<double> xs = random_candidates(p, kLanes, 7);
    std::vector<ControllerModel> controllers;
    for (int i = 0; i < kLanes; ++i) controllers.push_back(p.controller_at(std::span(xs).subspan(i * p.dimension(), p.dimension())));
    std::vector<Metrics> full(kLanes), got(kLanes);
    rollout_batch(job.model, tables, controllers, full);
    const Metric m = job.cost.metric;
    const auto value = [&](const Metrics& x) { return metric_value(x, m); };
    for (int mode = 0; mode < 3; ++mode) {
      std::vector<double> bounds(kLanes, kInf);
      for (int l = 0; l < kLanes; l += 2)  // the odd lanes keep +∞ beside the bounded ones
        bounds[l] = mode == 0 ? value(full[l]) : mode == 1 ? std::nextafter(value(full[l]), -kInf) : 0.5 * value(full[l]);
      rollout_batch(job.model, tables, controllers, got, EarlyStop{m, 0, bounds});
      for (int l = 0; l < kLanes; ++l) {
        const std::string what = std::string(metric) + " mode " + std::to_string(mode) + " lane " + std::to_string(l);
        const bool bounded = l % 2 == 0 && mode > 0 && !full[l].diverged;
        if (!bounded) {
          if (!full[l].diverged || l % 2 == 1 || mode == 0) expect_same(got[l], full[l], what);
          continue;
        }
        ASSERT_TRUE(got[l].stopped) << what;
        EXPECT_FALSE(got[l].diverged) << what;
        EXPECT_GT(value(got[l]), bounds[l]) << what;
        EXPECT_LE(value(got[l]), value(full[l])) << what;
        EXPECT_LE(got[l].stopped_at, job.model.simulation.duration) << what;
        if (mode == 2) {
          EXPECT_LT(got[l].stopped_at, job.model.simulation.duration) << what;
        }
        Metrics alone;
        rollout_batch(job.model, tables, std::span(&controllers[l], 1), std::span(&alone, 1),
                      EarlyStop{m, 0, std::span(&bounds[l], 1)});
        expect_same(alone, got[l], what + " alone");
      }
    }
  }
}

// Every lane bounded below its first sums stops within its first samples. (That the loop then ends,
// no lane being live, shows in no result but in time: results/early-stop.md.)
TEST(EarlyStop, EveryLaneBoundedBelowItsFirstSumsStopsAtOnce) {
  const JobDocument job = short_job();
  const TuningProblem p(job);
  const ScenarioTables tables = make_tables(job.model, job.scenarios[0]);
  const std::vector<double> xs = random_candidates(p, 3, 11);
  std::vector<ControllerModel> controllers;
  for (int i = 0; i < 3; ++i) controllers.push_back(p.controller_at(std::span(xs).subspan(i * p.dimension(), p.dimension())));
  std::vector<Metrics> got(3);
  const std::vector<double> bounds(3, 0.0);
  rollout_batch(job.model, tables, controllers, got, EarlyStop{Metric::itae, 0, bounds});
  for (const Metrics& m : got) {
    EXPECT_TRUE(m.stopped);
    EXPECT_LT(m.samples, 100) << "stopped within the first samples";
    EXPECT_LT(m.stopped_at, 0.1);
  }
}

// A platform (§9): the stop compares the position's + λ × the orientation's partial sum, as the cost
// adds them; the same three bounds as for the point mass, lanes alone to the bit.
TEST(EarlyStop, APlatformLaneStopsOnItsCombinedPartialMetric) {
  const JobDocument job = parse_job_document(nlohmann::json{{"plant", {{"preset", "cogiro"}}}, {"simulation", {{"duration", 1.0}}}});
  const TuningProblem p(job);
  const double lambda = job.platform->orientation_weight;
  const int n = 4;
  const std::vector<double> xs = random_candidates(p, n, 3);
  std::vector<ControllerModel> c(n);
  std::vector<PlatformGains> g(n);
  for (int i = 0; i < n; ++i) {
    const auto x = std::span(xs).subspan(i * p.dimension(), p.dimension());
    c[i] = p.controller_at(x);
    g[i] = platform_gains(c[i], p.rotation_at(x));
  }
  const PlatformModel model = platform_model(job);
  std::vector<PlatformMetrics> full(n), got(n);
  platform_rollout_batch(model, c, g, job.scenarios[0], full);
  const auto cost_metric = [&](const PlatformMetrics& m) { return m.position.itae + lambda * m.itae_orientation; };
  for (int mode = 1; mode < 3; ++mode) {
    std::vector<double> bounds(n, kInf);
    for (int l = 0; l < n; l += 2)
      bounds[l] = mode == 1 ? std::nextafter(cost_metric(full[l]), -kInf) : 0.5 * cost_metric(full[l]);
    platform_rollout_batch(model, c, g, job.scenarios[0], got, EarlyStop{Metric::itae, lambda, bounds});
    for (int l = 0; l < n; ++l) {
      const std::string what = "mode " + std::to_string(mode) + " lane " + std::to_string(l);
      if (l % 2 == 1 || full[l].position.diverged) {
        if (l % 2 == 1) expect_same(got[l].position, full[l].position, what);
        continue;
      }
      ASSERT_TRUE(got[l].position.stopped) << what;
      EXPECT_GT(cost_metric(got[l]), bounds[l]) << what;
      EXPECT_LE(cost_metric(got[l]), cost_metric(full[l])) << what;
      std::vector<PlatformMetrics> alone(1);
      platform_rollout_batch(model, std::span(&c[l], 1), std::span(&g[l], 1), job.scenarios[0], alone,
                             EarlyStop{Metric::itae, lambda, std::span(&bounds[l], 1)});
      expect_same(alone[0].position, got[l].position, what + " alone");
      EXPECT_EQ(alone[0].itae_orientation, got[l].itae_orientation) << what;
    }
  }
}

// The evaluator's answer, over two scenarios (mean) and under constraints: a candidate it stops costs
// stopped_cost(bound) and truly costs more; one it does not stop costs what evaluate() gives.
TEST(EarlyStop, AStoppedCandidateTrulyCostsMoreThanItsBound) {
  for (const char* extra : {R"(, "scenarios": [{"name": "a"}, {"name": "b", "mass_scale": 1.2}])",
                            R"(, "scenarios": [{"name": "a"}, {"name": "b", "mass_scale": 1.2}], "cost": {"aggregate": "max"})",
                            R"(, "cost": {"constraints": {"max_tension_rate": 3000}})"}) {
    const JobDocument job = short_job(extra);
    const TuningProblem p(job);
    ASSERT_TRUE(p.stops_early());
    const int n = 24;
    const std::vector<double> xs = random_candidates(p, n, 5);
    opt::BatchEvaluator evaluator(2);
    std::vector<double> costs(n), bounded(n), bounds(n);
    evaluator.evaluate(p, xs, costs);
    std::vector<double> sorted = costs;
    std::sort(sorted.begin(), sorted.end());
    for (int i = 0; i < n; ++i) bounds[i] = sorted[static_cast<std::size_t>(i % 4 * n / 4)];  // quartiles
    if (std::string(extra).find("constraints") != std::string::npos) {  // the case must have both kinds
      const double ceiling = metric_bound(job.cost.metric, job.model.simulation.divergence_limit, job.model.simulation.duration);
      EXPECT_GT(std::count_if(costs.begin(), costs.end(), [&](double c) { return c > ceiling; }), 0) << "none violates";
      EXPECT_GT(std::count_if(costs.begin(), costs.end(), [&](double c) { return c < ceiling; }), 0) << "all violate";
    }
    std::vector<char> stopped(n);
    evaluator.evaluate_bounded(p, xs, bounds, bounded, stopped);
    int count = 0;
    for (int i = 0; i < n; ++i) {
      if (stopped[i]) {
        ++count;
        EXPECT_GT(costs[i], bounds[i]) << extra << " candidate " << i;
        EXPECT_EQ(bounded[i], opt::stopped_cost(bounds[i])) << extra;
      } else {
        EXPECT_EQ(bounded[i], costs[i]) << extra << " candidate " << i;
      }
    }
    EXPECT_GT(count, 0) << extra << ": some candidate above its bound should have stopped";
  }
}

opt::Summary run(const JobDocument& job, const std::string& algorithm, bool early, int threads, bool broker = false) {
  const TuningProblem p(job);
  opt::AlgorithmOptions o = job.optimizer.algorithm_options();
  o.algorithm = algorithm;
  o.run.population = 12;
  o.run.iterations = 12;
  o.run.stop.early_stop = early;
  if (broker) {
    opt::EvaluationBroker b(threads);
    opt::EvaluationBroker::Client client(b, nullptr, nullptr, &p);
    return opt::run_algorithm(p, client, o);
  }
  opt::BatchEvaluator e(threads);
  return opt::run_algorithm(p, e, o);
}

// The exact algorithms: with early stop their run is the run without, bit for bit (the best point,
// its cost, the curve), on one or two threads and through the broker; and it stopped candidates.
TEST(EarlyStop, TheExactAlgorithmsRunsAreTheRunsWithout) {
  const JobDocument job = short_job();
  for (const opt::AlgorithmInfo& a : opt::algorithm_registry()) {
    if (a.early_stop != opt::EarlyStopKind::exact) continue;
    const opt::Summary plain = run(job, a.name, false, 2);
    for (int variant = 0; variant < 3; ++variant) {
      const opt::Summary early = run(job, a.name, true, variant == 0 ? 1 : 2, variant == 2);
      const std::string what = std::string(a.name) + " variant " + std::to_string(variant);
      EXPECT_EQ(early.best_x, plain.best_x) << what;
      EXPECT_EQ(early.best_cost, plain.best_cost) << what;
      EXPECT_EQ(early.evaluations, plain.evaluations) << what;
      EXPECT_EQ(early.termination, plain.termination) << what;
      ASSERT_EQ(early.convergence.size(), plain.convergence.size()) << what;
      for (std::size_t k = 0; k < plain.convergence.size(); ++k) {
        EXPECT_EQ(early.convergence[k].evaluations, plain.convergence[k].evaluations) << what;
        EXPECT_EQ(early.convergence[k].best_cost, plain.convergence[k].best_cost) << what;
      }
      EXPECT_GT(early.early_stopped, 0) << what << ": no candidate stopped, so the test shows nothing";
      EXPECT_EQ(plain.early_stopped, 0) << what;
    }
  }
}

// DA's early stop is approximate, but deterministic: the same bits on one thread, two, the broker.
// It stops agents, and a stopped one never becomes Food: every stopped cost is above the run's best,
// and the best is a cost evaluated in full.
TEST(EarlyStop, DragonflysApproximateRunIsDeterministic) {
  const JobDocument job = short_job();
  const opt::Summary one = run(job, "da", true, 1), two = run(job, "da", true, 2), broker = run(job, "da", true, 2, true);
  EXPECT_EQ(one.best_x, two.best_x);
  EXPECT_EQ(one.best_cost, two.best_cost);
  EXPECT_EQ(one.early_stopped, two.early_stopped);
  EXPECT_EQ(one.best_x, broker.best_x);
  EXPECT_EQ(one.early_stopped, broker.early_stopped);
  EXPECT_GT(one.early_stopped, 0);
  const TuningProblem p(job);
  opt::AlgorithmOptions o = job.optimizer.algorithm_options();
  o.run.population = 12, o.run.iterations = 12, o.run.stop.early_stop = true;
  std::vector<double> stopped_costs;
  opt::RunControl control;
  control.on_evaluated = [&](std::span<const double>, std::span<const double> costs, std::span<const char> stopped) {
    for (std::size_t i = 0; i < stopped.size(); ++i)
      if (stopped[i]) stopped_costs.push_back(costs[i]);
  };
  opt::BatchEvaluator e(2);
  const opt::Summary s = opt::run_algorithm(p, e, o, control);
  EXPECT_EQ(s.best_cost, one.best_cost);
  EXPECT_EQ(static_cast<long long>(stopped_costs.size()), s.early_stopped);
  for (double c : stopped_costs) EXPECT_GT(c, s.best_cost);
  std::vector<double> full(1);
  e.evaluate(p, s.best_x, full);
  EXPECT_EQ(full[0], s.best_cost) << "the best is a full evaluation";
}

// compare with early stop: every algorithm must take it (algorithms[i] named); the exact ones' final
// costs are those of the comparison without.
TEST(EarlyStop, ACompareTakesItOnlyWhenEveryAlgorithmDoes) {
  JobDocument job = short_job(R"(, "optimizer": {"early_stop": true, "population": 10, "iterations": 6})");
  CompareOptions o;
  o.algorithms = {"random", "cmaes"};
  o.seeds = 2;
  try {
    run_compare(job, o);
    FAIL() << "cmaes takes no early stop";
  } catch (const JobError& e) {
    EXPECT_EQ(e.path(), "algorithms[1]") << e.what();
  }
  o.algorithms = {"random", "de", "pso"};
  const nlohmann::json with = run_compare(job, o);
  job.optimizer.run.stop.early_stop = false;
  const nlohmann::json without = run_compare(job, o);
  ASSERT_EQ(with["algorithms"].size(), 3u);
  for (std::size_t k = 0; k < 3; ++k)
    EXPECT_EQ(with["algorithms"][k]["final_costs"], without["algorithms"][k]["final_costs"]) << with["algorithms"][k]["algorithm"];
}

void expect_refused(const std::string& text, const std::string& path, const std::string& words) {
  try {
    parse_job_text(text);
    FAIL() << text;
  } catch (const JobError& e) {
    EXPECT_EQ(e.path(), path) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(EarlyStop, TheDocumentRefusesWhatCannotStop) {
  EXPECT_FALSE(parse_job_text("{}").optimizer.run.stop.early_stop) << "off by default";
  EXPECT_TRUE(parse_job_text(R"({"optimizer": {"early_stop": true}})").optimizer.run.stop.early_stop);
  expect_refused(R"({"optimizer": {"early_stop": 1}})", "optimizer.early_stop", "true or false");
  expect_refused(R"({"optimizer": {"early_stop": true, "algorithm": "cmaes"}})", "optimizer.early_stop", "supplies no bound");
  expect_refused(R"({"optimizer": {"early_stop": true}, "cost": {"metric": "rmse"}})", "optimizer.early_stop", "running sums");
  expect_refused(R"({"optimizer": {"early_stop": true}, "problem": {"type": "function", "name": "sphere"}})",
                 "optimizer.early_stop", "test function");
  // make_algorithm says the same for a problem without the capability.
  const JobDocument job = short_job(R"(, "cost": {"metric": "rmse"})");
  const TuningProblem p(job);
  opt::AlgorithmOptions o;
  o.run.stop.early_stop = true;
  EXPECT_THROW(opt::make_algorithm(p, o), std::invalid_argument);
}

}  // namespace
}  // namespace cdpr
