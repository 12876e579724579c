#pragma once
// model.md §6: tracking metrics of one rollout and the cost a candidate is scored by.
#include <optional>
#include <span>

namespace cdpr {

struct Metrics {
  double itae = 0, iae = 0, ise = 0, rmse = 0, mae = 0;  // of ε_k = ‖P_d(t_k) − P_k‖₂
  std::optional<double> min_tension, max_tension;        // over control steps k < K; none when ideal
  double infeasible_fraction = 0;                        // infeasible steps / K
  bool diverged = false;
  double diverged_at = 0;  // t of the first non-finite state or ε > divergence limit (when diverged)
  int samples = 0;         // samples k that entered the metrics
};

enum class Metric { itae, iae, ise, rmse, mae };
enum class Aggregate { mean, max };

/// The metric's value in a converged rollout.
double metric_value(const Metrics& m, Metric metric);

/// Largest value `metric` can take in a converged rollout (ε ≤ limit on [0, duration]):
/// ITAE ≤ L·D²/2, IAE ≤ L·D, ISE ≤ L²·D, RMSE ≤ L, MAE ≤ L.
double metric_bound(Metric metric, double divergence_limit, double duration);

/// The cost of one rollout: its metric, or for a diverged rollout a finite penalty
/// bound · (2 − ½·t_div/D) ∈ [1.5, 2]·bound — above every converged cost, and larger the earlier the
/// rollout diverged, so optimizers still see a slope.
double rollout_cost(const Metrics& m, Metric metric, double divergence_limit, double duration);

/// Combines per-scenario costs (mean or max).
double aggregate_costs(std::span<const double> costs, Aggregate aggregate);

}  // namespace cdpr
