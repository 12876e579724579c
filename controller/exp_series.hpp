#pragma once
// exp(x) in plain arithmetic, so that it vectorises across the lanes of the batched rollout and the
// scalar rollout computes the very same bits: exp(x) = 2^n · exp(r), n = round(x / ln 2),
// r = x − n ln 2 with ln 2 split (Cody–Waite) so n·ln2_hi is exact, exp(r) by its Taylor series to
// r¹³ (|r| ≤ 0.347: truncation < 5e-18 relative). Within 2 ulp of std::exp on [−708, 708]
// (tests/controller/exp_series_test.cpp); inputs outside are clamped.
//
// exp_series_n evaluates N independent arguments with every step looping over the N, so their
// dependency chains (13 Horner steps each) interleave in the instruction stream instead of running
// one after another: the batched rollout is bound by latency, not by arithmetic (results/performance.md).
// Each element sees exactly the operations of exp_series, so both give the same bits.
#include <bit>
#include <cstdint>

namespace cdpr {

/// min(max(x, −708), 708), written as the comparisons x86's minpd/maxpd make in one instruction
/// (NaN stays NaN).
[[gnu::always_inline]] inline double clamp_exp_argument(double x) {
  const double up = x < -708.0 ? -708.0 : x;
  return 708.0 < up ? 708.0 : up;
}

/// Clamp = false skips the clamp, for callers whose arguments are known to lie in [−708, 708].
template <int N, bool Clamp = true>
[[gnu::always_inline]] inline void exp_series_n(double (&x)[N]) {
  constexpr double shifter = 6755399441055744.0;  // 1.5 · 2^52: adding it rounds to an integer
  constexpr double c[] = {1.0 / 6227020800.0, 1.0 / 479001600.0, 1.0 / 39916800.0, 1.0 / 3628800.0,
                          1.0 / 362880.0,     1.0 / 40320.0,     1.0 / 5040.0,     1.0 / 720.0,
                          1.0 / 120.0,        1.0 / 24.0,        1.0 / 6.0,        0.5,
                          1.0,                1.0};
  double n[N], r[N], p[N];
#pragma GCC unroll 32
  for (int i = 0; i < N; ++i) {
    const double v = Clamp ? clamp_exp_argument(x[i]) : x[i];
    n[i] = (v * 1.4426950408889634074 + shifter) - shifter;
    r[i] = (v - n[i] * 0.693145751953125) - n[i] * 1.42860682030941723212e-6;
    p[i] = c[0];
  }
#pragma GCC unroll 13
  for (int t = 1; t < 14; ++t)
#pragma GCC unroll 32
    for (int i = 0; i < N; ++i) p[i] = p[i] * r[i] + c[t];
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
