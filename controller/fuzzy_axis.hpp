#pragma once
// One axis of the AFSC compensator on plain doubles, shared by the scalar controller and every lane
// of the batched rollout so both run the very same operations (model.md §3, eq. 18, 21, 26).
// With z_{jk} = a_j b_k (the basis factorises, see fuzzy_basis), F̂ = φᵀz = Σ_j a_j (Σ_k φ_jk b_k) and
// the update φ_jk += Ts·Γ·σ·a_j b_k is applied as (Ts·Γ·σ·a_j)·b_k.
#include "controller/exp_series.hpp"
#include "controller/fuzzy_compensator.hpp"

namespace cdpr {

/// ã_j ∝ μ_j(x), scaled so the largest is ≥ 1 and all are ≤ e^200; returns Σ ã. a_j = ã_j / Σ ã is
/// eq. 18's factor for this input.
template <bool Recurrence>
[[gnu::always_inline]] inline double memberships(const MembershipConstants& k, double x, double (&a)[kMembership]) {
  if constexpr (Recurrence) {
    double beta = k.beta_per_unit * (k.scale * x - k.center);
    beta = beta < -100.0 ? -100.0 : (beta > 100.0 ? 100.0 : beta);
    const double R = exp_series(beta), Ri = 1.0 / R;
    a[0] = (Ri * Ri) * k.g0, a[1] = Ri * k.g1, a[2] = 1.0, a[3] = R * k.g1, a[4] = (R * R) * k.g0;
  } else {
    double peak = -__builtin_inf();
#pragma GCC unroll 5
    for (int j = 0; j < kMembership; ++j) {
      const double d = k.scale * x - k.centers[j];
      a[j] = -d * d * k.inv_two_var;
      peak = a[j] > peak ? a[j] : peak;
    }
#pragma GCC unroll 5
    for (int j = 0; j < kMembership; ++j) a[j] = exp_series(a[j] - peak);
  }
  return (((a[0] + a[1]) + a[2]) + a[3]) + a[4];
}

/// F̂_n with the weights as they are, then φ ← φ + gain·σ·z (gain = Ts·Γ). φ_{jk} is phi[(5j + k)·Stride].
/// The normalisation of z = (ã ⊗ b̃)/(Σã Σb̃) is applied once, to F̂ and to the step.
template <int Stride, bool Recurrence>
[[gnu::always_inline]] inline double fuzzy_axis(const MembershipConstants& k, double e, double e_dot, double sigma,
                                                double gain, double* phi) {
  double a[kMembership], b[kMembership];
  const double inv = 1.0 / (memberships<Recurrence>(k, e, a) * memberships<Recurrence>(k, e_dot, b));
  double out = 0.0;
#pragma GCC unroll 5
  for (int j = 0; j < kMembership; ++j) {
    double row = 0.0;
#pragma GCC unroll 5
    for (int k = 0; k < kMembership; ++k) row += phi[(kMembership * j + k) * Stride] * b[k];
    out += a[j] * row;
  }
  out *= inv;
  const double step = (gain * sigma) * inv;
#pragma GCC unroll 5
  for (int j = 0; j < kMembership; ++j) {
    const double sa = step * a[j];
#pragma GCC unroll 5
    for (int k = 0; k < kMembership; ++k) phi[(kMembership * j + k) * Stride] += sa * b[k];
  }
  return out;
}

}  // namespace cdpr
