#pragma once
// Summary statistics and the rank test that `compare` reports.
#include <span>
#include <vector>

namespace cdpr::opt {

/// Quantile q ∈ [0, 1] by linear interpolation between order statistics (the usual "type 7").
double quantile(std::vector<double> values, double q);

struct RankTest {
  double u = 0;        // Mann–Whitney U of the first sample
  double z = 0;        // normal approximation, continuity-corrected
  double p_value = 1;  // two-sided
};

/// Two-sided Mann–Whitney U (Wilcoxon rank-sum) test, normal approximation with tie correction and
/// continuity correction (as scipy.stats.mannwhitneyu(..., method="asymptotic")).
/// tie_relative > 0 also ties values that differ by at most tie_relative × the larger magnitude (each
/// group is the run of sorted values within that of its smallest): differences a cost evaluation
/// cannot resolve are no evidence of one optimizer beating another.
RankTest mann_whitney_u(std::span<const double> a, std::span<const double> b, double tie_relative = 0.0);

}  // namespace cdpr::opt
