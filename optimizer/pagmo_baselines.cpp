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
#include <cmath>
#include <limits>
#include <span>
#include <stdexcept>

#include "optimizer/baselines.hpp"
#include "optimizer/tracker.hpp"

namespace cdpr::opt {

namespace {

// Early stop for an algorithm whose every candidate after the first population competes with one
// slot's best so far and nothing else: pagmo's de and sade (trial i against target i: replaced when
// trial ≤ target) and pso_gen with a ring topology (particle i's new position against its memory:
// replaced when ≤). The run evaluates the population (slots 0..P−1), then candidate k ≥ P for slot
// (k − P) mod P. Each slot's best is mirrored here from the costs pagmo sees, so that candidate k's
// bound is its slot's best: a stopped candidate, at stopped_cost(bound) > bound, loses as its true
// cost would have. Exact, as the tests check bit for bit against the run without early stop.
class SlotBounds {
 public:
  explicit SlotBounds(unsigned slots) : best_(slots, std::numeric_limits<double>::infinity()) {}
  // The bounds of the next `count` candidates.
  std::span<const double> next(std::size_t count) {
    bounds_.resize(count);
    for (std::size_t i = 0; i < count; ++i) bounds_[i] = seen_ + i < best_.size() ? std::numeric_limits<double>::infinity() : best_[slot(seen_ + i)];
    return bounds_;
  }
  // Their costs, once evaluated (a stopped one's is above its slot's best, so no slot changes for it).
  void saw(std::span<const double> costs) {
    for (double c : costs) {
      double& b = best_[slot(seen_++)];
      b = std::min(b, c);
    }
  }

 private:
  std::size_t slot(long long k) const { return static_cast<std::size_t>(k) % best_.size(); }
  std::vector<double> best_, bounds_;
  std::size_t seen_ = 0;
};

// pagmo's user-defined problem: every fitness, single or batched, goes through our Tracker (with
// early stop's bounds when the tracker asks for them and the algorithm has a slot rule).
struct TrackedProblem {
  Tracker* tracker = nullptr;
  pagmo::vector_double lower, upper;
  SlotBounds* slots = nullptr;

  pagmo::vector_double fitness(const pagmo::vector_double& x) const {
    pagmo::vector_double cost(1);
    evaluate(x, cost);
    return cost;
  }
  pagmo::vector_double batch_fitness(const pagmo::vector_double& xs) const {
    pagmo::vector_double costs(xs.size() / lower.size());
    evaluate(xs, costs);
    return costs;
  }
  void evaluate(std::span<const double> xs, std::span<double> costs) const {
    if (!slots) return tracker->evaluate(xs, costs);
    tracker->evaluate(xs, costs, slots->next(costs.size()));  // (a StopRun ends the run: nothing to mirror)
    slots->saw(costs);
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
  bool slot_rule = false;  // early stop by SlotBounds (exact); false: the algorithm takes none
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
  SlotBounds slots(P);
  const bool bounded = recipe.slot_rule && tracker.early_stop();
  const pagmo::problem prob(TrackedProblem{&tracker, problem.lower_bounds(), problem.upper_bounds(), bounded ? &slots : nullptr});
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
Summary run_pso(const Problem& p, Evaluator& e, const AlgorithmOptions& o, const RunControl& c) {
  return evolve({build_pso, 1, false, true}, p, e, o, c);
}
Summary run_cmaes(const Problem& p, Evaluator& e, const AlgorithmOptions& o, const RunControl& c) {
  return evolve({build_cmaes, 1, true}, p, e, o, c);
}
Summary run_de(const Problem& p, Evaluator& e, const AlgorithmOptions& o, const RunControl& c) {
  return evolve({build_de, 1, true, true}, p, e, o, c);
}
Summary run_sade(const Problem& p, Evaluator& e, const AlgorithmOptions& o, const RunControl& c) {
  return evolve({build_sade, 1, true, true}, p, e, o, c);
}
Summary run_abc(const Problem& p, Evaluator& e, const AlgorithmOptions& o, const RunControl& c) { return evolve({build_abc, 2}, p, e, o, c); }
Summary run_gwo(const Problem& p, Evaluator& e, const AlgorithmOptions& o, const RunControl& c) { return evolve({build_gwo}, p, e, o, c); }

}  // namespace cdpr::opt
