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
  const long long budget = o.run.budget();
  const unsigned P = static_cast<unsigned>(o.run.population);
  // (P: a multiple of 4, at least 8: the registry's nsga2_rules, which make_algorithm checked)
  const unsigned seed = static_cast<unsigned>(o.run.seed);
  Tracker tracker(problem, evaluator, budget, o.run.stop, control, P);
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

namespace {

// One pagmo2 algorithm as a run of it needs it: the object for `generations` and `seed`, the
// evaluations a generation costs (in populations), and whether it stops on its own tolerances.
struct PagmoRecipe {
  pagmo::algorithm (*build)(unsigned generations, unsigned seed);
  unsigned populations_per_generation = 1;
  bool stops_on_tolerance = false;
};

// P = DA's population (at most the budget), generations so that the initial population and the
// generations use the budget (the tracker caps it anyway).
Summary evolve(const PagmoRecipe& recipe, const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& o,
               const RunControl& control) {
  const long long budget = o.run.budget();
  const unsigned P = static_cast<unsigned>(std::min<long long>(o.run.population, budget));
  const unsigned seed = static_cast<unsigned>(o.run.seed);
  Tracker tracker(problem, evaluator, budget, o.run.stop, control, P);
  const unsigned per_gen = recipe.populations_per_generation * P;
  const unsigned gens = static_cast<unsigned>(std::clamp<long long>((budget - P) / per_gen, 0, UINT_MAX));
  const pagmo::algorithm algo = recipe.build(gens, seed);
  const pagmo::problem prob(TrackedProblem{&tracker, problem.lower_bounds(), problem.upper_bounds()});
  Termination t = Termination::iterations;
  try {
    pagmo::population pop(prob, pagmo::bfe(pagmo::member_bfe{}), P, seed);
    pop = algo.evolve(pop);
    if (tracker.remaining() > 0 && recipe.stops_on_tolerance) t = Termination::converged;
  } catch (const StopRun& stop) {
    t = stop.reason;
  }
  return tracker.summary(t, o.algorithm);
}

// The parameters: pagmo's defaults but the generations and the seed (pso: Clerc's constriction).
pagmo::algorithm build_pso(unsigned gens, unsigned seed) {
  pagmo::pso_gen pso(gens, 0.7298, 2.05, 2.05, 0.5, 5u, 2u, 4u, false, seed);
  pso.set_bfe(pagmo::bfe(pagmo::member_bfe{}));  // the swarm as batches: the kernel's lanes
  return pagmo::algorithm(pso);
}
pagmo::algorithm build_cmaes(unsigned gens, unsigned seed) {
  return pagmo::algorithm(pagmo::cmaes(gens, -1, -1, -1, -1, 0.5, 1e-12, 1e-12, false, true, seed));
}
pagmo::algorithm build_de(unsigned gens, unsigned seed) { return pagmo::algorithm(pagmo::de(gens, 0.8, 0.9, 2u, 1e-12, 1e-12, seed)); }
pagmo::algorithm build_sade(unsigned gens, unsigned seed) {
  return pagmo::algorithm(pagmo::sade(gens, 2u, 1u, 1e-12, 1e-12, false, seed));
}
pagmo::algorithm build_abc(unsigned gens, unsigned seed) { return pagmo::algorithm(pagmo::bee_colony(gens, 20u, seed)); }
pagmo::algorithm build_gwo(unsigned gens, unsigned seed) { return pagmo::algorithm(pagmo::gwo(gens, seed)); }

}  // namespace

// de, sade and cmaes stop on their own tolerances; abc evaluates 2P a generation (employed and onlooker bees).
Summary run_pso(const Problem& p, Evaluator& e, const AlgorithmOptions& o, const RunControl& c) { return evolve({build_pso}, p, e, o, c); }
Summary run_cmaes(const Problem& p, Evaluator& e, const AlgorithmOptions& o, const RunControl& c) {
  return evolve({build_cmaes, 1, true}, p, e, o, c);
}
Summary run_de(const Problem& p, Evaluator& e, const AlgorithmOptions& o, const RunControl& c) { return evolve({build_de, 1, true}, p, e, o, c); }
Summary run_sade(const Problem& p, Evaluator& e, const AlgorithmOptions& o, const RunControl& c) {
  return evolve({build_sade, 1, true}, p, e, o, c);
}
Summary run_abc(const Problem& p, Evaluator& e, const AlgorithmOptions& o, const RunControl& c) { return evolve({build_abc, 2}, p, e, o, c); }
Summary run_gwo(const Problem& p, Evaluator& e, const AlgorithmOptions& o, const RunControl& c) { return evolve({build_gwo}, p, e, o, c); }

}  // namespace cdpr::opt
