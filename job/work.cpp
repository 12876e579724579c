#include "job/work.hpp"

#include <algorithm>

#include "optimizer/algorithms.hpp"

namespace cdpr {

long long saturating_mul(long long a, long long b) {
  long long r;
  return __builtin_mul_overflow(a, b, &r) ? LLONG_MAX : r;
}

long long saturating_add(long long a, long long b) {
  long long r;
  return __builtin_add_overflow(a, b, &r) ? LLONG_MAX : r;
}

Work estimate_work(const JobDocument& job, const std::vector<std::string>& algorithms, long long seeds) {
  Work w;
  const long long runs = saturating_mul(static_cast<long long>(algorithms.size()), seeds);
  const long long da_runs = saturating_mul(std::count(algorithms.begin(), algorithms.end(), "da"), seeds);
  w.runs = runs;
  w.budget_field = runs > 1 ? "seeds" : job.optimizer.run.stop.max_evaluations ? "optimizer.max_evaluations"
                                                                                      : "optimizer.iterations";
  const auto& d = job.optimizer.run;
  const long long population = d.population;
  const long long budget = d.budget();
  w.evaluations = saturating_mul(budget, runs);
  const long long dimension = job.problem.function ? job.problem.dim : static_cast<long long>(job.optimizer.parameters.size());
  // DA evaluates P candidates an iteration, so a budget below P × iterations ends it early.
  const long long iterations = std::min<long long>(d.iterations, (budget + population - 1) / population);
  w.neighbour_pairs = saturating_mul(saturating_mul(saturating_mul(population, population), iterations), da_runs);
  const opt::RunShape shape{population, dimension, budget, std::max<long long>(1, static_cast<long long>(job.optimizer.objectives.size()))};
  for (const std::string& name : algorithms) {
    const opt::AlgorithmInfo* a = opt::find_algorithm(name);
    if (!a) continue;  // (the document's reader names an unknown algorithm)
    const opt::OwnCost cost = a->own_cost(shape);
    w.algorithm_ns = saturating_add(w.algorithm_ns, saturating_mul(cost.run_ns, seeds));
    if (cost.state_values > w.state_values) w.state_values = cost.state_values, w.state_algorithm = name;
    if (cost.generation_ns > w.generation_ns) w.generation_ns = cost.generation_ns, w.generation_algorithm = name;
  }
  if (!job.problem.function) {
    const long long K = job.model.simulation.steps(), S = job.model.simulation.substeps;
    w.steps_per_rollout = saturating_mul(K, S);
    w.rollout_steps = saturating_mul(saturating_mul(w.evaluations, static_cast<long long>(job.scenarios.size())),
                                     saturating_mul(w.steps_per_rollout, !job.platform              ? 1
                                                                           : job.model.sensing.active() ? kSensedPlatformStepCost
                                                                                                        : kPlatformStepCost));
    // make_tables (rollout/rollout.cpp): 9 doubles per sample, 9 per substep of a disturbed
    // scenario, 6 per step of sensor noise (model.md §8); all scenarios' tables live for the whole
    // job. (Each evaluating thread also keeps a delay line of at most 256 KB; a longer one lives
    // only for its batch: (d + 1) × N × 8 doubles, at most 1001 × 16 × 8, 1 MB.)
    long long doubles = 0;
    for (const Scenario& s : job.scenarios) {
      doubles = saturating_add(doubles, saturating_mul(K + 1, 9));
      if (s.disturbed) doubles = saturating_add(doubles, saturating_mul(w.steps_per_rollout, 9));
      if (job.model.sensing.noisy()) doubles = saturating_add(doubles, saturating_mul(K, 6));
    }
    w.table_bytes = saturating_mul(doubles, static_cast<long long>(sizeof(double)));
  }
  return w;
}

namespace {

[[noreturn]] void refuse(const std::string& field, const std::string& what, long long asked, const char* flag,
                         long long cap) {
  const std::string amount = asked == LLONG_MAX ? "more than " + std::to_string(LLONG_MAX) : std::to_string(asked);
  throw JobError(field, "expected at most " + std::to_string(cap) + " " + what + " (this service's " + flag +
                            "), found a job that needs " + amount);
}

}  // namespace

void check_work(const Work& w, const WorkCaps& caps) {
  const std::string& budget_field = w.budget_field;
  if (w.evaluations > caps.max_evaluations)
    refuse(budget_field, "evaluations", w.evaluations, "--max-evaluations", caps.max_evaluations);
  if (w.state_values > caps.max_state_values)
    refuse(w.population_field, "values held by one run (" + w.state_algorithm + ": its population and the dimension)",
           w.state_values, "--max-state-values", caps.max_state_values);
  if (w.neighbour_pairs > caps.max_neighbour_pairs)
    refuse(w.population_field, "DA neighbour pairs (population² × iterations × DA runs)", w.neighbour_pairs,
           "--max-neighbour-pairs", caps.max_neighbour_pairs);
  if (w.generation_ns > caps.max_generation_ns)
    refuse(w.population_field, "ns of " + w.generation_algorithm + "'s own work in one generation (a cancel waits for it)",
           w.generation_ns, "--max-generation-seconds", caps.max_generation_ns);
  if (w.algorithm_ns > caps.max_algorithm_ns)
    refuse(budget_field, "ns of the algorithms' own work besides the evaluations", w.algorithm_ns, "--max-algorithm-seconds",
           caps.max_algorithm_ns);
  if (w.steps_per_rollout > caps.max_steps)
    refuse("simulation", "control steps × substeps per rollout", w.steps_per_rollout, "--max-steps", caps.max_steps);
  if (w.table_bytes > caps.max_table_bytes)
    refuse("simulation", "bytes of trajectory and disturbance tables", w.table_bytes, "--max-table-bytes",
           caps.max_table_bytes);
  if (w.rollout_steps > caps.max_rollout_steps)
    refuse(budget_field, "simulated steps (evaluations × scenarios × steps per rollout)", w.rollout_steps,
           "--max-rollout-steps", caps.max_rollout_steps);
}

}  // namespace cdpr
