#include "controller/fuzzy_compensator.hpp"

#include <algorithm>
#include <cmath>

namespace cdpr {
namespace {

// softmax over the five log-memberships of one input.
void membership_softmax(const FuzzyOptions& o, double x, std::array<double, kMembership>& a) {
  const double inv_two_var = 1.0 / (2.0 * o.width * o.width);
  std::array<double, kMembership> log_mu{};
  double peak = -INFINITY;
  for (int j = 0; j < kMembership; ++j) {
    const double d = o.input_scale * x - o.centers[j];
    log_mu[j] = -d * d * inv_two_var;
    peak = std::max(peak, log_mu[j]);
  }
  double sum = 0.0;
  for (int j = 0; j < kMembership; ++j) {
    a[j] = std::exp(log_mu[j] - peak);
    sum += a[j];
  }
  for (double& v : a) v /= sum;
}

}  // namespace

RuleVector initial_weights(const FuzzyOptions& options) {
  RuleVector phi{};
  for (int j = 0; j < kMembership; ++j)
    for (int k = 0; k < kMembership; ++k)
      phi[kMembership * j + k] =
          options.output_centers[kRuleBase[j][k]];
  return phi;
}

void fuzzy_basis(const FuzzyOptions& options, double e, double e_dot, RuleVector& z) {
  std::array<double, kMembership> a{}, b{};
  membership_softmax(options, e, a);
  membership_softmax(options, e_dot, b);
  for (int j = 0; j < kMembership; ++j)
    for (int k = 0; k < kMembership; ++k)
      z[kMembership * j + k] = a[j] * b[k];
}

}  // namespace cdpr
