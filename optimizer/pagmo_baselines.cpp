#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/bee_colony.hpp>
#include <pagmo/algorithms/cmaes.hpp>
#include <pagmo/algorithms/de.hpp>
#include <pagmo/algorithms/gwo.hpp>
#include <pagmo/algorithms/nsga2.hpp>
#include <pagmo/algorithms/pso_gen.hpp>
#include <pagmo/algorithms/sade.hpp>
#include <pagmo/batch_evaluators/member_bfe.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>

#include <algorithm>
#include <climits>
#include <stdexcept>

#include "optimizer/baselines.hpp"
#include "optimizer/tracker.hpp"

namespace cdpr::opt {

namespace {

// pagmo's user-defined problem: every fitness, single or batched, goes through our Tracker.
struct TrackedProblem {
  Tracker* tracker = nullptr;
  pagmo::vector_double lower, upper;

  pagmo::vector_double fitness(const pagmo::vector_double& x) const { return {tracker->evaluate_one(x)}; }
  pagmo::vector_double batch_fitness(const pagmo::vector_double& xs) const {
    pagmo::vector_double costs(xs.size() / lower.size());
    tracker->evaluate(xs, costs);
    return costs;
  }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const { return {lower, upper}; }
};

// The same for a multi-objective problem: M fitness values, all through Tracker::evaluate_objectives.
struct TrackedObjectives {
  Tracker* tracker = nullptr;
  pagmo::vector_double lower, upper;
  unsigned objectives = 2;

  pagmo::vector_double fitness(const pagmo::vector_double& x) const {
    pagmo::vector_double f(objectives);
    tracker->evaluate_objectives(x, f);
    return f;
  }
  pagmo::vector_double batch_fitness(const pagmo::vector_double& xs) const {
    pagmo::vector_double fs(xs.size() / lower.size() * objectives);
    tracker->evaluate_objectives(xs, fs);
    return fs;
  }
  pagmo::vector_double::size_type get_nobj() const { return objectives; }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const { return {lower, upper}; }
};

}  // namespace

Summary run_nsga2(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& o, const RunControl& control) {
  const int M = problem.objectives();
  if (M < 2) throw std::invalid_argument("algorithm: nsga2 needs a problem with 2 or more objectives (optimizer.objectives)");
  const long long budget = budget_of(o);
  const unsigned P = static_cast<unsigned>(o.dragonfly.population);
  if (P < 8 || P % 4 != 0)
    throw std::invalid_argument("population: nsga2 needs a multiple of 4, at least 8, found " + std::to_string(P));
  const unsigned seed = static_cast<unsigned>(o.dragonfly.seed);
  Tracker tracker(problem, evaluator, budget, o.dragonfly.stop, control, P);
  const unsigned gens = static_cast<unsigned>(std::clamp<long long>((budget - P) / P, 0, UINT_MAX));
  pagmo::nsga2 nsga2(gens, 0.95, 10.0, 0.01, 50.0, seed);  // pagmo's defaults but the seed
  nsga2.set_bfe(pagmo::bfe(pagmo::member_bfe{}));           // offspring as batches: the kernel's lanes
  const pagmo::problem prob(
      TrackedObjectives{&tracker, problem.lower_bounds(), problem.upper_bounds(), static_cast<unsigned>(M)});
  Termination t = Termination::iterations;
  try {
    pagmo::population pop(prob, pagmo::bfe(pagmo::member_bfe{}), P, seed);
    pop = pagmo::algorithm(nsga2).evolve(pop);
  } catch (const StopRun& stop) {
    t = stop.reason;
  }
  return tracker.summary(t, "nsga2");
}

Summary run_pagmo(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& o, const RunControl& control) {
  const long long budget = budget_of(o);
  const unsigned P = static_cast<unsigned>(std::min<long long>(o.dragonfly.population, budget));
  const unsigned seed = static_cast<unsigned>(o.dragonfly.seed);
  Tracker tracker(problem, evaluator, budget, o.dragonfly.stop, control, P);
  // Generations so that initial population + generations use the budget (the tracker caps it anyway).
  const unsigned per_gen = o.algorithm == "abc" ? 2 * P : P;
  const unsigned gens = static_cast<unsigned>(std::clamp<long long>((budget - P) / per_gen, 0, UINT_MAX));
  pagmo::algorithm algo;
  if (o.algorithm == "pso") {
    pagmo::pso_gen pso(gens, 0.7298, 2.05, 2.05, 0.5, 5u, 2u, 4u, false, seed);
    pso.set_bfe(pagmo::bfe(pagmo::member_bfe{}));
    algo = pagmo::algorithm(pso);
  } else if (o.algorithm == "cmaes") {
    algo = pagmo::algorithm(pagmo::cmaes(gens, -1, -1, -1, -1, 0.5, 1e-12, 1e-12, false, true, seed));
  } else if (o.algorithm == "de") {
    algo = pagmo::algorithm(pagmo::de(gens, 0.8, 0.9, 2u, 1e-12, 1e-12, seed));
  } else if (o.algorithm == "sade") {
    algo = pagmo::algorithm(pagmo::sade(gens, 2u, 1u, 1e-12, 1e-12, false, seed));
  } else if (o.algorithm == "abc") {
    algo = pagmo::algorithm(pagmo::bee_colony(gens, 20u, seed));
  } else if (o.algorithm == "gwo") {
    algo = pagmo::algorithm(pagmo::gwo(gens, seed));
  } else {
    throw std::invalid_argument("algorithm: unknown \"" + o.algorithm + "\"");
  }
  const pagmo::problem prob(TrackedProblem{&tracker, problem.lower_bounds(), problem.upper_bounds()});
  Termination t = Termination::iterations;
  try {
    pagmo::population pop(prob, pagmo::bfe(pagmo::member_bfe{}), P, seed);
    pop = algo.evolve(pop);
    if (tracker.remaining() > 0 && o.algorithm != "pso" && o.algorithm != "gwo" && o.algorithm != "abc")
      t = Termination::converged;  // de, sade, cmaes stop on their own tolerances
  } catch (const StopRun& stop) {
    t = stop.reason;
  }
  return tracker.summary(t, o.algorithm);
}

}  // namespace cdpr::opt
