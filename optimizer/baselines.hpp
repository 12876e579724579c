#pragma once
// The baselines' runners (optimizer/nlopt_baselines.cpp, optimizer/pagmo_baselines.cpp).
#include "optimizer/algorithms.hpp"

namespace cdpr::opt {

/// NLopt, one point at a time through a Tracker; seeded with nlopt_srand. The objective callback
/// catches everything (no exception crosses NLopt's C boundary) and forces a stop; the best point the
/// tracker saw is kept whatever NLopt returns (forced_stop, roundoff_limited, …).
Summary run_nlopt(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& options,
                  const RunControl& control);

/// pagmo2, one runner an algorithm (each builds its own pagmo object): population P = DA's population
/// (at most the budget), generations from the budget (evaluations per generation: P; abc 2P), the
/// initial population and pso's swarm evaluated as batches through our parallel evaluator (pagmo's
/// member_bfe), the others one point at a time.
Summary run_pso(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& options, const RunControl& control);
Summary run_cmaes(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& options, const RunControl& control);
Summary run_de(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& options, const RunControl& control);
Summary run_sade(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& options, const RunControl& control);
Summary run_abc(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& options, const RunControl& control);
Summary run_gwo(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& options, const RunControl& control);

/// pagmo2's NSGA-II on a problem with objectives() ≥ 2: population P (a multiple of 4, ≥ 8),
/// generations from the budget, every generation's offspring batch-evaluated (member_bfe). The
/// summary's Pareto front is the tracker's archive of every non-dominated point evaluated.
Summary run_nsga2(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& options,
                  const RunControl& control);

}  // namespace cdpr::opt
