#pragma once
// The N = 4 closed form of the tension distribution (model.md §3), on plain doubles so that the scalar
// rollout and every lane of the batched one run the same operations. W = −[u_0 … u_3] has a
// one-dimensional null space spanned by n; T = T0 + λ n with T0 = Wᵀ(W Wᵀ)⁻¹τ (the least-norm
// solution, orthogonal to n), so ‖T‖² = ‖T0‖² + λ²‖n‖² and the answer is the feasible λ of least |λ|.
//
// Split in two: what depends only on the platform position (FourCableGeometry: (W Wᵀ)⁻¹ by the
// adjugate, n, 1/n_i) and what depends on τ. Sums are pairwise, so their dependency chains are short.

namespace cdpr {

struct FourCableGeometry {
  double adj[6];     // adjugate of W Wᵀ: i00 i01 i02 i11 i12 i22
  double inv_det;    // 1 / det(W Wᵀ)
  double n[4];       // null vector, n_i = (−1)^i det(the other three u), unnormalised
  double inv_n[4];   // 1 / n_i
  double flat[4];    // 1 where n_i is negligible against ‖n‖ (T_i then does not depend on λ), else 0
  double ok;         // 1 where W Wᵀ is well conditioned, else 0
};

/// u: unit vectors u_i = (P − A_i)/l_i.
/// (Fields as separate arrays, not the struct, so that the batched rollout's lanes vectorise.)
[[gnu::always_inline]] inline void four_cable_geometry(const double (&u)[4][3], double (&adj)[6], double& inv_det,
                                                       double (&n)[4], double (&inv_n)[4], double (&flat)[4],
                                                       double& ok) {
  auto sum_uu = [&](int r, int c) {  // (W Wᵀ)_rc = Σ_i u_ir u_ic, pairwise
    return (u[0][r] * u[0][c] + u[1][r] * u[1][c]) + (u[2][r] * u[2][c] + u[3][r] * u[3][c]);
  };
  const double m[6] = {sum_uu(0, 0), sum_uu(0, 1), sum_uu(0, 2), sum_uu(1, 1), sum_uu(1, 2), sum_uu(2, 2)};
  const double m00 = m[0], m01 = m[1], m02 = m[2], m11 = m[3], m12 = m[4], m22 = m[5];
  adj[0] = m11 * m22 - m12 * m12, adj[1] = m02 * m12 - m01 * m22, adj[2] = m01 * m12 - m02 * m11;
  adj[3] = m00 * m22 - m02 * m02, adj[4] = m01 * m02 - m00 * m12, adj[5] = m00 * m11 - m01 * m01;
  const double det = m00 * adj[0] + (m01 * adj[1] + m02 * adj[2]);
  const double trace = m00 + m11 + m22;
  inv_det = 1.0 / det;
  ok = det > 1e-12 * trace * trace * trace ? 1.0 : 0.0;
  // n_i = (−1)^i det(the other three u): Σ n_i u_i = 0 (a 4 × 4 determinant with a repeated row).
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
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) {
    flat[i] = n[i] * n[i] < flat_sq ? 1.0 : 0.0;
    inv_n[i] = 1.0 / n[i];
  }
}

[[gnu::always_inline]] inline void four_cable_geometry(const double (&u)[4][3], FourCableGeometry& g) {
  four_cable_geometry(u, g.adj, g.inv_det, g.n, g.inv_n, g.flat, g.ok);
}

/// On success (a feasible λ exists and W Wᵀ is well conditioned) writes T and F = W T and returns
/// true; otherwise returns false and leaves the case to the general method (nearest feasible force).
[[gnu::always_inline]] inline bool four_cable_tensions(const double (&a)[6], double inv_det, const double (&n)[4],
                                                       const double (&inv_n)[4], const double (&flat_)[4],
                                                       double geometry_ok, const double (&u)[4][3], double tx,
                                                       double ty, double tz, double lo, double hi, double (&T)[4],
                                                       double (&F)[3]) {
  // y = (W Wᵀ)⁻¹ τ by the adjugate.
  const double yx = (a[0] * tx + (a[1] * ty + a[2] * tz)) * inv_det;
  const double yy = (a[1] * tx + (a[3] * ty + a[4] * tz)) * inv_det;
  const double yz = (a[2] * tx + (a[4] * ty + a[5] * tz)) * inv_det;
  double T0[4], qa[4], qb[4];
  bool ok = geometry_ok != 0.0;
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) {
    T0[i] = -(u[i][0] * yx + (u[i][1] * yy + u[i][2] * yz));  // T0 = Wᵀ y
    // lo ≤ T0_i + λ n_i ≤ hi bounds λ to [qa_i, qb_i]; a flat n_i (or a NaN bound) bounds nothing.
    const bool flat = flat_[i] != 0.0;
    const double q1 = (lo - T0[i]) * inv_n[i], q2 = (hi - T0[i]) * inv_n[i];
    const double lower = q1 < q2 ? q1 : q2, upper = q1 < q2 ? q2 : q1;
    qa[i] = flat | !(lower > -__builtin_inf()) ? -__builtin_inf() : lower;
    qb[i] = flat | !(upper < __builtin_inf()) ? __builtin_inf() : upper;
    ok = ok & !(flat & !((T0[i] >= lo) & (T0[i] <= hi)));  // & not &&: no branches, so lanes vectorise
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
#pragma GCC unroll 3
  for (int c = 0; c < 3; ++c) F[c] = -((u[0][c] * T[0] + u[1][c] * T[1]) + (u[2][c] * T[2] + u[3][c] * T[3]));  // F = W T
  return ok;
}

[[gnu::always_inline]] inline bool four_cable_tensions(const FourCableGeometry& g, const double (&u)[4][3], double tx,
                                                       double ty, double tz, double lo, double hi, double (&T)[4],
                                                       double (&F)[3]) {
  return four_cable_tensions(g.adj, g.inv_det, g.n, g.inv_n, g.flat, g.ok, u, tx, ty, tz, lo, hi, T, F);
}

}  // namespace cdpr
