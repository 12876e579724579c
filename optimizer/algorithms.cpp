#include "optimizer/algorithms.hpp"

#include <climits>
#include <cmath>
#include <stdexcept>

#include "optimizer/baselines.hpp"
#include "optimizer/random.hpp"
#include "optimizer/tracker.hpp"

namespace cdpr::opt {

AlgorithmState Algorithm::state() const { throw std::logic_error("this algorithm does not checkpoint"); }

void Algorithm::restore(const AlgorithmState&) {
  throw std::invalid_argument("state: this algorithm does not resume from a checkpoint");
}

namespace {

// Uniform sampling in batches of `population`: the floor every method must beat.
Summary run_random(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& o,
                   const RunControl& control) {
  const long long budget = o.run.budget();
  const int n = o.run.population, d = problem.dimension();
  Tracker tracker(problem, evaluator, budget, o.run.stop, control, n);
  Random rng(o.run.seed);
  const auto lb = problem.lower_bounds(), ub = problem.upper_bounds();
  std::vector<double> xs(static_cast<std::size_t>(n) * d), costs(static_cast<std::size_t>(n)), bounds;
  try {
    while (tracker.remaining() > 0) {
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < d; ++j) xs[static_cast<std::size_t>(i) * d + j] = rng.uniform(lb[j], ub[j]);
      // Early stop, exact: only a cost below the best so far enters the result.
      if (tracker.early_stop()) bounds.assign(static_cast<std::size_t>(n), tracker.best_cost());
      tracker.evaluate(xs, costs, bounds);
    }
  } catch (const StopRun& stop) {
    return tracker.summary(stop.reason, "random");
  }
  return tracker.summary(Termination::max_evaluations, "random");
}

// DA: its own iterations, its state kept between them, so it checkpoints.
class DragonflyAlgorithm final : public Algorithm {
 public:
  DragonflyAlgorithm(const Problem& problem, const AlgorithmOptions& o) : da_(problem, with_budget(o)) {}
  Summary run(Evaluator& evaluator, const RunControl& control) override { return da_.run(evaluator, control); }
  bool checkpoints() const override { return true; }
  AlgorithmState state() const override { return da_.state(); }
  void restore(const AlgorithmState& state) override { da_.restore(std::get<DragonflyState>(state)); }

 private:
  static DragonflyOptions with_budget(const AlgorithmOptions& o) {
    DragonflyOptions d{o.run, o.dragonfly};
    d.stop.max_evaluations = o.run.budget();
    return d;
  }
  Dragonfly da_;
};

// An algorithm that runs start to end in one call (a library's optimiser, random sampling).
template <Summary (*Run)(const Problem&, Evaluator&, const AlgorithmOptions&, const RunControl&)>
class OneShot final : public Algorithm {
 public:
  OneShot(const Problem& problem, const AlgorithmOptions& o) : problem_(problem), options_(o) {}
  Summary run(Evaluator& evaluator, const RunControl& control) override {
    return Run(problem_, evaluator, options_, control);
  }

