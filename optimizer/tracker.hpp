#pragma once
// What every baseline evaluates through: it counts evaluations itself (never trusting a library's
// count), enforces the budget and the stop conditions, keeps the best point and records the
// convergence curve (best cost so far against evaluations, the same form as DA's).
#include <chrono>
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

class Tracker {
 public:
  /// budget ≥ 1: evaluations allowed in all. record_every: evaluations between curve points.
  Tracker(const Problem& problem, BatchEvaluator& evaluator, long long budget, const StopOptions& stop,
          const RunControl& control, long long record_every);

  /// Evaluates the candidates (count × dimension, row-major) in parallel; if fewer evaluations remain
  /// than asked for, evaluates those and throws StopRun. A NaN cost is an error (std::runtime_error).
  void evaluate(std::span<const double> xs, std::span<double> costs);
  double evaluate_one(std::span<const double> x);

  long long evaluations() const { return evaluations_; }
  long long remaining() const { return budget_ - evaluations_; }
  const std::vector<double>& best_x() const { return best_x_; }
  double best_cost() const { return best_cost_; }
  double elapsed() const;

  /// The summary of the run so far, with the final curve point added.
  Summary summary(Termination termination, const std::string& algorithm);

 private:
  void record();

  const Problem& problem_;
  BatchEvaluator& evaluator_;
  long long budget_;
  StopOptions stop_;
  RunControl control_;
  long long record_every_, next_record_;
  long long evaluations_ = 0;
  std::vector<double> best_x_;
  double best_cost_;
  std::vector<ConvergencePoint> curve_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace cdpr::opt
