#include "rollout/metrics.hpp"

#include <algorithm>

namespace cdpr {

double metric_value(const Metrics& m, Metric metric) {
  switch (metric) {
    case Metric::itae: return m.itae;
    case Metric::iae: return m.iae;
    case Metric::ise: return m.ise;
    case Metric::rmse: return m.rmse;
    case Metric::mae: return m.mae;
  }
  return m.itae;
}

double metric_bound(Metric metric, double limit, double duration) {
  switch (metric) {
    case Metric::itae: return limit * duration * duration / 2.0;
    case Metric::iae: return limit * duration;
    case Metric::ise: return limit * limit * duration;
    case Metric::rmse:
    case Metric::mae: return limit;
  }
  return limit;
}

double rollout_cost(const Metrics& m, Metric metric, double limit, double duration) {
  if (!m.diverged) return metric_value(m, metric);
  return metric_bound(metric, limit, duration) * (2.0 - 0.5 * std::clamp(m.diverged_at / duration, 0.0, 1.0));
}

double aggregate_costs(std::span<const double> costs, Aggregate aggregate) {
  if (costs.empty()) return 0.0;
  if (aggregate == Aggregate::max) return *std::max_element(costs.begin(), costs.end());
  double sum = 0.0;
  for (double c : costs) sum += c;
  return sum / static_cast<double>(costs.size());
}

}  // namespace cdpr
