#pragma once
// What every optimizer run shares: stop conditions, run control (cancel, progress) and the summary.
#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace cdpr::opt {

/// Stops after `iterations`, or at the first of the optional limits.
struct StopOptions {
  std::optional<long long> max_evaluations;  // never evaluate more candidates than this
  std::optional<double> target_cost;         // stop once best cost <= target
  std::optional<double> max_seconds;         // stop once wall time >= this (checked between batches)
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

}  // namespace cdpr::opt