 private:
  const Problem& problem_;
  AlgorithmOptions options_;
};

template <class A>
std::unique_ptr<Algorithm> make(const Problem& problem, const AlgorithmOptions& o) {
  return std::make_unique<A>(problem, o);
}

// Own costs (OwnCost). Each formula is the algorithm's dominant term with a constant fitted, on the
// high side, to scripts/algorithm-costs.sh (sphere, one thread, dimension 10 to 400, population 8 to
// 4 000); computed in double, so nothing wraps, and saturated on the way out.
long long saturate(double x) { return x >= 9.2e18 ? LLONG_MAX : static_cast<long long>(x); }

OwnCost cost_of(double state, double generations, double per_generation_ns, double per_evaluation_ns, double evaluations) {
  return {saturate(state), saturate(generations * per_generation_ns + evaluations * per_evaluation_ns),
          saturate(per_generation_ns)};
}

// Population methods whose work is O(d) an evaluation: A + B·d ns each; they hold P × d values.
template <int A, int B>
OwnCost per_evaluation(const RunShape& s) {
  const double d = static_cast<double>(s.dimension), P = static_cast<double>(s.population);
  return cost_of(P * d, 0, P * (A + B * d), A + B * d, static_cast<double>(s.evaluations));
}

// DA: the neighbour search compares every pair of the P dragonflies each iteration (≈ 19 ns a pair at
// d = 10, 35 at d = 100).
OwnCost da_cost(const RunShape& s) {
  const double P = static_cast<double>(s.population), d = static_cast<double>(s.dimension);
  return cost_of(P * d, std::ceil(static_cast<double>(s.evaluations) / P), P * P * (16 + 0.2 * d), 0, 0);
}

// NSGA-II (pagmo): the non-dominated sort of parents and offspring, M·(2P)² comparisons a generation
// (≈ 15 ns each: 0.47 s at P = 2 000) and up to (2P)² dominance indices (RSS 414 MB at P = 4 000).
// pagmo's NSGA-II pairs its population for crowded tournaments: a multiple of 4, at least 8.
std::optional<OptionError> nsga2_rules(const AlgorithmOptions& o) {
  const int P = o.run.population;
  if (P < 8 || P % 4 != 0) return OptionError{"population", "expected a multiple of 4, at least 8 (NSGA-II's population), found " + std::to_string(P)};
  return std::nullopt;
}

OwnCost nsga2_cost(const RunShape& s) {
  const double P = static_cast<double>(s.population), d = static_cast<double>(s.dimension);
  const double pairs = 4 * P * P;
  return cost_of(pairs + P * d, std::ceil(static_cast<double>(s.evaluations) / P), 15 * static_cast<double>(s.objectives) * pairs,
                 0, 0);
}

// CMA-ES (pagmo): sampling and the rank-μ update are λ·d² a generation (≈ 60 ns each), the
// eigen-decomposition d³ (≈ 3 ns each: 24 ms at d = 200, 150 ms at d = 400); C and B are d² each.
OwnCost cmaes_cost(const RunShape& s) {
  const double lambda = static_cast<double>(s.population), d = static_cast<double>(s.dimension);
  return cost_of(2 * d * d + lambda * d, std::ceil(static_cast<double>(s.evaluations) / lambda),
                 3 * d * d * d + 60 * lambda * d * d, 0, 0);
}

// DIRECT (NLopt): every evaluation a new rectangle of ≈ 2d + 10 values kept to the end (RSS 142 MB
// at 400 000 evaluations, d = 10); ≈ 500·d ns each.
OwnCost direct_cost(const RunShape& s) {
  const double e = static_cast<double>(s.evaluations), d = static_cast<double>(s.dimension);
  return cost_of(e * (2 * d + 10), 0, 0, 500 * d, e);
}

// MLSL (NLopt): every sample kept (d + 1 values), ≈ 200·d ns an evaluation.
OwnCost mlsl_cost(const RunShape& s) {
  const double e = static_cast<double>(s.evaluations), d = static_cast<double>(s.dimension);
  return cost_of(e * (d + 1), 0, 0, 200 * d, e);
}

// BOBYQA (NLopt): quadratic models through 2d + 1 points, O(d²) an evaluation and (3d)² values.
OwnCost bobyqa_cost(const RunShape& s) {
  const double d = static_cast<double>(s.dimension);
  return cost_of(9 * d * d, 0, 0, 10 * d * d, static_cast<double>(s.evaluations));
}

}  // namespace

