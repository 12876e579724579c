#pragma once
// The three axes of the AFSC compensator on plain doubles, shared by the scalar controller and every
// lane of the batched rollout so both run the same operations (model.md §3, eq. 18, 21, 26).
// With z_{jk} = a_j b_k (the basis factorises, see fuzzy_basis), F̂ = φᵀz = Σ_j a_j (Σ_k φ_jk b_k) and
// the update φ_jk += Ts·Γ·σ·a_j b_k is applied as (Ts·Γ·σ·a_j)·b_k.
//
// The six membership evaluations of a step (e and ė of three axes) run together, loops over the
// inputs innermost, so that their independent dependency chains overlap; axis by axis measured
// slower (results/performance.md). Each input sees the same operations whichever way they are
// interleaved, so the bits do not depend on it.
#include <cmath>

#include "controller/exp_series.hpp"
#include "controller/fuzzy_compensator.hpp"

namespace cdpr {

/// For each input x[i]: ã_{ij} ∝ μ_j(x[i]), scaled so the largest is ≥ 1 and all are ≤ e^200, and
/// sum[i] = Σ_j ã_{ij}. a_{ij} = ã_{ij} / sum[i] is eq. 18's factor for that input.
template <bool Recurrence, int N>
[[gnu::always_inline]] inline void memberships(const MembershipConstants& k, const double (&x)[N],
                                               double (&a)[N][kMembership], double (&sum)[N]) {
  if constexpr (Recurrence) {
    double R[N];
#pragma GCC unroll 32
    for (int i = 0; i < N; ++i) {
      R[i] = clamp_symmetric(k.beta_per_unit * (k.scale * x[i] - k.center), 100.0);
    }
    exp_series_n<N, false>(R);  // |β| ≤ 100: no clamp needed
#pragma GCC unroll 32
    for (int i = 0; i < N; ++i) {
      const double Ri = 1.0 / R[i];
      a[i][0] = (Ri * Ri) * k.g0, a[i][1] = Ri * k.g1, a[i][2] = 1.0, a[i][3] = R[i] * k.g1;
      a[i][4] = (R[i] * R[i]) * k.g0;
    }
  } else {
    double peak[N];
#pragma GCC unroll 32
    for (int i = 0; i < N; ++i) peak[i] = -__builtin_inf();
#pragma GCC unroll 5
    for (int j = 0; j < kMembership; ++j)
#pragma GCC unroll 32
      for (int i = 0; i < N; ++i) {
        const double d = k.scale * x[i] - k.centers[j];
        a[i][j] = -d * d * k.inv_two_var;
        peak[i] = a[i][j] > peak[i] ? a[i][j] : peak[i];
      }
    double arg[N * kMembership];
#pragma GCC unroll 5
    for (int j = 0; j < kMembership; ++j)
#pragma GCC unroll 32
      for (int i = 0; i < N; ++i) arg[N * j + i] = a[i][j] - peak[i];
    exp_series_n<N * kMembership>(arg);
#pragma GCC unroll 5
    for (int j = 0; j < kMembership; ++j)
#pragma GCC unroll 32
      for (int i = 0; i < N; ++i) a[i][j] = arg[N * j + i];
  }
#pragma GCC unroll 32
  for (int i = 0; i < N; ++i) sum[i] = (((a[i][0] + a[i][1]) + a[i][2]) + a[i][3]) + a[i][4];
}

/// For each axis n: out[n] = F̂_n with the weights as they are, then φ_n ← φ_n + gain·σ_n·z_n
/// (gain = Ts·Γ). φ_{n,jk} is phi[n][(5j + k)·Stride]. The normalisation of z = (ã ⊗ b̃)/(Σã Σb̃) is
/// applied once, to F̂ and to the step.
template <int Stride, bool Recurrence>
[[gnu::always_inline]] inline void fuzzy_axes(const MembershipConstants& k, const double (&e)[3],
                                              const double (&e_dot)[3], const double (&sigma)[3], double gain,
                                              double* const (&phi)[3], double (&out)[3]) {
  // Inputs in the order e_x, ė_x, e_y, ė_y, e_z, ė_z: a row of ab per input, Σ in sum.
  const double x[6] = {e[0], e_dot[0], e[1], e_dot[1], e[2], e_dot[2]};
  double ab[6][kMembership], sum[6];
  memberships<Recurrence, 6>(k, x, ab, sum);
  double inv[3], step[3];
#pragma GCC unroll 3
  for (int n = 0; n < 3; ++n) {
    inv[n] = 1.0 / (sum[2 * n] * sum[2 * n + 1]);
    step[n] = (gain * sigma[n]) * inv[n];
    out[n] = 0.0;
  }
  // One pass over φ: F̂ reads each weight as it was, the update writes it back (φ is the largest
  // state of a rollout, 75 values a lane; reading it once instead of twice is what pays). Axis by
  // axis: interleaving the axes here would need more registers than there are.
#pragma GCC unroll 3
  for (int n = 0; n < 3; ++n) {
    const double* a = ab[2 * n];
    const double* b = ab[2 * n + 1];
#pragma GCC unroll 5
    for (int j = 0; j < kMembership; ++j) {
      double row = 0.0;
      const double sa = step[n] * a[j];
#pragma GCC unroll 5
      for (int c = 0; c < kMembership; ++c) {
        double& w = phi[n][(kMembership * j + c) * Stride];
        const double old = w;
        row = std::fma(old, b[c], row);  // explicit fusing: the same bits on every ISA (exp_series.hpp)
        w = std::fma(sa, b[c], old);
      }
      out[n] = std::fma(a[j], row, out[n]);
    }
    out[n] *= inv[n];
  }
}

}  // namespace cdpr
