#include "optimizer/statistics.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace cdpr::opt {
namespace {

// scipy.stats.mannwhitneyu documentation example (Conover, Practical Nonparametric Statistics):
// males = [19, 22, 16, 29, 24], females = [20, 11, 17, 12]; U = 17, asymptotic p = 0.11134688653314041.
TEST(MannWhitney, MatchesThePublishedExample) {
  const std::vector<double> males = {19, 22, 16, 29, 24}, females = {20, 11, 17, 12};
  const RankTest r = mann_whitney_u(males, females);
  EXPECT_EQ(r.u, 17.0);
  EXPECT_NEAR(r.p_value, 0.11134688653314041, 1e-12);
  EXPECT_NEAR(mann_whitney_u(females, males).p_value, r.p_value, 1e-15);  // two-sided: symmetric
  EXPECT_EQ(mann_whitney_u(females, males).u, 4 * 5 - 17.0);
}

// By hand: x = [1, 2, 2, 3], y = [2, 3, 4, 4, 5]. Mid-ranks: 1 → 1; the three 2s → 3; the two 3s → 5.5;
// the two 4s → 7.5; 5 → 9. R_x = 1 + 3 + 3 + 5.5 = 12.5, U = 12.5 − 10 = 2.5. Ties Σ(t³ − t) = 24 + 6 + 6 = 36,
// σ² = 4·5/12 · (10 − 36/72) = 15.8333…; z = (|2.5 − 10| − 0.5)/σ = 7/σ.
TEST(MannWhitney, HandlesTiesAsTheTieCorrectedFormulaSays) {
  const std::vector<double> x = {1, 2, 2, 3}, y = {2, 3, 4, 4, 5};
  const RankTest r = mann_whitney_u(x, y);
  EXPECT_EQ(r.u, 2.5);
  EXPECT_NEAR(r.z, 7.0 / std::sqrt(20.0 / 12.0 * 9.5), 1e-12);
  EXPECT_NEAR(r.p_value, 0.0785, 5e-4);
  // All values equal: no evidence of a difference.
  EXPECT_EQ(mann_whitney_u(std::vector<double>{1, 1}, std::vector<double>{1, 1, 1}).p_value, 1.0);
  // Completely separated samples of 10: p far below 0.01.
  std::vector<double> lo, hi;
  for (int i = 0; i < 10; ++i) lo.push_back(i), hi.push_back(100 + i);
  EXPECT_LT(mann_whitney_u(lo, hi).p_value, 1e-3);
}

// Two optimizers that reach the same optimum up to rounding: separated at the last bits, tied within 1e-9.
TEST(MannWhitney, TiesWithinARelativeTolerance) {
  std::vector<double> a, b;
  for (int i = 0; i < 10; ++i) a.push_back(1.0 + i * 1e-13), b.push_back(1.0 + 2e-12 + i * 1e-13);
  EXPECT_LT(mann_whitney_u(a, b).p_value, 1e-3);
  EXPECT_EQ(mann_whitney_u(a, b, 1e-9).p_value, 1.0);
  // A real difference survives the tolerance: the same samples spread out by 1e-6.
  for (int i = 0; i < 10; ++i) b[i] = 1.0 + 1e-6 + i * 1e-13;
  EXPECT_LT(mann_whitney_u(a, b, 1e-9).p_value, 1e-3);
  // Groups are anchored at their smallest value, not chained: 1, 1 + 0.6e-9, 1 + 1.2e-9 are two groups.
  const std::vector<double> x = {1.0, 1.0 + 1.2e-9}, y = {1.0 + 0.6e-9};
  EXPECT_EQ(mann_whitney_u(x, y, 1e-9).u, mann_whitney_u(std::vector<double>{0, 1}, std::vector<double>{0}).u);
}

TEST(Quantile, LinearInterpolation) {
  EXPECT_EQ(quantile({3, 1, 2}, 0.5), 2.0);
  EXPECT_EQ(quantile({1, 2, 3, 4}, 0.5), 2.5);
  EXPECT_EQ(quantile({1, 2, 3, 4}, 0.25), 1.75);
  EXPECT_EQ(quantile({5}, 0.75), 5.0);
}

}  // namespace
}  // namespace cdpr::opt