const std::vector<AlgorithmInfo>& algorithm_registry() {
  // name, library, description, checkpoints, multi-objective, factory, own cost (, own rules)
  static const std::vector<AlgorithmInfo> registry = {
      {"da", "cdpr-tune", "Dragonfly Algorithm (dragonfly.md), the paper's optimizer",
       true, false, make<DragonflyAlgorithm>, da_cost, nullptr, EarlyStopKind::approximate},
      {"random", "cdpr-tune", "uniform random sampling in batches of the population: the floor",
       false, false, make<OneShot<run_random>>, per_evaluation<100, 5>, nullptr, EarlyStopKind::exact},
      {"crs2", "NLopt", "controlled random search with local mutation (GN_CRS2_LM)",
       false, false, make<OneShot<run_nlopt>>, per_evaluation<1000, 250>},
      {"direct", "NLopt", "DIRECT, Lipschitzian box division (GN_DIRECT)",
       false, false, make<OneShot<run_nlopt>>, direct_cost},
      {"direct_l", "NLopt", "DIRECT-L, locally biased (GN_DIRECT_L)",
       false, false, make<OneShot<run_nlopt>>, direct_cost},
      {"isres", "NLopt", "improved stochastic ranking evolution strategy (GN_ISRES)",
       false, false, make<OneShot<run_nlopt>>, per_evaluation<1000, 300>},
      {"esch", "NLopt", "evolutionary algorithm (GN_ESCH)",
       false, false, make<OneShot<run_nlopt>>, per_evaluation<1000, 25>},
      {"mlsl", "NLopt", "multi-level single-linkage, low-discrepancy starts, SBPLX local (GN_MLSL_LDS)",
       false, false, make<OneShot<run_nlopt>>, mlsl_cost},
      {"sbplx", "NLopt", "Subplex, local, from the box centre (LN_SBPLX)",
       false, false, make<OneShot<run_nlopt>>, per_evaluation<1000, 100>},
      {"bobyqa", "NLopt", "BOBYQA, local quadratic models, from the box centre (LN_BOBYQA)",
       false, false, make<OneShot<run_nlopt>>, bobyqa_cost},
      {"pso", "pagmo2", "particle swarm, generational, batch-evaluated (pso_gen)",
       false, false, make<OneShot<run_pso>>, per_evaluation<1000, 70>, nullptr, EarlyStopKind::exact},
      {"cmaes", "pagmo2", "covariance matrix adaptation evolution strategy",
       false, false, make<OneShot<run_cmaes>>, cmaes_cost},
      {"de", "pagmo2", "differential evolution (rand/1/exp)",
       false, false, make<OneShot<run_de>>, per_evaluation<1000, 25>, nullptr, EarlyStopKind::exact},
      {"sade", "pagmo2", "self-adaptive differential evolution (jDE)",
       false, false, make<OneShot<run_sade>>, per_evaluation<1000, 25>, nullptr, EarlyStopKind::exact},
      {"abc", "pagmo2", "artificial bee colony",
       false, false, make<OneShot<run_abc>>, per_evaluation<1500, 10>},
      {"gwo", "pagmo2", "grey wolf optimizer",
       false, false, make<OneShot<run_gwo>>, per_evaluation<1000, 220>},
      {"nsga2", "pagmo2", "NSGA-II, multi-objective: the Pareto front of optimizer.objectives",
       false, true, make<OneShot<run_nsga2>>, nsga2_cost, nsga2_rules},
  };

  return registry;
}

const AlgorithmInfo* find_algorithm(std::string_view name) {
  for (const AlgorithmInfo& a : algorithm_registry())
    if (name == a.name) return &a;
  return nullptr;
}

const std::vector<std::string>& algorithm_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const AlgorithmInfo& a : algorithm_registry()) out.emplace_back(a.name);
    return out;
  }();
  return names;
}

std::string algorithm_list() {
  std::string list;
  for (const auto& n : algorithm_names()) list += (list.empty() ? "" : ", ") + n;
  return list;
}

const char* to_string(EarlyStopKind k) {
  return k == EarlyStopKind::exact ? "exact" : k == EarlyStopKind::approximate ? "approximate" : "none";
}

std::string early_stop_list() {
  std::string list;
  for (const AlgorithmInfo& a : algorithm_registry())
    if (a.early_stop != EarlyStopKind::none)
      list += (list.empty() ? "" : ", ") + std::string(a.name) + " (" + to_string(a.early_stop) + ")";
  return list;
}

std::unique_ptr<Algorithm> make_algorithm(const Problem& problem, const AlgorithmOptions& o) {
  if (const auto err = o.run.validate()) throw std::invalid_argument(err->field + ": " + err->message);
  const AlgorithmInfo* info = find_algorithm(o.algorithm);
  if (!info) throw std::invalid_argument("algorithm: unknown \"" + o.algorithm + "\" (expected one of " + algorithm_list() + ")");
  if (info->validate)
    if (const auto err = info->validate(o)) throw std::invalid_argument(err->field + ": " + err->message);
  if (info->multi_objective != (problem.objectives() > 1))
    throw std::invalid_argument(std::string("algorithm: ") + info->name +
                                (info->multi_objective ? " needs 2 or more objectives (optimizer.objectives)"
                                                       : " takes one objective; use nsga2 for several"));
  if (o.run.stop.early_stop && info->early_stop == EarlyStopKind::none)
    throw std::invalid_argument(std::string("early_stop: ") + info->name + " supplies no bound to stop a candidate under (" +
                                early_stop_list() + " do)");
  if (o.run.stop.early_stop && !problem.stops_early())
    throw std::invalid_argument("early_stop: this problem cannot stop a candidate early (a tuning problem scored by itae, iae or ise can)");
  return info->make(problem, o);
}

Summary run_algorithm(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& o,
                      const RunControl& control) {
  return make_algorithm(problem, o)->run(evaluator, control);
}

}  // namespace cdpr::opt
