#pragma once
// model.md §3: where no tensions in the box meet τ, the feasible force nearest to τ — F = W T for
// T = argmin ‖W T − τ‖₂ over [lo, hi]^N, the minimum-norm such T — for L problems in lockstep
// (structure of arrays, one lane each). Written once: the batched rollout runs it on its lanes
// (rollout/closed_loop.cpp) and tension_distribution() on one (L = 1), so both give the same bits.
//
// The feasible forces form a zonotope Z = {W T : T ∈ [lo, hi]^N}. In general position its facets are
// parallelograms, one pair per pair of cables (i, j): with n = w_i × w_j, the facet on the side σ n
// holds every other cable k at the bound that the sign of σ w_kᵀn picks and T_i, T_j anywhere in
// [lo, hi]. For τ outside Z the nearest point F* lies on a facet whose plane τ is outside of (τ − F*
// is in the normal cone at F*, so it has a positive component along some facet normal there), and
// for each pair only the facet on τ's side of the centre, σ = sign nᵀ(τ − F_c), can be one. So F* is
// the nearest of those facets' nearest points. On a facet that is a two-variable box-constrained
// least squares: where the unconstrained (T_i, T_j) is outside the box the answer lies on an edge
// whose bound it violates, so it is the better of "T_i clamped, then T_j solved and clamped" and the
// same the other way round (both points of Z, and one of them is the answer).
//
// Every answer is then checked, not trusted: with r = τ − F, it is the nearest force exactly when the
// KKT conditions of the convex QP hold (w_kᵀr ≥ 0 where T_k = hi, ≤ 0 where T_k = lo, = 0 in
// between), and its T is the only one giving F when at most two cables have w_kᵀr = 0 (only those
// can move) and those two are not parallel. A lane that fails the check (a degenerate geometry: parallel or coplanar cables, a tie
// within rounding) or whose τ is within rounding of Z is reported as not solved, for the general
// method of tension_distribution.cpp. The cost is fixed: N(N − 1)/2 facets, no iteration.
#include <algorithm>
#include <cmath>
#include <limits>

#include "plant/frame.hpp"

