#include "optimizer/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace cdpr::opt {

double quantile(std::vector<double> v, double q) {
  if (v.empty()) throw std::invalid_argument("quantile of no values");
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

RankTest mann_whitney_u(std::span<const double> a, std::span<const double> b, double tie_relative) {
  const std::size_t n1 = a.size(), n2 = b.size(), n = n1 + n2;
  RankTest r;
  if (n1 == 0 || n2 == 0) return r;
  std::vector<std::pair<double, int>> all;
  for (double x : a) all.emplace_back(x, 0);
  for (double x : b) all.emplace_back(x, 1);
  std::sort(all.begin(), all.end(), [](const auto& p, const auto& q) { return p.first < q.first; });
  // Mid-ranks; Σ(t³ − t) over tie groups for the variance.
  double rank_sum_a = 0, ties = 0;
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    const double first = all[i].first;
    while (j < n && (all[j].first == first ||
                     all[j].first - first <= tie_relative * std::max(std::abs(first), std::abs(all[j].first))))
      ++j;
    const double mid = 0.5 * static_cast<double>(i + 1 + j);  // ranks i+1 .. j
    for (std::size_t k = i; k < j; ++k)
      if (all[k].second == 0) rank_sum_a += mid;
    const double t = static_cast<double>(j - i);
    ties += t * t * t - t;
    i = j;
  }
  const double N1 = static_cast<double>(n1), N2 = static_cast<double>(n2), N = static_cast<double>(n);
  r.u = rank_sum_a - N1 * (N1 + 1) / 2;
  const double mean = N1 * N2 / 2;
  const double var = N1 * N2 / 12 * ((N + 1) - ties / (N * (N - 1)));
  if (var <= 0) return r;  // every value equal: no evidence either way
  const double diff = std::abs(r.u - mean) - 0.5;
  r.z = std::max(diff, 0.0) / std::sqrt(var);
  r.p_value = std::min(1.0, std::erfc(r.z / std::sqrt(2.0)));
  return r;
}

}  // namespace cdpr::opt
