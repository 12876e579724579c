#pragma once
// model.md §3, N ≠ 4 (and any N): the minimum 2-norm tensions T with W T = τ, T_min ≤ T ≤ T_max, by
// Newton's method on the dual, for L problems in lockstep (structure of arrays, one lane each).
// Written once: the batched rollout runs it on its 8 lanes (rollout/closed_loop.cpp) and
// tension_distribution() on one (L = 1), so both give the same bits.
//
// The minimiser of ½‖T‖² on {W T = τ} ∩ box is T(y) = clamp(Wᵀy, lo, hi) for the y ∈ R³ with
// W T(y) = τ (the KKT conditions of the QP; sufficient, as the QP is convex). That equation is
// piecewise linear in y: on a fixed free set F (components strictly inside the box) it is linear,
// with Jacobian J = Σ_{i∈F} w_i w_iᵀ. One Newton step from a y with the final free set lands on the
// solution; between control steps W and τ change little, so a lane starts from its previous step's
// y (a warm start) and typically needs one step and one check. A cold lane starts from the
// unconstrained solution y0 = (W Wᵀ)⁻¹ τ, which is already the answer whenever Wᵀy0 is in the box.
// A lane that does not converge in kDualNewtonIterations steps (τ outside the wrench-feasible set: the
// dual is unbounded; a free set that spans less than R³; a rare cycle without line search) is
// reported as failed, for the caller's robust method (tension_distribution.cpp).
#include <cmath>

#include "plant/frame.hpp"

