#pragma once
// exp(x) in plain arithmetic, so that it vectorises across the lanes of the batched rollout and the
// scalar rollout computes the very same bits: exp(x) = 2^n · exp(r), n = round(x / ln 2),
// r = x − n ln 2 with ln 2 split (Cody–Waite) so n·ln2_hi is exact, exp(r) by its Taylor series to
// r¹³ (|r| ≤ 0.347: truncation < 5e-18 relative). Within 2 ulp of std::exp on [−708, 708]
// (tests/controller/exp_series_test.cpp); inputs outside are clamped.
#include <bit>
#include <cstdint>

namespace cdpr {

[[gnu::always_inline]] inline double exp_series(double x) {
  x = x < -708.0 ? -708.0 : (x > 708.0 ? 708.0 : x);
  const double shifter = 6755399441055744.0;  // 1.5 · 2^52: adding it rounds to an integer
  const double n = (x * 1.4426950408889634074 + shifter) - shifter;
  const double r = (x - n * 0.693145751953125) - n * 1.42860682030941723212e-6;
  double p = 1.0 / 6227020800.0;
  p = p * r + 1.0 / 479001600.0;
  p = p * r + 1.0 / 39916800.0;
  p = p * r + 1.0 / 3628800.0;
  p = p * r + 1.0 / 362880.0;
  p = p * r + 1.0 / 40320.0;
  p = p * r + 1.0 / 5040.0;
  p = p * r + 1.0 / 720.0;
  p = p * r + 1.0 / 120.0;
  p = p * r + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  // 2^n: n + 1023 sits in the low mantissa bits of n + shifter + 1023; shift it into the exponent.
  const std::uint64_t bits = std::bit_cast<std::uint64_t>(n + (shifter + 1023.0)) << 52;
  return p * std::bit_cast<double>(bits);
}

}  // namespace cdpr
