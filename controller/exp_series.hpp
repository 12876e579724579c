#pragma once
// exp(x) in plain arithmetic, so that it vectorises across the lanes of the batched rollout and the
// scalar rollout computes the same operations: exp(x) = 2^n · exp(r), n = round(x / ln 2),
// r = x − n ln 2 with ln 2 split (Cody–Waite) so n·ln2_hi is exact, exp(r) by its Taylor series to
// r¹³ (|r| ≤ 0.347: truncation < 5e-18 relative). Within 2 ulp of std::exp on [−708, 708]
// (tests/controller/exp_series_test.cpp); inputs outside are clamped.
//
// exp_series_n evaluates N independent arguments together, so that their short dependency chains
// overlap (results/performance.md). Each element sees exactly the operations of exp_series.
//
// The multiply-adds are explicit std::fma: a fused multiply-add is correctly rounded by definition,
// so every build and every ISA clone (an instruction where the target has FMA, glibc's fma otherwise)
// gives the same bits, while -ffp-contract=off keeps the compiler from fusing anything else.
#include <bit>
#include <cmath>
#include <cstdint>

namespace cdpr {

/// min(max(x, −limit), limit); NaN stays NaN.
[[gnu::always_inline]] inline double clamp_symmetric(double x, double limit) {
  const double up = x < -limit ? -limit : x;
  return limit < up ? limit : up;
}

/// Clamp = false skips the clamp, for callers whose arguments are known to lie in [−708, 708].
template <int N, bool Clamp = true>
[[gnu::always_inline]] inline void exp_series_n(double (&x)[N]) {
  constexpr double shifter = 6755399441055744.0;  // 1.5 · 2^52: adding it rounds to an integer
  // Taylor coefficients 1/i!, i = 0 … 13, evaluated by Estrin's scheme: pairs, then pairs of pairs
  // with r², r⁴, r⁸. Four multiply-add levels deep instead of Horner's thirteen, for four more
  // operations; the shorter chain measured faster in the batched rollout (results/performance.md).
  constexpr double c[14] = {1.0,           1.0,           0.5,            1.0 / 6.0,       1.0 / 24.0,
                            1.0 / 120.0,   1.0 / 720.0,   1.0 / 5040.0,   1.0 / 40320.0,   1.0 / 362880.0,
                            1.0 / 3628800.0, 1.0 / 39916800.0, 1.0 / 479001600.0, 1.0 / 6227020800.0};
  double n[N], p[N];
#pragma GCC unroll 32
  for (int i = 0; i < N; ++i) {
    const double v = Clamp ? clamp_symmetric(x[i], 708.0) : x[i];
    n[i] = std::fma(v, 1.4426950408889634074, shifter) - shifter;
    const double r = std::fma(-n[i], 1.42860682030941723212e-6, std::fma(-n[i], 0.693145751953125, v));
    const double r2 = r * r, r4 = r2 * r2, r8 = r4 * r4;
    const double q0 = std::fma(c[1], r, c[0]), q1 = std::fma(c[3], r, c[2]), q2 = std::fma(c[5], r, c[4]);
    const double q3 = std::fma(c[7], r, c[6]), q4 = std::fma(c[9], r, c[8]), q5 = std::fma(c[11], r, c[10]);
    const double q6 = std::fma(c[13], r, c[12]);
    const double s0 = std::fma(q1, r2, q0), s1 = std::fma(q3, r2, q2), s2 = std::fma(q5, r2, q4), s3 = q6;
    const double t0 = std::fma(s1, r4, s0), t1 = std::fma(s3, r4, s2);
    p[i] = std::fma(t1, r8, t0);
  }
  // 2^n: n + 1023 sits in the low mantissa bits of n + shifter + 1023; shift it into the exponent.
#pragma GCC unroll 32
  for (int i = 0; i < N; ++i) {
    const std::uint64_t bits = std::bit_cast<std::uint64_t>(n[i] + (shifter + 1023.0)) << 52;
    x[i] = p[i] * std::bit_cast<double>(bits);
  }
}

[[gnu::always_inline]] inline double exp_series(double x) {
  double v[1] = {x};
  exp_series_n<1>(v);
  return v[0];
}

}  // namespace cdpr
