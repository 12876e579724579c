#include "optimizer/algorithms.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <limits>
#include <set>
#include <stdexcept>

#include "optimizer/test_functions.hpp"

namespace cdpr::opt {
namespace {

// Counts every evaluation and every point outside the bounds, whatever the library says.
class Audited : public Problem {
 public:
  Audited() : inner_(TestFunction::rastrigin, 4, std::vector<double>(4, 1.5), -5.12, 5.12) {}
  int dimension() const override { return 4; }
  std::vector<double> lower_bounds() const override { return inner_.lower_bounds(); }
  std::vector<double> upper_bounds() const override { return inner_.upper_bounds(); }
  double evaluate_term(std::span<const double> x, int t) const override {
    ++calls;
    for (int d = 0; d < 4; ++d)
      if (x[d] < -5.12 || x[d] > 5.12) ++outside;
    return inner_.evaluate_term(x, t);
  }
  mutable std::atomic<long long> calls{0}, outside{0};

 private:
  FunctionProblem inner_;
};

// The single-objective algorithms (the problems below have one objective; nsga2 has its own tests).
std::vector<std::string> single_objective_names() {
  std::vector<std::string> out;
  for (const AlgorithmInfo& a : algorithm_registry())
    if (!a.multi_objective) out.emplace_back(a.name);
  return out;
}

AlgorithmOptions options(const std::string& name, std::uint64_t seed = 3) {
  AlgorithmOptions o;
  o.algorithm = name;
  o.run.population = 12;
  o.run.iterations = 25;  // budget 300
  o.run.seed = seed;
  return o;
}

TEST(Algorithms, EveryAlgorithmRespectsBoundsAndBudget) {
  for (const std::string& name : single_objective_names()) {
    Audited p;
    BatchEvaluator eval(2);
    const Summary s = run_algorithm(p, eval, options(name));
    EXPECT_EQ(p.outside.load(), 0) << name;
    EXPECT_LE(p.calls.load(), 300) << name;
    EXPECT_EQ(s.evaluations, p.calls.load()) << name << ": the summary counts what was evaluated";
    EXPECT_GT(s.evaluations, 0) << name;
    ASSERT_FALSE(s.convergence.empty()) << name;
    EXPECT_EQ(s.convergence.back().evaluations, s.evaluations) << name;
    for (std::size_t i = 1; i < s.convergence.size(); ++i)
      EXPECT_LE(s.convergence[i].best_cost, s.convergence[i - 1].best_cost) << name;
    ASSERT_EQ(s.best_x.size(), 4u) << name;
    EXPECT_EQ(s.best_cost, FunctionProblem(TestFunction::rastrigin, 4, std::vector<double>(4, 1.5), -5.12, 5.12)
                               .evaluate_term(s.best_x, 0))
        << name << ": best_x is the point that scored best_cost";
  }
}

// A cost that is NaN is an error for every algorithm, DA included (it used to ignore it: a NaN is
// never below Food's cost nor above Enemy's), and the message says which evaluation it was.
TEST(Algorithms, ANaNCostIsAnErrorForEveryAlgorithm) {
  class AllNaN : public Problem {
   public:
    int dimension() const override { return 2; }
    std::vector<double> lower_bounds() const override { return {-1, -1}; }
    std::vector<double> upper_bounds() const override { return {1, 1}; }
    double evaluate_term(std::span<const double>, int) const override { return std::numeric_limits<double>::quiet_NaN(); }
  };
  for (const std::string& name : single_objective_names()) {
    AllNaN p;
    BatchEvaluator eval(1);
    try {
      run_algorithm(p, eval, options(name));
      ADD_FAILURE() << name << " ran on through NaN costs";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("NaN"), std::string::npos) << name << ": " << e.what();
    }
  }
}

TEST(Algorithms, SameSeedSameResultOnAnyThreadCount) {
  for (const std::string& name : single_objective_names()) {
    Audited p;
    BatchEvaluator one(1), two(2);
    const Summary a = run_algorithm(p, one, options(name, 7));
    const Summary b = run_algorithm(p, two, options(name, 7));
    EXPECT_EQ(a.best_cost, b.best_cost) << name;
    EXPECT_EQ(a.best_x, b.best_x) << name;
    EXPECT_EQ(a.evaluations, b.evaluations) << name;
    ASSERT_EQ(a.convergence.size(), b.convergence.size()) << name;
    for (std::size_t i = 0; i < a.convergence.size(); ++i)
      EXPECT_EQ(a.convergence[i].best_cost, b.convergence[i].best_cost) << name;
  }
}

TEST(Algorithms, ExplicitMaxEvaluationsIsTheBudget) {
  Audited p;
  BatchEvaluator eval(1);
  AlgorithmOptions o = options("crs2");
  o.run.stop.max_evaluations = 77;
  const Summary s = run_algorithm(p, eval, o);
  EXPECT_EQ(s.evaluations, 77);
  EXPECT_EQ(s.termination, Termination::max_evaluations);
  EXPECT_THROW(run_algorithm(p, eval, options("simulated_annealing")), std::invalid_argument);
}

// The registry: one entry per name; checkpointing is a capability an entry declares and its
// algorithm honours — a run stopped after some iterations, saved and restored into a fresh instance,
// ends bit-identically to one uninterrupted run; an algorithm that does not checkpoint refuses a state.
TEST(Algorithms, RegistryCheckpointsWhereItSaysSo) {
  std::set<std::string> seen;
  for (const AlgorithmInfo& info : algorithm_registry()) {
    EXPECT_TRUE(seen.insert(info.name).second) << info.name << " registered twice";
    EXPECT_EQ(find_algorithm(info.name), &info);
    if (info.multi_objective) continue;  // (nsga2: below)
    Audited p;
    BatchEvaluator eval(2);
    const auto algorithm = make_algorithm(p, options(info.name));
    EXPECT_EQ(algorithm->checkpoints(), info.checkpoints) << info.name;
    if (!info.checkpoints) {
      const auto da = make_algorithm(p, options("da"));
      EXPECT_THROW(algorithm->restore(da->state()), std::invalid_argument) << info.name;
      continue;
    }
    const Summary whole = make_algorithm(p, options(info.name))->run(eval, {});
    std::atomic<bool> cancel{false};
    RunControl stop_early;
    stop_early.cancel = &cancel;
    int iterations = 0;
    stop_early.on_iteration = [&](const ConvergencePoint&) { cancel = ++iterations == 10; };
    const auto first = make_algorithm(p, options(info.name));
    EXPECT_EQ(first->run(eval, stop_early).termination, Termination::cancelled);
    const AlgorithmState saved = first->state();
    const auto second = make_algorithm(p, options(info.name));
    second->restore(saved);
    const Summary rest = second->run(eval, {});
    EXPECT_EQ(rest.best_cost, whole.best_cost) << info.name;
    EXPECT_EQ(rest.best_x, whole.best_x) << info.name;
    EXPECT_EQ(rest.evaluations, whole.evaluations) << info.name;
    ASSERT_EQ(rest.convergence.size(), whole.convergence.size()) << info.name;
    for (std::size_t i = 0; i < rest.convergence.size(); ++i) {
      EXPECT_EQ(rest.convergence[i].best_cost, whole.convergence[i].best_cost) << info.name << " point " << i;
      EXPECT_EQ(rest.convergence[i].evaluations, whole.convergence[i].evaluations) << info.name << " point " << i;
    }
  }
}

// Cancelled before its first evaluation, every algorithm reports nothing evaluated: no best point,
// no curve point (there is no cost to draw).
TEST(Algorithms, StoppedBeforeTheFirstEvaluationEveryAlgorithmReportsNothing) {
  for (const std::string& name : single_objective_names()) {
    Audited p;
    BatchEvaluator eval(1);
    std::atomic<bool> cancel{true};
    RunControl control;
    control.cancel = &cancel;
    const Summary s = run_algorithm(p, eval, options(name), control);
    EXPECT_EQ(s.termination, Termination::cancelled) << name;
    EXPECT_EQ(s.evaluations, 0) << name;
    EXPECT_EQ(p.calls.load(), 0) << name;
    EXPECT_TRUE(s.best_x.empty()) << name;
    EXPECT_TRUE(s.convergence.empty()) << name;
  }
}

// Schaffer's problem N.1: f1 = x², f2 = (x − 2)² on [−5, 5]; its Pareto set is [0, 2].
class Schaffer : public Problem {
 public:
  int dimension() const override { return 1; }
  std::vector<double> lower_bounds() const override { return {-5}; }
  std::vector<double> upper_bounds() const override { return {5}; }
  double evaluate_term(std::span<const double> x, int) const override { return x[0] * x[0]; }
  int objectives() const override { return 2; }
  void evaluate_term_objectives_batch(std::span<const double> xs, int count, int, std::span<double> out) const override {
    for (int i = 0; i < count; ++i) {
      ++calls;
      out[2 * i] = xs[i] * xs[i];
      out[2 * i + 1] = (xs[i] - 2) * (xs[i] - 2);
    }
  }
  void combine_objectives(std::span<const double> v, std::span<double> out) const override {
    out[0] = v[0], out[1] = v[1];
  }
  mutable std::atomic<long long> calls{0};
};

TEST(Algorithms, Nsga2FindsTheParetoFrontThroughTheTracker) {
  AlgorithmOptions o = options("nsga2");
  o.run.population = 24;
  o.run.iterations = 20;  // budget 480
  Schaffer p;
  BatchEvaluator one(1), two(2);
  const Summary a = run_algorithm(p, one, o);
  EXPECT_EQ(a.evaluations, p.calls.load()) << "every evaluation through the one counter";
  EXPECT_LE(a.evaluations, 480);
  ASSERT_GE(a.pareto.size(), 10u);
  for (std::size_t i = 0; i < a.pareto.size(); ++i) {
    const auto& q = a.pareto[i];
    EXPECT_GE(q.x[0], -0.05) << i;  // the Pareto set, up to what 20 generations reach
    EXPECT_LE(q.x[0], 2.05) << i;
    EXPECT_EQ(q.f[0], q.x[0] * q.x[0]);
    for (const auto& r : a.pareto)  // mutually non-dominated
      EXPECT_FALSE(r.f[0] <= q.f[0] && r.f[1] <= q.f[1] && (r.f[0] < q.f[0] || r.f[1] < q.f[1]));
    if (i > 0) {
      EXPECT_LT(a.pareto[i - 1].f[0], q.f[0]) << "in order of the first objective";
    }
  }
  const Summary b = run_algorithm(p, two, o);
  ASSERT_EQ(a.pareto.size(), b.pareto.size());
  for (std::size_t i = 0; i < a.pareto.size(); ++i) EXPECT_EQ(a.pareto[i].x, b.pareto[i].x) << "thread count changed a bit";
  // One objective to a multi-objective algorithm, or several to a single-objective one: refused.
  Audited single;
  EXPECT_THROW(make_algorithm(single, o), std::invalid_argument);
  EXPECT_THROW(make_algorithm(p, options("da")), std::invalid_argument);
  o.run.population = 10;
  EXPECT_THROW(run_algorithm(p, one, o), std::invalid_argument);
}

}  // namespace
}  // namespace cdpr::opt
