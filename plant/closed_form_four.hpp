#pragma once
// The N = 4 closed form of the tension distribution (model.md §3), on plain doubles so that the scalar
// rollout and every lane of the batched one run the very same operations. W = −[u_0 … u_3] has a
// one-dimensional null space spanned by n; T = T0 + λ n with T0 = Wᵀ(W Wᵀ)⁻¹τ (the least-norm
// solution, orthogonal to n), so ‖T‖² = ‖T0‖² + λ²‖n‖² and the answer is the feasible λ of least |λ|.

namespace cdpr {

/// u: unit vectors u_i = (P − A_i)/l_i. On success (a feasible λ exists and W Wᵀ is well conditioned)
/// writes T and F = W T and returns true; otherwise returns false and leaves the case to the general
/// method (nearest feasible force).
[[gnu::always_inline]] inline bool four_cable_tensions(const double (&u)[4][3], double tx, double ty, double tz,
                                                       double lo, double hi, double (&T)[4], double (&F)[3]) {
  double m00 = 0, m01 = 0, m02 = 0, m11 = 0, m12 = 0, m22 = 0;  // W Wᵀ = Σ u_i u_iᵀ
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) {
    const double x = u[i][0], y = u[i][1], z = u[i][2];
    m00 += x * x, m01 += x * y, m02 += x * z, m11 += y * y, m12 += y * z, m22 += z * z;
  }
  // y = (W Wᵀ)⁻¹ τ by the adjugate.
  const double i00 = m11 * m22 - m12 * m12, i01 = m02 * m12 - m01 * m22, i02 = m01 * m12 - m02 * m11;
  const double i11 = m00 * m22 - m02 * m02, i12 = m01 * m02 - m00 * m12, i22 = m00 * m11 - m01 * m01;
  const double det = m00 * i00 + m01 * i01 + m02 * i02;
  const double trace = m00 + m11 + m22;
  const double inv_det = 1.0 / det;
  const double yx = (i00 * tx + i01 * ty + i02 * tz) * inv_det;
  const double yy = (i01 * tx + i11 * ty + i12 * tz) * inv_det;
  const double yz = (i02 * tx + i12 * ty + i22 * tz) * inv_det;
  bool ok = det > 1e-12 * trace * trace * trace;
  double T0[4], n[4];
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) T0[i] = -(u[i][0] * yx + u[i][1] * yy + u[i][2] * yz);  // T0 = Wᵀ y
  // n_i = (−1)^i det(the other three u): Σ n_i u_i = 0 (a 4 × 4 determinant with a repeated row).
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) {
    const int p = i == 0 ? 1 : 0, q = i <= 1 ? 2 : 1, r = i <= 2 ? 3 : 2;
    const double c0 = u[q][1] * u[r][2] - u[q][2] * u[r][1];
    const double c1 = u[q][2] * u[r][0] - u[q][0] * u[r][2];
    const double c2 = u[q][0] * u[r][1] - u[q][1] * u[r][0];
    n[i] = (i % 2 ? -1.0 : 1.0) * (u[p][0] * c0 + u[p][1] * c1 + u[p][2] * c2);
  }
  // λ n does not depend on the scale of n, so n stays unnormalised; "flat" is relative to ‖n‖.
  const double flat_sq = 1e-28 * (((n[0] * n[0] + n[1] * n[1]) + n[2] * n[2]) + n[3] * n[3]);
  double lam_lo = -__builtin_inf(), lam_hi = __builtin_inf();
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) {  // lo ≤ T0_i + λ n_i ≤ hi
    const bool flat = n[i] * n[i] < flat_sq;
    const double inv_n = 1.0 / n[i];
    const double q1 = (lo - T0[i]) * inv_n, q2 = (hi - T0[i]) * inv_n;
    const double qa = q1 < q2 ? q1 : q2, qb = q1 < q2 ? q2 : q1;
    lam_lo = flat | !(qa > lam_lo) ? lam_lo : qa;
    lam_hi = flat | !(qb < lam_hi) ? lam_hi : qb;
    ok = ok & !(flat & !((T0[i] >= lo) & (T0[i] <= hi)));  // & not &&: no branches, so lanes vectorise
  }
  ok = ok & (lam_lo <= lam_hi);
  const double lambda = 0.0 < lam_lo ? lam_lo : (0.0 > lam_hi ? lam_hi : 0.0);
  F[0] = F[1] = F[2] = 0.0;
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) {
    double Ti = T0[i] + lambda * n[i];
    Ti = Ti < lo ? lo : (Ti > hi ? hi : Ti);  // only round-off puts a feasible T_i outside
    T[i] = Ti;
    F[0] -= u[i][0] * Ti, F[1] -= u[i][1] * Ti, F[2] -= u[i][2] * Ti;  // F = W T
  }
  return ok;
}

}  // namespace cdpr
