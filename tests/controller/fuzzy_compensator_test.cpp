#include "controller/fuzzy_compensator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

namespace cdpr {
namespace {

// Eq. 18 as printed: z = q / Σq with q_{jk} = μ_j(e) μ_k(ė), μ_j(x) = exp(−(s x − c_j)²/(2·0.1²)).
RuleVector direct_basis(const FuzzyOptions& o, double e, double e_dot) {
  RuleVector q{};
  double sum = 0;
  for (int j = 0; j < kMembership; ++j)
    for (int k = 0; k < kMembership; ++k) {
      const double a = o.input_scale * e - o.centers[j], b = o.input_scale * e_dot - o.centers[k];
      q[kMembership * j + k] = std::exp(-a * a / (2 * o.width * o.width)) * std::exp(-b * b / (2 * o.width * o.width));
      sum += q[kMembership * j + k];
    }
  for (double& x : q) x /= sum;
  return q;
}

TEST(FuzzyBasis, EqualsEquation18InsideTheMembershipRange) {
  const FuzzyOptions o;
  RuleVector z;
  for (double e = -0.9; e <= 0.9; e += 0.07)
    for (double ed = -0.9; ed <= 0.9; ed += 0.11) {
      fuzzy_basis(o, e, ed, z);
      const RuleVector ref = direct_basis(o, e, ed);
      for (int r = 0; r < kRules; ++r) EXPECT_NEAR(z[r], ref[r], 1e-13);
      EXPECT_NEAR(std::accumulate(z.begin(), z.end(), 0.0), 1.0, 1e-14);
    }
}

TEST(FuzzyBasis, StaysDefinedWhereEveryMembershipUnderflows) {
  const FuzzyOptions o;
  RuleVector z;
  // Eq. 18 evaluated directly gives 0/0 here; the outermost rule (PL, NL) takes the whole weight.
  const RuleVector direct = direct_basis(o, 4.0, -4.0);
  EXPECT_TRUE(std::isnan(direct[0]));
  fuzzy_basis(o, 4.0, -4.0, z);
  for (int r = 0; r < kRules; ++r) EXPECT_TRUE(std::isfinite(z[r]));
  EXPECT_NEAR(z[kMembership * 4 + 0], 1.0, 1e-12);
}

TEST(FuzzyBasis, InitialWeightsFollowTable3) {
  const RuleVector phi = initial_weights(FuzzyOptions{});
  // Table 3: row e = NL is NL NL NL NS Z; row e = PL is Z PS PL PL PL; the diagonal e = −ė is Z.
  EXPECT_DOUBLE_EQ(phi[0], -0.6);
  EXPECT_DOUBLE_EQ(phi[3], -0.3);
  EXPECT_DOUBLE_EQ(phi[4], 0.0);
  EXPECT_DOUBLE_EQ(phi[20], 0.0);
  EXPECT_DOUBLE_EQ(phi[21], 0.3);
  EXPECT_DOUBLE_EQ(phi[24], 0.6);
  for (int j = 0; j < kMembership; ++j) EXPECT_DOUBLE_EQ(phi[kMembership * j + (4 - j)], 0.0);
  // The table is antisymmetric: label(j, k) = −label(4 − j, 4 − k).
  for (int r = 0; r < kRules; ++r) EXPECT_DOUBLE_EQ(phi[r], -phi[kRules - 1 - r]);
}

}  // namespace
}  // namespace cdpr
