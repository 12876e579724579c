#include "optimizer/algorithms.hpp"

#include <algorithm>
#include <stdexcept>

#include "optimizer/baselines.hpp"
#include "optimizer/random.hpp"
#include "optimizer/tracker.hpp"

namespace cdpr::opt {

const std::vector<std::string>& algorithm_names() {
  static const std::vector<std::string> names = {"da",    "random", "crs2", "direct", "direct_l", "isres",
                                                 "esch",  "mlsl",   "sbplx", "bobyqa", "pso",     "cmaes",
                                                 "de",    "sade",   "abc",   "gwo"};
  return names;
}

std::string algorithm_list() {
  std::string list;
  for (const auto& n : algorithm_names()) list += (list.empty() ? "" : ", ") + n;
  return list;
}

long long budget_of(const AlgorithmOptions& o) {
  const long long full = static_cast<long long>(o.dragonfly.population) * o.dragonfly.iterations;
  return o.dragonfly.stop.max_evaluations ? *o.dragonfly.stop.max_evaluations : full;
}

namespace {

// Uniform sampling in batches of `population`: the floor every method must beat.
Summary run_random(const Problem& problem, BatchEvaluator& evaluator, const AlgorithmOptions& o,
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

}  // namespace

Summary run_algorithm(const Problem& problem, BatchEvaluator& evaluator, const AlgorithmOptions& o,
                      const RunControl& control) {
  if (const auto err = o.dragonfly.validate()) throw std::invalid_argument(err->field + ": " + err->message);
  const auto& names = algorithm_names();
  if (std::find(names.begin(), names.end(), o.algorithm) == names.end())
    throw std::invalid_argument("algorithm: unknown \"" + o.algorithm + "\"");
  if (o.algorithm == "da") {
    DragonflyOptions d = o.dragonfly;
    d.stop.max_evaluations = budget_of(o);
    Dragonfly da(problem, d);
    return da.run(evaluator, control);
  }
  if (o.algorithm == "random") return run_random(problem, evaluator, o, control);
  if (is_nlopt_algorithm(o.algorithm)) return run_nlopt(problem, evaluator, o, control);
  return run_pagmo(problem, evaluator, o, control);
}

}  // namespace cdpr::opt
