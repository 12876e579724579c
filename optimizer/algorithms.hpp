#pragma once
// Every optimizer the project offers, behind one call: DA (dragonfly.md), the NLopt and pagmo2
// baselines, and uniform random sampling. All see the same Problem and the same evaluation budget.
#include <string>
#include <vector>

#include "optimizer/dragonfly.hpp"
#include "optimizer/problem.hpp"
#include "optimizer/run.hpp"

namespace cdpr::opt {

/// What a run needs besides the problem. `population` and `iterations` are DA's; the budget is
/// `stop.max_evaluations` or else population × iterations, and no algorithm evaluates more.
struct AlgorithmOptions {
  std::string algorithm = "da";
  DragonflyOptions dragonfly;  // population, iterations, seed, variant, stop
};

/// "da", "random", NLopt's "crs2", "direct", "direct_l", "isres", "esch", "mlsl", "sbplx", "bobyqa",
/// pagmo2's "pso", "cmaes", "de", "sade", "abc", "gwo".
const std::vector<std::string>& algorithm_names();
/// The same names joined by ", " for messages.
std::string algorithm_list();

long long budget_of(const AlgorithmOptions& options);

/// Runs one algorithm. Throws std::invalid_argument for an unknown name or invalid options and lets
/// an evaluation's exception through (after the algorithm has been stopped).
Summary run_algorithm(const Problem& problem, BatchEvaluator& evaluator, const AlgorithmOptions& options,
                      const RunControl& control = {});

}  // namespace cdpr::opt
