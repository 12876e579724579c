#pragma once
// The N = 4 closed form of the tension distribution (model.md §3), on plain doubles so that the scalar
// rollout and every lane of the batched one run the same operations. W = −[u_0 … u_3] has a
// one-dimensional null space spanned by n; T = T0 + λ n with T0 = Wᵀ(W Wᵀ)⁻¹τ (the least-norm
// solution, orthogonal to n), so ‖T‖² = ‖T0‖² + λ²‖n‖² and the answer is the feasible λ of least |λ|.
//
// In three stages, because the second is rarely needed: where every T0_i already lies in [lo, hi]
// (at the paper's gains a cable is at a bound in only 17 of 20 000 steps), λ = 0 and n is never formed. Sums are pairwise,
// so their dependency chains are short.

namespace cdpr {

/// Stage 1. u: unit vectors u_i = (P − A_i)/l_i. Writes T0 = Wᵀ(W Wᵀ)⁻¹τ (by the adjugate) and returns
/// 1 where W Wᵀ is well conditioned, else 0.
[[gnu::always_inline]] inline double four_cable_least_norm(const double (&u)[4][3], double tx, double ty, double tz,
                                                           double (&T0)[4]) {
  auto sum_uu = [&](int r, int c) {  // (W Wᵀ)_rc = Σ_i u_ir u_ic, pairwise
    return (u[0][r] * u[0][c] + u[1][r] * u[1][c]) + (u[2][r] * u[2][c] + u[3][r] * u[3][c]);
  };
  const double m00 = sum_uu(0, 0), m01 = sum_uu(0, 1), m02 = sum_uu(0, 2);
  const double m11 = sum_uu(1, 1), m12 = sum_uu(1, 2), m22 = sum_uu(2, 2);
  const double a00 = m11 * m22 - m12 * m12, a01 = m02 * m12 - m01 * m22, a02 = m01 * m12 - m02 * m11;
  const double a11 = m00 * m22 - m02 * m02, a12 = m01 * m02 - m00 * m12, a22 = m00 * m11 - m01 * m01;
  const double det = m00 * a00 + (m01 * a01 + m02 * a02);
  const double trace = m00 + m11 + m22;
  const double inv_det = 1.0 / det;
  const double yx = (a00 * tx + (a01 * ty + a02 * tz)) * inv_det;  // y = (W Wᵀ)⁻¹ τ
  const double yy = (a01 * tx + (a11 * ty + a12 * tz)) * inv_det;
  const double yz = (a02 * tx + (a12 * ty + a22 * tz)) * inv_det;
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) T0[i] = -(u[i][0] * yx + (u[i][1] * yy + u[i][2] * yz));  // T0 = Wᵀ y
  return det > 1e-12 * trace * trace * trace ? 1.0 : 0.0;
}

/// Whether λ = 0 is feasible: every T0_i in [lo, hi] (false for NaN).
[[gnu::always_inline]] inline bool four_cable_in_box(const double (&T0)[4], double lo, double hi) {
  return ((T0[0] >= lo) & (T0[0] <= hi)) & ((T0[1] >= lo) & (T0[1] <= hi)) & ((T0[2] >= lo) & (T0[2] <= hi)) &
         ((T0[3] >= lo) & (T0[3] <= hi));  // & not &&: no branches, so lanes vectorise
}

/// Stage 2: the feasible λ of least |λ|, T = T0 + λ n. Returns false where no λ exists. Where T0 is
/// in the box this gives λ = 0 and T = T0 (up to the sign of a zero), which is why callers skip it there.
[[gnu::always_inline]] inline bool four_cable_lambda(const double (&u)[4][3], const double (&T0)[4], double lo,
                                                     double hi, double (&T)[4]) {
  double n[4];  // n_i = (−1)^i det(the other three u): Σ n_i u_i = 0 (a 4 × 4 determinant with a repeated row)
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) {
    const int p = i == 0 ? 1 : 0, q = i <= 1 ? 2 : 1, r = i <= 2 ? 3 : 2;
    const double c0 = u[q][1] * u[r][2] - u[q][2] * u[r][1];
    const double c1 = u[q][2] * u[r][0] - u[q][0] * u[r][2];
    const double c2 = u[q][0] * u[r][1] - u[q][1] * u[r][0];
    n[i] = (i % 2 ? -1.0 : 1.0) * (u[p][0] * c0 + (u[p][1] * c1 + u[p][2] * c2));
  }
  // λ n does not depend on the scale of n, so n stays unnormalised; "flat" is relative to ‖n‖.
  const double flat_sq = 1e-28 * ((n[0] * n[0] + n[1] * n[1]) + (n[2] * n[2] + n[3] * n[3]));
  double qa[4], qb[4];
  bool ok = true;
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) {
    // lo ≤ T0_i + λ n_i ≤ hi bounds λ to [qa_i, qb_i]; a flat n_i (or a NaN bound) bounds nothing.
    const bool flat = n[i] * n[i] < flat_sq;
    const double inv_n = 1.0 / n[i];
    const double q1 = (lo - T0[i]) * inv_n, q2 = (hi - T0[i]) * inv_n;
    const double lower = q1 < q2 ? q1 : q2, upper = q1 < q2 ? q2 : q1;
    qa[i] = (flat | !(lower > -__builtin_inf())) ? -__builtin_inf() : lower;
    qb[i] = (flat | !(upper < __builtin_inf())) ? __builtin_inf() : upper;
    ok = ok & !(flat & !((T0[i] >= lo) & (T0[i] <= hi)));
  }
  const double lo01 = qa[0] < qa[1] ? qa[1] : qa[0], lo23 = qa[2] < qa[3] ? qa[3] : qa[2];
  const double hi01 = qb[1] < qb[0] ? qb[1] : qb[0], hi23 = qb[3] < qb[2] ? qb[3] : qb[2];
  const double lam_lo = lo01 < lo23 ? lo23 : lo01, lam_hi = hi23 < hi01 ? hi23 : hi01;
  ok = ok & (lam_lo <= lam_hi);
  const double lambda = 0.0 < lam_lo ? lam_lo : (0.0 > lam_hi ? lam_hi : 0.0);
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) {
    const double Ti = T0[i] + lambda * n[i];
    T[i] = Ti < lo ? lo : (Ti > hi ? hi : Ti);  // only round-off puts a feasible T_i outside
  }
  return ok;
}

/// Stage 3: F = W T.
[[gnu::always_inline]] inline void four_cable_force(const double (&u)[4][3], const double (&T)[4], double (&F)[3]) {
#pragma GCC unroll 3
  for (int c = 0; c < 3; ++c) F[c] = -((u[0][c] * T[0] + u[1][c] * T[1]) + (u[2][c] * T[2] + u[3][c] * T[3]));
}

/// All three (the scalar path). On success (W Wᵀ well conditioned and a feasible λ) writes T and F and
/// returns true; otherwise returns false and leaves the case to the general method (nearest feasible force).
[[gnu::always_inline]] inline bool four_cable_tensions(const double (&u)[4][3], double tx, double ty, double tz,
                                                       double lo, double hi, double (&T)[4], double (&F)[3]) {
  double T0[4];
  bool ok = four_cable_least_norm(u, tx, ty, tz, T0) != 0.0;
  if (four_cable_in_box(T0, lo, hi)) {
#pragma GCC unroll 4
    for (int i = 0; i < 4; ++i) T[i] = T0[i];
  } else {
    ok = ok & four_cable_lambda(u, T0, lo, hi, T);
  }
  four_cable_force(u, T, F);
  return ok;
}

}  // namespace cdpr
