#pragma once
// `cdpr-tune benchmark --suite bbob` (issue 27, item 3, first part): every (algorithm, function,
// dimension, instance) of COCO's bbob suite run once on a budget of budget_per_dim × d evaluations,
// every improvement of the best value kept with its evaluation number, and the field's measures
// computed from them: the runtime to each of COCO's 51 targets Δf = f − f_opt ≤ 10^(2 − 0.2k),
// k = 0..50, the expected running time ERT (Hansen et al. 2009 / COCO: evaluations spent by all runs,
// successful or not, until they reached the target or stopped, over the number that reached it), and
// the empirical cumulative distribution (ECDF) of runtimes over every (function, target, instance)
// triple, per dimension and per function group.
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "job/work.hpp"
#include "optimizer/run.hpp"

namespace cdpr {

inline constexpr int kBbobTargets = 51;
/// COCO's targets on Δf: 10², 10^1.8, …, 10⁻⁸.
std::array<double, kBbobTargets> bbob_targets();

/// The five groups of the bbob suite (Hansen et al. 2009, "Noiseless Functions Definitions"): name
/// and first and last function.
struct BbobGroup {
  const char* name;
  int first, last;
};
const std::array<BbobGroup, 5>& bbob_groups();

struct BenchmarkOptions {
  std::vector<std::string> algorithms = {"da"};
  std::vector<int> functions;   // default: 1..24
  std::vector<int> dims = {2, 3, 5, 10, 20};
  std::vector<int> instances;   // default: 1..15
  long long budget_per_dim = 1000;  // the budget of each run: budget_per_dim × d evaluations
  int population = 30;          // for the population-based algorithms (DA's agents; the DA paper's 30)
  int threads = 0;              // runs at a time (0: all cores); each run evaluates on one thread

  /// The first broken rule, named by its command-line flag: known single-objective algorithms,
  /// functions 1..24, dims 2..40, instances ≥ 1, budget_per_dim ≥ 1, population ≥ 2, and at most
  /// 10⁵ runs and 10¹⁰ evaluations in all. Fills the defaults of empty lists.
  std::optional<opt::OptionError> validate();
};

/// What the benchmark asks of the machine (a service's caps, job/work.hpp): its runs' evaluations and
/// the algorithms' own work (the registry's OwnCost of each run's shape), named by the request fields
/// of a benchmark job ("budget_per_dim", "population"). options: validated.
Work benchmark_work(const BenchmarkOptions& options);

/// One run: its problem and seed (instance + 100·function + 10⁴·d), what it spent, and its
/// improvements as precisions Δf = f − f_opt.
struct BenchmarkRun {
  std::string algorithm;
  int function = 0, dim = 0, instance = 0;
  std::uint64_t seed = 0;
  long long evaluations = 0;   // what it used (≤ its budget)
  std::vector<opt::Improvement> improvements;  // cost holds Δf
  std::string failure;         // empty: ran to its end
};

/// The evaluation at which `run` first reached Δf ≤ target, or −1.
long long runtime_to(const BenchmarkRun& run, double target);

/// ERT over `runs` (one problem and algorithm) for `target`: Σ (runtime if reached, else evaluations
/// used) / (runs that reached it); +∞ when none did.
double expected_running_time(const std::vector<const BenchmarkRun*>& runs, double target);

/// Runs every (algorithm, function, dim, instance) of `options` (validated) `threads` at a time; the
/// result does not depend on how many. `progress` (if set) after each run, from the run's thread
/// (serialised); a set `cancel` stops the remaining runs (those already done are kept).
std::vector<BenchmarkRun> run_benchmark(const BenchmarkOptions& options,
                                        const std::function<void(const BenchmarkRun&, int done, int total)>& progress = {},
                                        const std::atomic<bool>* cancel = nullptr);

/// The summary: {"suite", "budget_per_dim", "population", "targets", "algorithms", "dims",
/// "ert": [{algorithm, function, dim, runs, successes (at 1e-8), ert: [51]}],
/// "ecdf": [{algorithm, dim, group ("all" or a group's name), x: log10(evaluations / d), y: fraction}]}.
nlohmann::json benchmark_json(const BenchmarkOptions& options, const std::vector<BenchmarkRun>& runs);

/// Writes DIR/summary.json, DIR/ert.md (ERT / d at the targets 10¹, 10⁻¹, 10⁻³, 10⁻⁵, 10⁻⁸),
/// DIR/runs.csv (every run's improvements: algorithm,function,dim,instance,evaluation,precision) and
/// DIR/ecdf_dD.svg (one plot per dimension, every algorithm over all functions), and DIR/coco/<alg>/:
/// the runs in COCO's own data format, for COCO's post-processing (job/coco_data.hpp).
void write_benchmark_outputs(const std::string& dir, const nlohmann::json& summary, const std::vector<BenchmarkRun>& runs);

}  // namespace cdpr
