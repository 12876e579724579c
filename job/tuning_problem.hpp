#pragma once
// The one adapter between a job document and the optimizer's Problem: a candidate x sets the
// controller parameters named in optimizer.parameters; its cost is the document's metric per
// scenario (model.md §6, diverged rollouts at their finite penalty), aggregated over scenarios.
// A platform document (§9) scores metric + λ·metric_orientation of rollout/platform_rollout's loop,
// its divergence penalty taken at the limit ε_max + λπ (θ ≤ π), so that no finite rollout exceeds it.
#include <cmath>
#include <memory>

#include "job/job_document.hpp"
#include "rollout/rollout.hpp"
#include "optimizer/problem.hpp"

namespace cdpr {

class TuningProblem : public opt::Problem {
 public:
  explicit TuningProblem(const JobDocument& job);

  int dimension() const override { return static_cast<int>(parameters_.size()); }
  std::vector<double> lower_bounds() const override;
  std::vector<double> upper_bounds() const override;
  int terms() const override { return static_cast<int>(scenarios_.size()); }
  /// One rollout of scenario `term` with the candidate's gains (the fast path, one lane). Allocates nothing.
  double evaluate_term(std::span<const double> x, int term) const override;
  /// The metrics behind evaluate_term's cost (a platform's position metrics).
  Metrics metrics(std::span<const double> x, int term) const;
  /// A platform's metrics, position and orientation (§9); requires platform().
  PlatformMetrics platform_metrics(std::span<const double> x, int term) const;
  bool platform() const { return platform_.has_value(); }
  /// The scenarios' costs aggregated (mean or max); with constraints set, aggregate_constrained.
  double combine(std::span<const double> costs) const override;
  /// The closed loop (rollout/rollout.hpp): up to kLanes candidates of one scenario in
  /// lockstep, each with exactly the cost evaluate_term gives it (lanes are independent).
  int batch_width() const override { return kLanes; }
  void evaluate_term_batch(std::span<const double> xs, int count, int term, std::span<double> out) const override;
  /// Early stop (optimizer.early_stop): with cost.metric itae, iae or ise and one objective.
  /// (Not where the metric's ceiling overflows: a cost could then be +∞, the mark of a stopped term.)
  bool stops_early() const override {
    return objectives_.empty() && EarlyStop::qualifies(cost_.metric) &&
           std::isfinite(metric_bound(cost_.metric, limit_, model_.simulation.duration));
  }
  /// The same lanes with each candidate's term_bound(bounds[i]): a lane that passes it ends (+∞).
  void evaluate_term_batch_bounded(std::span<const double> xs, int count, int term, std::span<const double> bounds,
                                   std::span<double> out) const override;
  /// What one scenario's partial metric must exceed to prove the combined cost above `bound`:
  /// S·bound (mean over S scenarios) or bound (max), raised by 1e-12 relative so that the rounding of
  /// the combine cannot bring the cost back to `bound`; +∞ (never) from (1 − 1e-9) × the metric's
  /// bound up, where a constrained cost may sit at that bound itself (constrained_cost).
  double term_bound(double bound) const;

  /// Multi-objective documents (optimizer.objectives): one value per objective and scenario, from
  /// the same batched rollouts; each objective aggregated over scenarios like the cost.
  int objectives() const override { return objectives_.empty() ? 1 : static_cast<int>(objectives_.size()); }
  void evaluate_term_objectives_batch(std::span<const double> xs, int count, int term, std::span<double> out) const override;
  void combine_objectives(std::span<const double> term_values, std::span<double> out) const override;

  /// The controller with the candidate's gains (a platform's translational axes).
  ControllerModel controller_at(std::span<const double> x) const;
  /// A platform's rotational axes' gains, in the per-axis slots (PlatformSpec::rotation).
  ControllerModel rotation_at(std::span<const double> x) const;

  /// The cost of one scenario's metrics (constrained_cost under the document's constraints).
  double term_cost(const Metrics& m) const;
  /// A platform's: the position metrics with λ × the orientation's added, then term_cost's rule.
  double term_cost(const PlatformMetrics& m) const;
  /// A platform's metrics as its cost and objectives read them: each tracking metric + λ × its
  /// orientation counterpart (model.md §9, Metrics and cost).
  Metrics combined(const PlatformMetrics& m) const;

 private:
  // §9: the platform metrics of count ≤ kLanes candidates of xs in scenario `term`, in lockstep.
  void platform_batch(std::span<const double> xs, int count, int term, std::span<PlatformMetrics> metrics,
                      const EarlyStop& stop = {}) const;
  // The cost of count ≤ kLanes candidates in scenario `term` (a stopped one: +∞).
  void costs_batch(std::span<const double> xs, int count, int term, std::span<double> out, const EarlyStop& stop) const;

  RolloutModel model_;
  ControllerModel controller_;
  std::vector<Scenario> scenarios_;
  CostOptions cost_;
  std::vector<TunedParameter> parameters_;
  std::vector<Objective> objectives_;
  std::vector<ScenarioTables> tables_;  // one per scenario, shared by every evaluation (point mass)
  std::optional<PlatformModel> platform_;  // §9
  ControllerModel rotation_;
  double orientation_weight_ = 0;
  double limit_ = 0;  // the divergence penalty's ε bound: ε_max, + λπ on a platform
};

/// The problem a document describes: its test function, or the tuning problem.
std::unique_ptr<opt::Problem> make_problem(const JobDocument& job);

}  // namespace cdpr
