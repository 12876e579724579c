#pragma once
// model.md §6: tracking metrics of one rollout and the cost a candidate is scored by.
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "plant/frame.hpp"  // FieldError

namespace cdpr {

struct Metrics {
  double itae = 0, iae = 0, ise = 0, rmse = 0, mae = 0;  // of ε_k = ‖P_d(t_k) − P_k‖₂
  std::optional<double> min_tension, max_tension;        // over control steps k < K; none when ideal
  double infeasible_fraction = 0;                        // infeasible steps / K
  /// max_{k≥1,i} |T^a_{k,i} − T^a_{k−1,i}| / Ts [N/s] over the applied tensions (ideal actuation:
  /// the force components): chattering shows here (model.md §8).
  double max_tension_rate = 0;
  bool diverged = false;
  double diverged_at = 0;  // t of the first non-finite state or ε > divergence limit (when diverged)
  int samples = 0;         // samples k that entered the metrics
  /// Steps whose command the batched kernel left to a one-lane general method: tension_distribution()
  /// for a point mass (N = 3, and commands no lockstep method answered), nearest_wrench() for a
  /// platform. A count for benchmarks, in no result.
  int scalar_tension_steps = 0;
  /// optimizer.early_stop (EarlyStop): the rollout stopped at stopped_at, once its partial metric
  /// passed the lane's bound; every value above is then partial (diverged is false).
  bool stopped = false;
  double stopped_at = 0;
};

enum class Metric { itae, iae, ise, rmse, mae };
/// cost.metric's names, written once (the job document reads them, results print them).
inline constexpr std::pair<const char*, Metric> kMetricNames[] = {
    {"itae", Metric::itae}, {"iae", Metric::iae}, {"ise", Metric::ise}, {"rmse", Metric::rmse}, {"mae", Metric::mae}};
inline const char* to_string(Metric m) { return kMetricNames[static_cast<int>(m)].first; }

/// What a multi-objective run (nsga2) minimises: a tracking metric, or one of the loop's costs to
/// the hardware. Per scenario; aggregated over scenarios like the cost.
enum class Objective { itae, iae, ise, rmse, mae, max_tension_rate, max_tension, infeasible_fraction };
inline constexpr std::pair<const char*, Objective> kObjectiveNames[] = {
    {"itae", Objective::itae}, {"iae", Objective::iae}, {"ise", Objective::ise}, {"rmse", Objective::rmse},
    {"mae", Objective::mae}, {"max_tension_rate", Objective::max_tension_rate}, {"max_tension", Objective::max_tension},
    {"infeasible_fraction", Objective::infeasible_fraction}};
const char* to_string(Objective o);
enum class Aggregate { mean, max };

/// optimizer.early_stop at the lanes (issue 26): lane l stops once its partial `metric` — on a
/// platform the position's + orientation_weight × the orientation's, as the cost adds them — exceeds
/// bounds[l]. Only running sums that never decrease qualify (itae, iae, ise): a rollout's metric, and
/// its cost (constrained_cost: a diverged or violating rollout costs more than any metric), are then
/// at least the partial sum. bounds empty: no lane stops, and the rollout is exactly as without.
struct EarlyStop {
  Metric metric = Metric::itae;
  double orientation_weight = 0;
  std::span<const double> bounds;  // one per candidate (padding lanes take the last one's)

  static bool qualifies(Metric m) { return m == Metric::itae || m == Metric::iae || m == Metric::ise; }
};

/// The metric's value in a converged rollout.
double metric_value(const Metrics& m, Metric metric);

/// Largest value `metric` can take in a converged rollout (ε ≤ limit on [0, duration]):
/// ITAE ≤ L·D²/2, IAE ≤ L·D, ISE ≤ L²·D, RMSE ≤ L, MAE ≤ L.
double metric_bound(Metric metric, double divergence_limit, double duration);

/// The cost of one rollout: its metric, or for a diverged rollout a finite penalty
/// bound · (2 − ½·t_div/D) ∈ [1.5, 2]·bound — above every converged cost, and larger the earlier the
/// rollout diverged, so optimizers still see a slope.
double rollout_cost(const Metrics& m, Metric metric, double divergence_limit, double duration);

/// One objective of one rollout. A diverged rollout gets a finite penalty above every converged
/// value, larger the earlier it diverged (factor 2 − ½ t_div/D ∈ [1.5, 2]): the metrics' bound as in
/// rollout_cost; max_tension_rate above (T_max − T_min)/Ts (no applied tensions change faster), or
/// 1e12 N/s under ideal actuation (not a bound there: nothing limits a force's rate, so a converged
/// candidate with a force rate above 1e12 N/s would rank behind a diverged one); max_tension above
/// T_max; infeasible_fraction above 1.
double objective_value(const Metrics& m, Objective o, double divergence_limit, double duration, double control_period,
                       double tension_min, double tension_max, bool cables);

/// Combines per-scenario costs (mean or max).
double aggregate_costs(std::span<const double> costs, Aggregate aggregate);

/// Limits an engineer sets on the tuned loop (cost.constraints), each checked on every scenario's
/// metrics: a floor on the applied tensions (cables stay taut) and ceilings on the largest tension,
/// the infeasible fraction and the tension rate. None set: the cost is exactly as without.
struct Constraints {
  std::optional<double> min_tension;              // [N], min_tension ≥ this
  std::optional<double> max_tension;              // [N], max_tension ≤ this
  std::optional<double> max_infeasible_fraction;  // infeasible_fraction ≤ this
  std::optional<double> max_tension_rate;         // [N/s], max_tension_rate ≤ this

  bool any() const { return min_tension || max_tension || max_infeasible_fraction || max_tension_rate; }
  /// The first broken rule: min_tension ≥ 0, max_tension > 0, min_tension ≤ max_tension,
  /// 0 ≤ max_infeasible_fraction ≤ 1, max_tension_rate > 0; no tension limits without cables.
  std::optional<FieldError> validate(bool cables) const;
};

/// One constraint at one rollout: its value, the limit, the margin (> 0: holds with room, 0: on
/// the limit, < 0: violated by that much) in the constraint's unit.
struct ConstraintCheck {
  std::string name;  // "min_tension", …
  double value = 0, limit = 0, margin = 0;
  bool holds() const { return margin >= 0; }
};
std::vector<ConstraintCheck> check_constraints(const Metrics& m, const Constraints& c);

/// The total relative violation v ≥ 0 of a converged rollout: Σ over the broken constraints of
/// (how far past the limit) / max(|limit|, 1) (the infeasible fraction: how far past, as a fraction).
double violation(const Metrics& m, const Constraints& c);

/// The cost of one rollout under constraints (model.md §6's cost when none are set):
///   satisfies all:  its metric, ≤ bound (metric_bound);
///   violates some:  bound · (1 + ½ v/(1 + v)) ∈ (bound, 1.5 bound), larger the larger v;
///   diverged:       rollout_cost's penalty, ∈ [1.5, 2] bound.
/// So every satisfying candidate ranks above every violating one, and less violation ranks better.
double constrained_cost(const Metrics& m, Metric metric, double divergence_limit, double duration,
                        const Constraints& c);

/// Combines per-scenario constrained costs: as aggregate_costs where every scenario's cost is within
/// `bound`; else bound · (1 + mean over scenarios of max(0, cost − bound)/bound) > bound, so a
/// candidate that breaks a constraint (or diverges) in one scenario never averages into the
/// satisfying range.
double aggregate_constrained(std::span<const double> costs, Aggregate aggregate, double bound);

}  // namespace cdpr