namespace cdpr {

inline constexpr int kDualNewtonIterations = 8;

template <int L>
struct DualNewtonLanes {
  double w[kMaxCables][3][L];  // in: the columns w_i of W (= −u_i)
  double tau[3][L];            // in: τ
  double y[3][L];              // in: the start (where warm[l] = 1); out: the dual solution
  double warm[L];              // in: 1 = start from y, 0 = from y0
  double run[L];               // in: 1 = solve this lane; out: 0
  double ok[L];                // out: 1 = converged (T, F hold the answer), 0 = failed
  double T[kMaxCables][L];     // out: T = clamp(Wᵀy)
  double s[kMaxCables][L];     // scratch: Wᵀy
  double F[3][L];              // out: W T, summed over the cables in index order
};

// x = A⁻¹ b for symmetric A (entries a00 a01 a02 a11 a12 a22) by LDLᵀ without pivoting; false when a
// pivot is not > tiny (A is positive semi-definite here: a small pivot means a singular J).
[[gnu::always_inline]] inline bool solve_symmetric3(double a00, double a01, double a02, double a11, double a12,
                                                     double a22, double b0, double b1, double b2, double tiny,
                                                     double& x0, double& x1, double& x2) {
  const double d0 = a00;
  const double l10 = a01 / d0, l20 = a02 / d0;
  const double d1 = a11 - l10 * a01;
  const double l21 = (a12 - l20 * a01) / d1;
  const double d2 = a22 - l20 * a02 - l21 * (a12 - l20 * a01);
  const double z0 = b0, z1 = b1 - l10 * z0, z2 = b2 - l20 * z0 - l21 * z1;
  x2 = z2 / d2;
  x1 = z1 / d1 - l21 * x2;
  x0 = z0 / d0 - l10 * x1 - l20 * x2;
  return (d0 > tiny) & (d1 > tiny) & (d2 > tiny);
}

#define CDPR_DUAL_LANES _Pragma("omp simd") for (int l = 0; l < L; ++l)

/// Solves every lane with run[l] = 1 (n cables, limits [lo, hi]); leaves run[l] = 0 for all.
/// Allocates nothing.
template <int L>
[[gnu::always_inline]] inline void dual_newton_lanes(DualNewtonLanes<L>& d, int n, double lo, double hi) {
  double m[6][L];  // W Wᵀ, then J: entries 00 01 02 11 12 22
  // Columns of W are unit vectors, so tr(W Wᵀ) = n: a pivot below 1e-12 n is a singular matrix.
  const double tiny = 1e-12 * n;
  // The cold start y0 = (W Wᵀ)⁻¹ τ, where some lane needs it.
  double cold = 0.0;
  for (int l = 0; l < L; ++l) cold += d.run[l] != 0.0 && d.warm[l] == 0.0 ? 1.0 : 0.0;
  if (cold != 0.0) {
    CDPR_DUAL_LANES {
      for (int e = 0; e < 6; ++e) m[e][l] = 0.0;
    }
    for (int i = 0; i < n; ++i)
      CDPR_DUAL_LANES {
        const double a = d.w[i][0][l], b = d.w[i][1][l], c = d.w[i][2][l];
        m[0][l] += a * a, m[1][l] += a * b, m[2][l] += a * c, m[3][l] += b * b, m[4][l] += b * c, m[5][l] += c * c;
      }
    CDPR_DUAL_LANES {
      double y0, y1, y2;
      const bool ok = solve_symmetric3(m[0][l], m[1][l], m[2][l], m[3][l], m[4][l], m[5][l], d.tau[0][l], d.tau[1][l],
                                       d.tau[2][l], tiny, y0, y1, y2);
      const bool cold_lane = d.warm[l] == 0.0;
      d.y[0][l] = cold_lane ? y0 : d.y[0][l];
      d.y[1][l] = cold_lane ? y1 : d.y[1][l];
      d.y[2][l] = cold_lane ? y2 : d.y[2][l];
      d.run[l] = (d.run[l] != 0.0) & (ok | !cold_lane) ? 1.0 : 0.0;  // W of rank < 3: no cold start
    }
  }
  CDPR_DUAL_LANES d.ok[l] = 0.0;
  double tol[L];  // the residual that is rounding: of τ and of sums of tensions up to Σ T_i (+ Σ T_i below)
  CDPR_DUAL_LANES tol[l] = 1e-12 * (1.0 + std::sqrt(d.tau[0][l] * d.tau[0][l] + d.tau[1][l] * d.tau[1][l] +
                                                   d.tau[2][l] * d.tau[2][l]));
  double g[3][L] = {}, scale[L] = {};  // W T(y), then τ − W T(y); Σ T_i
  for (int iteration = 0;; ++iteration) {
    // s = Wᵀy, T(y) = clamp(s), W T(y): is y the solution? (Checked once more after the last step.)
    CDPR_DUAL_LANES {
      g[0][l] = 0.0;
      g[1][l] = 0.0;
      g[2][l] = 0.0;
      scale[l] = 0.0;
    }
    for (int i = 0; i < n; ++i)
      CDPR_DUAL_LANES {
        const double a = d.w[i][0][l], b = d.w[i][1][l], c = d.w[i][2][l];
        const double s = a * d.y[0][l] + b * d.y[1][l] + c * d.y[2][l];  // (Wᵀy)_i
        const double t = s < lo ? lo : (s > hi ? hi : s);
        g[0][l] += a * t, g[1][l] += b * t, g[2][l] += c * t;
        scale[l] += t;
        d.s[i][l] = s;
        d.T[i][l] = d.run[l] != 0.0 ? t : d.T[i][l];
      }
    double unsolved = 0.0;
    CDPR_DUAL_LANES {
      const bool run = d.run[l] != 0.0;
      const double r0 = d.tau[0][l] - g[0][l], r1 = d.tau[1][l] - g[1][l], r2 = d.tau[2][l] - g[2][l];
      const double eps = tol[l] + 1e-12 * scale[l];
      const bool done = run & (r0 * r0 + r1 * r1 + r2 * r2 <= eps * eps);
      d.F[0][l] = done ? g[0][l] : d.F[0][l];
      d.F[1][l] = done ? g[1][l] : d.F[1][l];
      d.F[2][l] = done ? g[2][l] : d.F[2][l];
      d.ok[l] = done ? 1.0 : d.ok[l];
      d.run[l] = run & !done ? 1.0 : 0.0;
      g[0][l] = r0, g[1][l] = r1, g[2][l] = r2;
    }
    for (int l = 0; l < L; ++l) unsolved += d.run[l];  // a plain reduction after the lane loop, which has none
    if (unsolved == 0.0) return;
    if (iteration == kDualNewtonIterations) break;  // not converged: failed (ok stays 0)
    // The Newton step on the free set at y: J Δ = τ − W T(y), J = Σ_{lo < s_i < hi} w_i w_iᵀ.
    CDPR_DUAL_LANES {
      for (int e = 0; e < 6; ++e) m[e][l] = 0.0;
    }
    for (int i = 0; i < n; ++i)
      CDPR_DUAL_LANES {
        const double a = d.w[i][0][l], b = d.w[i][1][l], c = d.w[i][2][l];
        const double s = d.s[i][l];
        const double f = (s > lo) & (s < hi) ? 1.0 : 0.0;
        m[0][l] += f * (a * a), m[1][l] += f * (a * b), m[2][l] += f * (a * c);
        m[3][l] += f * (b * b), m[4][l] += f * (b * c), m[5][l] += f * (c * c);
      }
    CDPR_DUAL_LANES {
      double x0, x1, x2;
      const bool solved = solve_symmetric3(m[0][l], m[1][l], m[2][l], m[3][l], m[4][l], m[5][l], g[0][l], g[1][l],
                                           g[2][l], tiny, x0, x1, x2);
      const bool step = (d.run[l] != 0.0) & solved;
      d.y[0][l] = step ? d.y[0][l] + x0 : d.y[0][l];
      d.y[1][l] = step ? d.y[1][l] + x1 : d.y[1][l];
      d.y[2][l] = step ? d.y[2][l] + x2 : d.y[2][l];
      d.run[l] = step ? 1.0 : 0.0;  // a singular J: this lane has failed
    }
  }
  CDPR_DUAL_LANES d.run[l] = 0.0;  // not converged: failed (ok stays 0)
}

#undef CDPR_DUAL_LANES

/// A warm start recovered from tensions T found by another method (the general one, where the dual
/// Newton method did not converge): the y with (Wᵀy)_i = T_i on the cables strictly inside the box,
/// in the least-squares sense, (W_F W_Fᵀ) y = W_F T_F. False when those cables do not span R³ (the
/// next step then starts cold). `w` as in DualNewtonLanes<1>.
inline bool recover_dual(const double (&w)[kMaxCables][3][1], const double* T, int n, double lo, double hi,
                         double (&y)[3]) {
  double m[6] = {0, 0, 0, 0, 0, 0}, b[3] = {0, 0, 0};
  for (int i = 0; i < n; ++i) {
    if (!(T[i] > lo && T[i] < hi)) continue;
    const double a = w[i][0][0], bb = w[i][1][0], c = w[i][2][0];
    m[0] += a * a, m[1] += a * bb, m[2] += a * c, m[3] += bb * bb, m[4] += bb * c, m[5] += c * c;
    b[0] += a * T[i], b[1] += bb * T[i], b[2] += c * T[i];
  }
  return solve_symmetric3(m[0], m[1], m[2], m[3], m[4], m[5], b[0], b[1], b[2], 1e-12 * n, y[0], y[1], y[2]);
}

}  // namespace cdpr