namespace cdpr {

template <int L>
struct NearestForceLanes {
  double w[kMaxCables][3][L];  // in: the columns w_i of W (= −u_i)
  double tau[3][L];            // in: τ
  double run[L];               // in: 1 = solve this lane; out: 0
  double ok[L];                // out: 1 = τ is outside Z and T, F are checked to be its nearest point
  double T[kMaxCables][L];     // out: the tensions (where ok)
  double F[3][L];              // out: W T, summed over the cables in index order (where ok)
  double facet[kMaxCables][L]; // scratch: the bound each cable takes on the current pair's facet
};

#define CDPR_NEAREST_LANES _Pragma("omp simd") for (int l = 0; l < L; ++l)

namespace nearest_force_detail {

[[gnu::always_inline]] inline double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

// ‖e‖², e = r0 − w_i a − w_j b.
[[gnu::always_inline]] inline double facet_distance(double r0, double r1, double r2, double i0, double i1, double i2,
                                                    double j0, double j1, double j2, double a, double b) {
  const double e0 = r0 - i0 * a - j0 * b, e1 = r1 - i1 * a - j1 * b, e2 = r2 - i2 * a - j2 * b;
  return e0 * e0 + e1 * e1 + e2 * e2;
}

}  // namespace nearest_force_detail

/// Solves every lane with run[l] = 1 (n cables, limits [lo, hi]); leaves run[l] = 0 for all.
/// Allocates nothing.
template <int L>
[[gnu::always_inline]] inline void nearest_force_lanes(NearestForceLanes<L>& d, int n, double lo, double hi) {
  const double mid = 0.5 * (lo + hi);
  double centre[3][L], best[L], nv[3][L], a[L], b[L], better[L];
  CDPR_NEAREST_LANES {
    centre[0][l] = centre[1][l] = centre[2][l] = 0.0;
    best[l] = std::numeric_limits<double>::infinity();
    d.ok[l] = 0.0;
  }
  // (Lane loops hold no inner loop over the three components: GCC would not vectorise them.)
  for (int k = 0; k < n; ++k)
    CDPR_NEAREST_LANES {
      centre[0][l] += d.w[k][0][l], centre[1][l] += d.w[k][1][l], centre[2][l] += d.w[k][2][l];
      d.T[k][l] = lo;  // (kept where no facet is found: the lane then fails its check)
    }
  CDPR_NEAREST_LANES {  // τ − F_c
    centre[0][l] = d.tau[0][l] - mid * centre[0][l];
    centre[1][l] = d.tau[1][l] - mid * centre[1][l];
    centre[2][l] = d.tau[2][l] - mid * centre[2][l];
  }
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      CDPR_NEAREST_LANES {  // σ n, n = w_i × w_j, on τ's side of the centre
        const double i0 = d.w[i][0][l], i1 = d.w[i][1][l], i2 = d.w[i][2][l];
        const double j0 = d.w[j][0][l], j1 = d.w[j][1][l], j2 = d.w[j][2][l];
        const double n0 = i1 * j2 - i2 * j1, n1 = i2 * j0 - i0 * j2, n2 = i0 * j1 - i1 * j0;
        const double side = n0 * centre[0][l] + n1 * centre[1][l] + n2 * centre[2][l];
        const double sigma = side < 0.0 ? -1.0 : 1.0;
        nv[0][l] = sigma * n0, nv[1][l] = sigma * n1, nv[2][l] = sigma * n2;
      }
      double base[3][L];  // the other cables' force on this facet
      CDPR_NEAREST_LANES base[0][l] = base[1][l] = base[2][l] = 0.0;
      for (int k = 0; k < n; ++k) {
        if (k == i || k == j) continue;
        CDPR_NEAREST_LANES {
          const double s = d.w[k][0][l] * nv[0][l] + d.w[k][1][l] * nv[1][l] + d.w[k][2][l] * nv[2][l];
          const double t = s > 0.0 ? hi : lo;
          d.facet[k][l] = t;
          base[0][l] += d.w[k][0][l] * t, base[1][l] += d.w[k][1][l] * t, base[2][l] += d.w[k][2][l] * t;
        }
      }
      // The facet's two-variable box least squares min ‖r0 − w_i a − w_j b‖, r0 = τ − base: from its
      // unconstrained solution (a0, b0), a clamped and b solved for it and clamped, or b clamped and a
      // solved for it; the better of the two points.
      CDPR_NEAREST_LANES {
        using namespace nearest_force_detail;
        const double i0 = d.w[i][0][l], i1 = d.w[i][1][l], i2 = d.w[i][2][l];
        const double j0 = d.w[j][0][l], j1 = d.w[j][1][l], j2 = d.w[j][2][l];
        const double r0 = d.tau[0][l] - base[0][l], r1 = d.tau[1][l] - base[1][l], r2 = d.tau[2][l] - base[2][l];
        const double aii = i0 * i0 + i1 * i1 + i2 * i2, ajj = j0 * j0 + j1 * j1 + j2 * j2;
        const double aij = i0 * j0 + i1 * j1 + i2 * j2;
        const double pi = i0 * r0 + i1 * r1 + i2 * r2, pj = j0 * r0 + j1 * r1 + j2 * r2;
        const double det = aii * ajj - aij * aij;  // = ‖w_i × w_j‖²: 0 for parallel cables
        const double a0 = (ajj * pi - aij * pj) / det, b0 = (aii * pj - aij * pi) / det;
        const double a1 = clamp(a0, lo, hi), b1 = clamp((pj - aij * a1) / ajj, lo, hi);
        const double b2 = clamp(b0, lo, hi), a2 = clamp((pi - aij * b2) / aii, lo, hi);
        const double d1 = facet_distance(r0, r1, r2, i0, i1, i2, j0, j1, j2, a1, b1);
        const double d2 = facet_distance(r0, r1, r2, i0, i1, i2, j0, j1, j2, a2, b2);
        const bool first = d1 <= d2;
        const double dist = first ? d1 : d2;
        const bool improves = (det > 1e-12 * aii * ajj) & (dist < best[l]);  // NaN compares false
        best[l] = improves ? dist : best[l];
        a[l] = first ? a1 : a2, b[l] = first ? b1 : b2, better[l] = improves ? 1.0 : 0.0;
      }
      for (int k = 0; k < n; ++k) {
        const double* t = k == i ? a : (k == j ? b : d.facet[k]);
        CDPR_NEAREST_LANES d.T[k][l] = better[l] != 0.0 ? t[l] : d.T[k][l];
      }
    }
  // F = W T, then the check: KKT for the QP, T the only tensions giving F, τ outside Z.
  double r[3][L], scale[L];
  CDPR_NEAREST_LANES {
    d.F[0][l] = d.F[1][l] = d.F[2][l] = 0.0;
    scale[l] = 1.0 + std::sqrt(d.tau[0][l] * d.tau[0][l] + d.tau[1][l] * d.tau[1][l] + d.tau[2][l] * d.tau[2][l]);
  }
  for (int k = 0; k < n; ++k)
    CDPR_NEAREST_LANES {
      const double t = d.T[k][l];
      d.F[0][l] += d.w[k][0][l] * t, d.F[1][l] += d.w[k][1][l] * t, d.F[2][l] += d.w[k][2][l] * t;
      scale[l] += t;
    }
  double good[L], moving[L], first[3][L];  // first: the first cable with w_kᵀr = 0
  CDPR_NEAREST_LANES {
    r[0][l] = d.tau[0][l] - d.F[0][l], r[1][l] = d.tau[1][l] - d.F[1][l], r[2][l] = d.tau[2][l] - d.F[2][l];
    good[l] = best[l] < std::numeric_limits<double>::infinity() ? 1.0 : 0.0;
    moving[l] = 0.0;
    first[0][l] = first[1][l] = first[2][l] = 0.0;
  }
  for (int k = 0; k < n; ++k)
    CDPR_NEAREST_LANES {
      const double w0 = d.w[k][0][l], w1 = d.w[k][1][l], w2 = d.w[k][2][l];
      const double q = w0 * r[0][l] + w1 * r[1][l] + w2 * r[2][l];  // −∂/∂T_k ½‖r‖²
      const double tol = 1e-12 * scale[l], t = d.T[k][l];   // rounding of sums up to |τ| + Σ T_i
      const bool zero = std::abs(q) <= tol;
      const bool at_hi = t >= hi, at_lo = t <= lo;
      const bool kkt = (at_hi & (q >= -tol)) | (at_lo & (q <= tol)) | (!at_hi & !at_lo & zero);
      // Two cables that can move: T is unique only if they are not parallel.
      const double f0 = first[0][l], f1 = first[1][l], f2 = first[2][l];
      const double c0 = f1 * w2 - f2 * w1, c1 = f2 * w0 - f0 * w2, c2 = f0 * w1 - f1 * w0;
      const double ff = f0 * f0 + f1 * f1 + f2 * f2, ww = w0 * w0 + w1 * w1 + w2 * w2;
      const bool parallel = zero & (moving[l] == 1.0) & (c0 * c0 + c1 * c1 + c2 * c2 <= 1e-12 * ff * ww);
      good[l] = kkt & !parallel ? good[l] : 0.0;
      const bool record = zero & (moving[l] == 0.0);
      first[0][l] = record ? w0 : f0, first[1][l] = record ? w1 : f1, first[2][l] = record ? w2 : f2;
      moving[l] += zero ? 1.0 : 0.0;
    }
  CDPR_NEAREST_LANES {
    const double rr = r[0][l] * r[0][l] + r[1][l] * r[1][l] + r[2][l] * r[2][l];
    const double t2 = d.tau[0][l] * d.tau[0][l] + d.tau[1][l] * d.tau[1][l] + d.tau[2][l] * d.tau[2][l];
    // Within this of Z, τ is feasible to rounding (the general method's rule), and a point inside Z
    // could pass the KKT check's tolerance: leave both to the general method.
    const double floor = std::max(1e-9 * std::max(1.0, std::sqrt(t2)), 1e-10 * scale[l]);
    const bool outside = rr > floor * floor;
    d.ok[l] = (d.run[l] != 0.0) & (good[l] != 0.0) & (moving[l] <= 2.0) & outside ? 1.0 : 0.0;
    d.run[l] = 0.0;
  }
}

#undef CDPR_NEAREST_LANES

}  // namespace cdpr
