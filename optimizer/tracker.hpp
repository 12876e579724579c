#pragma once
// What every algorithm evaluates through, DA included: it counts evaluations itself (never trusting
// a library's count), refuses NaN costs, enforces the budget and the stop conditions, keeps the best
// point and records the convergence curve (best cost so far against evaluations).
//
// Two ways to drive it. A library that calls back point by point or batch by batch uses evaluate(),
// which throws StopRun the moment a condition holds and records a curve point every `record_every`
// evaluations. An algorithm with its own iterations (DA) asks should_stop() before each iteration,
// evaluates with evaluate_batch() (which throws StopRun only when a broker's client was cancelled
// while the batch waited: nothing of it is counted) and closes each iteration with end_iteration(),
// one curve point per iteration.
#include <chrono>
#include <limits>
#include <optional>
#include <span>
#include <stdexcept>
#include <vector>

#include "optimizer/problem.hpp"
#include "optimizer/run.hpp"

namespace cdpr::opt {

/// Thrown by Tracker::evaluate when the run must stop (budget spent, target reached, time up,
/// cancelled). Runners catch it; it never crosses a C boundary.
struct StopRun {
  Termination reason;
};

/// Where a resumed run stands: what the tracker of the run before had counted.
struct TrackerStart {
  long long evaluations = 0;
  std::vector<double> best_x;  // empty: none yet
  double best_cost = std::numeric_limits<double>::infinity();
  std::vector<ConvergencePoint> curve;
  double elapsed_s = 0;  // wall time already spent
  long long early_stopped = 0;
};

class Tracker {
 public:
  /// budget ≥ 1: evaluations allowed in all. record_every: evaluations between curve points (evaluate()).
  Tracker(const Problem& problem, Evaluator& evaluator, long long budget, const StopOptions& stop,
          const RunControl& control, long long record_every, TrackerStart start = {});

  /// The first stop condition that holds before a batch of `next_batch` evaluations, in the order
  /// target cost, budget (fewer than next_batch left), time, cancel; none: go on.
  std::optional<Termination> should_stop(long long next_batch) const;
  /// Evaluates the whole batch (count × dimension) and counts it; no stop condition is applied
  /// (the caller asked should_stop), no curve point recorded. A NaN cost: std::runtime_error, and
  /// nothing of the batch is counted.
  void evaluate_batch(std::span<const double> xs, std::span<double> costs);
  /// The same with a bound a candidate for early stop (used when StopOptions::early_stop is set;
  /// ignored otherwise): a stopped candidate's cost is stopped_cost(bound), counted as stopped.
  void evaluate_batch(std::span<const double> xs, std::span<double> costs, std::span<const double> bounds);
  /// Records the curve point of iteration `iteration` and calls RunControl::on_iteration with it.
  const ConvergencePoint& end_iteration(int iteration);

  /// Evaluates the candidates (count × dimension, row-major) in parallel; if fewer evaluations remain
  /// than asked for, evaluates those and throws StopRun. A NaN cost is an error (std::runtime_error).
  void evaluate(std::span<const double> xs, std::span<double> costs);
  double evaluate_one(std::span<const double> x);
  /// evaluate() with a bound a candidate, as evaluate_batch's (a prefix of them if the budget cuts it).
  void evaluate(std::span<const double> xs, std::span<double> costs, std::span<const double> bounds);
  /// Whether early stop is on: the algorithm should supply bounds.
  bool early_stop() const { return stop_.early_stop; }
  long long early_stopped() const { return early_stopped_; }
  /// The same for a multi-objective problem: fs is count × M; the first objective is the "cost" of
  /// the curve, the best point and target_cost; every evaluated point enters the Pareto archive.
  void evaluate_objectives(std::span<const double> xs, std::span<double> fs);

  long long evaluations() const { return evaluations_; }
  long long remaining() const { return budget_ - evaluations_; }
  const std::vector<double>& best_x() const { return best_x_; }
  double best_cost() const { return best_cost_; }
  double elapsed() const;

  /// The summary of the run so far, with the final curve point added.
  Summary summary(Termination termination, const std::string& algorithm);

 private:
  void record();
  void count(std::span<const double> xs, std::span<const double> costs, std::span<const char> stopped = {});
  void archive(std::span<const double> x, std::span<const double> f);
  void evaluate_stopping(std::span<const double> xs, std::span<double> out, int M, std::span<const double> bounds = {});
  void count_objectives(std::span<const double> x, std::span<double> f, int M);

  const Problem& problem_;
  Evaluator& evaluator_;
  long long budget_;
  StopOptions stop_;
  RunControl control_;
  long long record_every_, next_record_;
  long long evaluations_ = 0;
  long long early_stopped_ = 0;
  std::vector<char> stopped_;  // the last bounded batch's flags (capacity kept)
  std::vector<double> best_x_;
  double best_cost_;
  std::vector<ConvergencePoint> curve_;
  std::vector<Improvement> improvements_;  // control_.record_improvements only
  std::vector<ParetoPoint> pareto_;  // non-dominated points so far (multi-objective runs)
  std::chrono::steady_clock::time_point start_;
  double elapsed_before_ = 0;
};

}  // namespace cdpr::opt
