#pragma once
// What a job asks of the machine, computed before it is accepted, and the caps a service sets on it.
// Every product saturates at LLONG_MAX instead of wrapping, so no document can make a cap pass by
// overflowing it (1024 algorithms × 512 seeds × 2^19 × 2^26 evaluations is "too many", not 0).
#include <climits>
#include <string>
#include <vector>

#include "job/job_document.hpp"

namespace cdpr {

/// What one control step of a rigid platform (model.md §9) counts against the step caps, in point-mass
/// lane steps: in the batched kernel, which jobs run, it costs 13–15 of them (results/platforms.md,
/// "Speed").
inline constexpr long long kPlatformStepCost = 16;
/// The same with §8's sensing on (the measure stage: 1.45× in BM_PlatformBatchedRollout/cogiro_realistic,
/// results/platforms.md). Steps whose commands leave the wrench-feasible set cost more again (the
/// nearest-wrench method lane by lane), as they do for a point mass; neither cap counts that.
inline constexpr long long kSensedPlatformStepCost = 24;
/// A synchronous POST /v1/simulate: its workspace check samples the 6-D margin at every step (≈ 40 µs
/// each, 10–20× the rollout's step), so a platform's step counts this against --max-simulate-steps
/// (a default 20 s platform simulation: 320 000 of the 1 000 000).
inline constexpr long long kPlatformSimulateCost = 16;

/// a × b, or LLONG_MAX when the exact product does not fit (both must be >= 0).
long long saturating_mul(long long a, long long b);
/// a + b, or LLONG_MAX when the exact sum does not fit (both must be >= 0).
long long saturating_add(long long a, long long b);

/// The cost of one job document run `runs` times (compare: algorithms × seeds; optimize: 1).
struct Work {
  long long runs = 1;
  std::string budget_field;         // the field that sets the evaluations: "seeds", "optimizer.iterations", …
  std::string population_field = "optimizer.population";  // the field that sets what a generation holds
  long long evaluations = 0;        // every run's budget together
  long long steps_per_rollout = 0;  // K × S (0 for a test function)
  long long rollout_steps = 0;      // evaluations × scenarios × K × S (× kPlatformStepCost on a platform)
  long long neighbour_pairs = 0;    // DA: P² pairs a neighbour search, × iterations × DA runs
  long long state_values = 0;       // the most one run holds (the registry's OwnCost; P × dimension for most)
  long long algorithm_ns = 0;       // the algorithms' own arithmetic over every run (OwnCost::run_ns)
  long long generation_ns = 0;      // the longest generation of any run: how long a cancel may wait
  std::string state_algorithm;      // the algorithm with the most state, and with the longest generation
  std::string generation_algorithm;
  long long table_bytes = 0;        // the per-scenario reference/disturbance tables of a rollout
};

/// The job run with each of `algorithms` `seeds` times (optimize: its one algorithm, once; a compare
/// job: its algorithms × seeds). Each algorithm's own cost comes from the registry (OwnCost).
Work estimate_work(const JobDocument& job, const std::vector<std::string>& algorithms, long long seeds);

/// The service's limits on one job (`cdpr-tune serve` flags of the same names, ServiceOptions).
struct WorkCaps {
  long long max_evaluations = 10'000'000;        // per job, compare runs together
  long long max_steps = 10'000'000;              // K × S of one rollout
  long long max_rollout_steps = 1'000'000'000'000;  // per job: ≈ 3 h of two cores at the paper's rate
  long long max_neighbour_pairs = 10'000'000'000;   // per job: P² × iterations over DA runs
  long long max_state_values = 10'000'000;       // P × dimension: ≈ 0.5 GB of DA state
  long long max_algorithm_ns = 3'600'000'000'000;  // the algorithms' own work per job: 1 h of one core
  long long max_generation_ns = 2'000'000'000;     // one generation's own work: a cancel waits ≤ 2 s for it
  long long max_table_bytes = 256LL << 20;       // precomputed trajectory and disturbance tables
};

/// Throws JobError naming the document field that sets the exceeded quantity, the amount asked and
/// the cap (and the flag that sets it).
void check_work(const Work& work, const WorkCaps& caps);

}  // namespace cdpr
