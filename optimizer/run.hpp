#pragma once
// What every optimizer run shares: stop conditions, run control (cancel, progress) and the summary.
#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace cdpr::opt {

/// Stops after `iterations`, or at the first of the optional limits.
struct StopOptions {
  std::optional<long long> max_evaluations;  // never evaluate more candidates than this
  std::optional<double> target_cost;         // stop once best cost <= target
  std::optional<double> max_seconds;         // stop once wall time >= this (checked between batches)
  /// optimizer.early_stop (off by default): a candidate's evaluation stops once its partial cost
  /// proves it above the bound its algorithm needs it under (AlgorithmInfo::early_stop says which
  /// algorithms supply one, and whether their run stays exactly as without); it is counted with
  /// cost stopped_cost(bound) and flagged (Summary::early_stopped, RunControl::on_evaluated).
  bool early_stop = false;
};

/// `converged`: the algorithm stopped on its own tolerance before its iterations or budget ran out.
enum class Termination { iterations, max_evaluations, target_cost, max_seconds, cancelled, converged };

const char* to_string(Termination t);

/// One point of the convergence curve, recorded after each iteration (batch).
struct ConvergencePoint {
  int iteration = 0;
  long long evaluations = 0;
  double best_cost = 0;
  double elapsed_s = 0;  // wall time since the run started (not part of the deterministic result)
};

struct RunControl {
  /// Checked between batches; set it to stop the run with Termination::cancelled.
  const std::atomic<bool>* cancel = nullptr;
  /// Called after every iteration with the new convergence point.
  std::function<void(const ConvergencePoint&)> on_iteration;
  /// Keep every improvement of the best cost with its evaluation number (Summary::improvements):
  /// exact runtimes to any target, as COCO counts them (`cdpr-tune benchmark`).
  bool record_improvements = false;
  /// Called after every counted batch with its candidates (count × dimension, row-major) and their
  /// costs (a multi-objective run's first objective), in the run's own evaluation order: what a
  /// record of every candidate needs (the service's store, issue 28). Never for an uncounted batch.
  /// `stopped`: empty, or one flag a candidate: 1 where early stop cut its evaluation (its cost is
  /// then a lower bound, StopOptions::early_stop).
  std::function<void(std::span<const double> xs, std::span<const double> costs, std::span<const char> stopped)> on_evaluated;
};

/// The best cost became `cost` at evaluation number `evaluation` (1-based, in the run's own order).
struct Improvement {
  long long evaluation = 0;
  double cost = 0;
};

/// A point of a multi-objective run's Pareto front: the candidate and its objectives.
struct ParetoPoint {
  std::vector<double> x, f;
};

struct Summary {
  /// Multi-objective runs: every non-dominated point evaluated (by the first objective); best_x,
  /// best_cost and the curve then follow the first objective.
  std::vector<ParetoPoint> pareto;
  std::vector<double> best_x;
  double best_cost = 0;
  long long evaluations = 0;
  long long early_stopped = 0;  // evaluations that early stop cut (StopOptions::early_stop)
  int iterations = 0;
  double wall_s = 0;
  Termination termination = Termination::iterations;
  std::string message;  // one line for people
  std::vector<ConvergencePoint> convergence;
  std::vector<Improvement> improvements;  // RunControl::record_improvements only
};

/// An options field that failed validation: `field` names it ("population"), `message` says why.
struct OptionError {
  std::string field;
  std::string message;
};

/// What every algorithm's run takes, whichever it is (AlgorithmOptions::run): the population (DA's
/// agents, the population-based baselines' population), the iterations (DA's T), the seed and the
/// stop conditions. An algorithm's own options sit beside it, in its own struct.
struct RunOptions {
  int population = 100;   // n ≥ 2
  int iterations = 250;   // T ≥ 1
  std::uint64_t seed = 1;
  StopOptions stop;

  /// The evaluations a run may use, for every algorithm: stop.max_evaluations, or else
  /// population × iterations.
  long long budget() const {
    return stop.max_evaluations ? *stop.max_evaluations : static_cast<long long>(population) * iterations;
  }
  /// The first invalid field, if any (population ≥ 2, iterations ≥ 1, max_evaluations ≥ 1,
  /// max_seconds > 0, target_cost finite).
  std::optional<OptionError> validate() const {
    if (population < 2) return OptionError{"population", "expected an integer >= 2, found " + std::to_string(population)};
    if (iterations < 1) return OptionError{"iterations", "expected an integer >= 1, found " + std::to_string(iterations)};
    if (stop.max_evaluations && *stop.max_evaluations < 1)
      return OptionError{"max_evaluations", "expected an integer >= 1, found " + std::to_string(*stop.max_evaluations)};
    if (stop.max_seconds && !(*stop.max_seconds > 0)) return OptionError{"max_seconds", "expected a number > 0"};
    if (stop.target_cost && !std::isfinite(*stop.target_cost)) return OptionError{"target_cost", "expected a finite number"};
    return std::nullopt;
  }
};

}  // namespace cdpr::opt
