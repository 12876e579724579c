#include "optimizer/dragonfly.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "optimizer/test_functions.hpp"

namespace cdpr::opt {
namespace {

// Wraps a problem and checks every evaluated point against the bounds.
class Checked : public Problem {
 public:
  explicit Checked(const Problem& inner) : inner_(inner), lb_(inner.lower_bounds()), ub_(inner.upper_bounds()) {}
  int dimension() const override { return inner_.dimension(); }
  std::vector<double> lower_bounds() const override { return lb_; }
  std::vector<double> upper_bounds() const override { return ub_; }
  double evaluate_term(std::span<const double> x, int t) const override {
    for (int d = 0; d < dimension(); ++d)
      if (x[d] < lb_[d] || x[d] > ub_[d]) ++violations;
    ++calls;
    return inner_.evaluate_term(x, t);
  }
  mutable std::atomic<long long> calls{0}, violations{0};

 private:
  const Problem& inner_;
  std::vector<double> lb_, ub_;
};

FunctionProblem shifted(TestFunction f, int dim = 10, double shift = 2.0) {
  const auto [lb, ub] = default_bounds(f);
  return FunctionProblem(f, dim, std::vector<double>(dim, shift), lb, ub);
}

DragonflyOptions small(int n = 20, int T = 50, std::uint64_t seed = 3) {
  DragonflyOptions o;
  o.population = n;
  o.iterations = T;
  o.seed = seed;
  return o;
}

TEST(Dragonfly, NeverLeavesTheBoundsAndEvaluatesExactlyNTimesT) {
  for (TestFunction f : {TestFunction::sphere, TestFunction::rastrigin, TestFunction::schwefel}) {
    const FunctionProblem base = shifted(f, 5, 1.0);
    Checked p(base);
    BatchEvaluator eval(2);
    Dragonfly da(p, small(17, 40));
    const Summary s = da.run(eval);
    EXPECT_EQ(p.violations.load(), 0);
    EXPECT_EQ(p.calls.load(), 17 * 40);
    EXPECT_EQ(s.evaluations, 17 * 40);
    EXPECT_EQ(s.termination, Termination::iterations);
    ASSERT_EQ(s.convergence.size(), 40u);
    EXPECT_EQ(s.convergence.back().evaluations, 17 * 40);
    for (std::size_t i = 1; i < s.convergence.size(); ++i)
      EXPECT_LE(s.convergence[i].best_cost, s.convergence[i - 1].best_cost);  // best so far never worsens
  }
}

TEST(Dragonfly, StopsAtMaxEvaluationsWithoutExceedingThem) {
  const FunctionProblem p = shifted(TestFunction::sphere);
  DragonflyOptions o = small(10, 100);
  o.stop.max_evaluations = 95;
  BatchEvaluator eval(1);
  const Summary s = Dragonfly(p, o).run(eval);
  EXPECT_EQ(s.termination, Termination::max_evaluations);
  EXPECT_EQ(s.evaluations, 90);
  EXPECT_EQ(eval.evaluations(), 90);
}

TEST(Dragonfly, StopsAtTargetCost) {
  const FunctionProblem p = shifted(TestFunction::sphere);
  DragonflyOptions o = small(20, 500);
  o.stop.target_cost = 1000.0;
  BatchEvaluator eval(1);
  const Summary s = Dragonfly(p, o).run(eval);
  EXPECT_EQ(s.termination, Termination::target_cost);
  EXPECT_LE(s.best_cost, 1000.0);
  EXPECT_LT(s.iterations, 500);
  EXPECT_GT(s.convergence[s.convergence.size() - 2].best_cost, 1000.0);  // it stopped at the first chance
}

class Slow : public Problem {
 public:
  int dimension() const override { return 2; }
  std::vector<double> lower_bounds() const override { return {-1, -1}; }
  std::vector<double> upper_bounds() const override { return {1, 1}; }
  double evaluate_term(std::span<const double> x, int) const override {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    return x[0] * x[0] + x[1] * x[1];
  }
};

TEST(Dragonfly, StopsAtMaxSeconds) {
  Slow p;
  DragonflyOptions o = small(5, 10000);
  o.stop.max_seconds = 0.1;
  BatchEvaluator eval(1);
  const Summary s = Dragonfly(p, o).run(eval);
  EXPECT_EQ(s.termination, Termination::max_seconds);
  EXPECT_GE(s.wall_s, 0.1);
  EXPECT_LT(s.iterations, 100);  // 10 ms a batch: far fewer than 10000 iterations ran
}

TEST(Dragonfly, CancelTakesEffectBetweenBatches) {
  const FunctionProblem p = shifted(TestFunction::rastrigin);
  std::atomic<bool> cancel{false};
  RunControl control;
  control.cancel = &cancel;
  control.on_iteration = [&](const ConvergencePoint& pt) {
    if (pt.iteration == 7) cancel = true;
  };
  BatchEvaluator eval(2);
  const Summary s = Dragonfly(p, small(20, 100)).run(eval, control);
  EXPECT_EQ(s.termination, Termination::cancelled);
  EXPECT_EQ(s.iterations, 7);
  EXPECT_EQ(s.evaluations, 140);
}

void expect_same_run(const Summary& a, const Summary& b) {
  EXPECT_EQ(a.best_cost, b.best_cost);
  EXPECT_EQ(a.best_x, b.best_x);
  EXPECT_EQ(a.evaluations, b.evaluations);
  ASSERT_EQ(a.convergence.size(), b.convergence.size());
  for (std::size_t i = 0; i < a.convergence.size(); ++i) {
    EXPECT_EQ(a.convergence[i].iteration, b.convergence[i].iteration);
    EXPECT_EQ(a.convergence[i].evaluations, b.convergence[i].evaluations);
    EXPECT_EQ(a.convergence[i].best_cost, b.convergence[i].best_cost) << "iteration " << i + 1;
  }
}

TEST(Dragonfly, RestoredRunContinuesBitIdentically) {
  for (DragonflyVariant variant : {DragonflyVariant::standard, DragonflyVariant::reference_code}) {
    const FunctionProblem p = shifted(TestFunction::ackley);
    DragonflyOptions o = small(25, 80);
    o.variant = variant;
    BatchEvaluator eval(2);
    const Summary whole = Dragonfly(p, o).run(eval);

    std::atomic<bool> cancel{false};
    RunControl control;
    control.cancel = &cancel;
    control.on_iteration = [&](const ConvergencePoint& pt) { cancel = pt.iteration == 33; };
    Dragonfly first(p, o);
    first.run(eval, control);
    const DragonflyState saved = first.state();  // a copy, as a checkpoint would store it

    Dragonfly second(p, o);
    second.restore(saved);
    expect_same_run(second.run(eval), whole);
  }
}

TEST(Dragonfly, SameSeedSameResultOnOneOrTwoThreadsAndRunAfterRun) {
  const FunctionProblem p = shifted(TestFunction::griewank);
  BatchEvaluator one(1), two(2);
  const Summary a = Dragonfly(p, small()).run(one);
  const Summary b = Dragonfly(p, small()).run(two);
  const Summary c = Dragonfly(p, small()).run(two);
  expect_same_run(a, b);
  expect_same_run(a, c);
  const Summary other = Dragonfly(p, small(20, 50, 4)).run(one);
  EXPECT_NE(other.best_cost, a.best_cost);
}

TEST(Dragonfly, ReferenceCodeVariantDiffersOnlyWhereTheStaleCohesionBites) {
  const FunctionProblem p = shifted(TestFunction::rastrigin);
  // Two agents can never have two neighbours, so DA.m's stale buffer is never read: identical runs.
  {
    DragonflyOptions o = small(2, 200);
    BatchEvaluator eval(1);
    Dragonfly standard(p, o);
    o.variant = DragonflyVariant::reference_code;
    Dragonfly reference(p, o);
    expect_same_run(standard.run(eval), reference.run(eval));
    EXPECT_EQ(reference.state().first_stale_iteration, 0);
    EXPECT_EQ(standard.state().positions, reference.state().positions);
  }
  // A real swarm: identical through the iteration whose moves first read a stale column, different after.
  DragonflyOptions o = small(30, 200);
  BatchEvaluator eval(2);
  Dragonfly standard(p, o);
  o.variant = DragonflyVariant::reference_code;
  Dragonfly reference(p, o);
  const Summary s = standard.run(eval), r = reference.run(eval);
  const int bite = reference.state().first_stale_iteration;
  ASSERT_GT(bite, 0);
  // Positions evaluated at iteration k + 1 were moved at iteration k: curves agree through `bite`.
  for (int k = 0; k < bite; ++k) EXPECT_EQ(s.convergence[k].best_cost, r.convergence[k].best_cost) << k + 1;
  EXPECT_NE(standard.state().positions, reference.state().positions);
}

TEST(Dragonfly, ValidationNamesTheField) {
  const FunctionProblem p = shifted(TestFunction::sphere);
  DragonflyOptions o;
  o.population = 1;
  ASSERT_TRUE(o.validate());
  EXPECT_EQ(o.validate()->field, "population");
  EXPECT_THROW(Dragonfly(p, o), std::invalid_argument);
  o = DragonflyOptions{};
  o.iterations = 0;
  EXPECT_EQ(o.validate()->field, "iterations");
  o = DragonflyOptions{};
  o.stop.max_seconds = -1;
  EXPECT_EQ(o.validate()->field, "max_seconds");
  const FunctionProblem inverted(TestFunction::sphere, 2, {}, 5.0, -5.0);
  EXPECT_THROW(Dragonfly(inverted, DragonflyOptions{}), std::invalid_argument);
}

// The floor every method must beat: the best of the same number of uniform samples.
double random_search(const Problem& p, long long budget, std::uint64_t seed) {
  Random rng(seed);
  const auto lb = p.lower_bounds(), ub = p.upper_bounds();
  std::vector<double> x(p.dimension());
  double best = INFINITY;
  for (long long i = 0; i < budget; ++i) {
    for (int d = 0; d < p.dimension(); ++d) x[d] = rng.uniform(lb[d], ub[d]);
    best = std::min(best, p.evaluate_term(x, 0));
  }
  return best;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// 10-D, shift 2, 30 agents × 500 iterations, 7 seeds; medians, so a single unlucky seed cannot decide.
// Margins: our DA (and a plain transliteration of DA.m) reach sphere ≈ 1–5 from ≈ 1e4 at the first
// iteration, rastrigin ≈ 10–40 from ≈ 120, ackley ≈ 2–3 from ≈ 19.5; random search with the same 15 000
// evaluations stays near sphere ≈ 3e3, rastrigin ≈ 60, ackley ≈ 15. The asserted factors leave 3–10×
// room on each of those.
TEST(Dragonfly, ClearlyImprovesOnShiftedSphereRastriginAckley) {
  struct Case {
    TestFunction f;
    double vs_first;   // median final / median first-iteration best must be below this
    double vs_random;  // median final / median random-search best must be below this
  };
  for (const Case& c : {Case{TestFunction::sphere, 1e-2, 0.1}, Case{TestFunction::rastrigin, 0.5, 0.8},
                        Case{TestFunction::ackley, 0.5, 0.5}}) {
    const FunctionProblem p = shifted(c.f);
    std::vector<double> final_best, first_best, random_best;
    BatchEvaluator eval(2);
    for (std::uint64_t seed = 1; seed <= 7; ++seed) {
      const Summary s = Dragonfly(p, small(30, 500, seed)).run(eval);
      final_best.push_back(s.best_cost);
      first_best.push_back(s.convergence.front().best_cost);
      random_best.push_back(random_search(p, 15000, seed + 100));
    }
    EXPECT_LT(median(final_best), c.vs_first * median(first_best)) << static_cast<int>(c.f);
    EXPECT_LT(median(final_best), c.vs_random * median(random_best)) << static_cast<int>(c.f);
  }
}

}  // namespace
}  // namespace cdpr::opt
