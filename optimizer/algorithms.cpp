#include "optimizer/algorithms.hpp"

#include <stdexcept>

#include "optimizer/baselines.hpp"
#include "optimizer/random.hpp"
#include "optimizer/tracker.hpp"

namespace cdpr::opt {

AlgorithmState Algorithm::state() const { throw std::logic_error("this algorithm does not checkpoint"); }

void Algorithm::restore(const AlgorithmState&) {
  throw std::invalid_argument("state: this algorithm does not resume from a checkpoint");
}

long long budget_of(const AlgorithmOptions& o) {
  const long long full = static_cast<long long>(o.dragonfly.population) * o.dragonfly.iterations;
  return o.dragonfly.stop.max_evaluations ? *o.dragonfly.stop.max_evaluations : full;
}

namespace {

// Uniform sampling in batches of `population`: the floor every method must beat.
Summary run_random(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& o,
                   const RunControl& control) {
  const long long budget = budget_of(o);
  const int n = o.dragonfly.population, d = problem.dimension();
  Tracker tracker(problem, evaluator, budget, o.dragonfly.stop, control, n);
  Random rng(o.dragonfly.seed);
  const auto lb = problem.lower_bounds(), ub = problem.upper_bounds();
  std::vector<double> xs(static_cast<std::size_t>(n) * d), costs(static_cast<std::size_t>(n));
  try {
    while (tracker.remaining() > 0) {
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < d; ++j) xs[static_cast<std::size_t>(i) * d + j] = rng.uniform(lb[j], ub[j]);
      tracker.evaluate(xs, costs);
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
    DragonflyOptions d = o.dragonfly;
    d.stop.max_evaluations = budget_of(o);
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

}  // namespace

const std::vector<AlgorithmInfo>& algorithm_registry() {
  // name, library, description, checkpoints, multi-objective, factory
  static const std::vector<AlgorithmInfo> registry = {
      {"da", "cdpr-tune", "Dragonfly Algorithm (dragonfly.md), the paper's optimizer",
       true, false, make<DragonflyAlgorithm>},
      {"random", "cdpr-tune", "uniform random sampling in batches of the population: the floor",
       false, false, make<OneShot<run_random>>},
      {"crs2", "NLopt", "controlled random search with local mutation (GN_CRS2_LM)",
       false, false, make<OneShot<run_nlopt>>},
      {"direct", "NLopt", "DIRECT, Lipschitzian box division (GN_DIRECT)",
       false, false, make<OneShot<run_nlopt>>},
      {"direct_l", "NLopt", "DIRECT-L, locally biased (GN_DIRECT_L)",
       false, false, make<OneShot<run_nlopt>>},
      {"isres", "NLopt", "improved stochastic ranking evolution strategy (GN_ISRES)",
       false, false, make<OneShot<run_nlopt>>},
      {"esch", "NLopt", "evolutionary algorithm (GN_ESCH)",
       false, false, make<OneShot<run_nlopt>>},
      {"mlsl", "NLopt", "multi-level single-linkage, low-discrepancy starts, SBPLX local (GN_MLSL_LDS)",
       false, false, make<OneShot<run_nlopt>>},
      {"sbplx", "NLopt", "Subplex, local, from the box centre (LN_SBPLX)",
       false, false, make<OneShot<run_nlopt>>},
      {"bobyqa", "NLopt", "BOBYQA, local quadratic models, from the box centre (LN_BOBYQA)",
       false, false, make<OneShot<run_nlopt>>},
      {"pso", "pagmo2", "particle swarm, generational, batch-evaluated (pso_gen)",
       false, false, make<OneShot<run_pagmo>>},
      {"cmaes", "pagmo2", "covariance matrix adaptation evolution strategy",
       false, false, make<OneShot<run_pagmo>>},
      {"de", "pagmo2", "differential evolution (rand/1/exp)",
       false, false, make<OneShot<run_pagmo>>},
      {"sade", "pagmo2", "self-adaptive differential evolution (jDE)",
       false, false, make<OneShot<run_pagmo>>},
      {"abc", "pagmo2", "artificial bee colony",
       false, false, make<OneShot<run_pagmo>>},
      {"gwo", "pagmo2", "grey wolf optimizer",
       false, false, make<OneShot<run_pagmo>>},
      {"nsga2", "pagmo2", "NSGA-II, multi-objective: the Pareto front of optimizer.objectives",
       false, true, make<OneShot<run_nsga2>>},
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

std::unique_ptr<Algorithm> make_algorithm(const Problem& problem, const AlgorithmOptions& o) {
  if (const auto err = o.dragonfly.validate()) throw std::invalid_argument(err->field + ": " + err->message);
  const AlgorithmInfo* info = find_algorithm(o.algorithm);
  if (!info) throw std::invalid_argument("algorithm: unknown \"" + o.algorithm + "\" (expected one of " + algorithm_list() + ")");
  if (info->multi_objective != (problem.objectives() > 1))
    throw std::invalid_argument(std::string("algorithm: ") + info->name +
                                (info->multi_objective ? " needs 2 or more objectives (optimizer.objectives)"
                                                       : " takes one objective; use nsga2 for several"));
  return info->make(problem, o);
}

Summary run_algorithm(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& o,
                      const RunControl& control) {
  return make_algorithm(problem, o)->run(evaluator, control);
}

}  // namespace cdpr::opt
