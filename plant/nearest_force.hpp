#pragma once
// model.md §3: where no tensions in the box meet τ, the feasible force nearest to τ — F = W T for
// T = argmin ‖W T − τ‖₂ over [lo, hi]^N, the minimum-norm such T — for L problems in lockstep
// (structure of arrays, one lane each). Written once: the batched rollout runs it on its lanes
// (rollout/closed_loop.cpp) and tension_distribution() on one (L = 1), so both give the same bits.
//
// The feasible forces form a zonotope Z = {W T : T ∈ [lo, hi]^N}. Its facets lie in the planes of
// pairs of cables (i, j): with n = w_i × w_j, the facet on the side σ n holds every other cable k at
// the bound that the sign of σ w_kᵀn picks and T_i, T_j anywhere in [lo, hi] (a parallelogram). For τ
// outside Z the nearest point F* lies on a facet whose plane τ is outside of (τ − F* is in the normal
// cone at F*, so it has a positive component along some facet normal there), and for each pair only
// the facet on τ's side of the centre, σ = sign nᵀ(τ − F_c), can be one. So F* is the nearest of
// those facets' nearest points. On a facet that is a two-variable box-constrained least squares:
// where the unconstrained (T_i, T_j) is outside the box the answer lies on an edge whose bound it
// violates, so it is the better of "T_i clamped, then T_j solved and clamped" and the same the other
// way round (both points of Z, and one of them is the answer).
//
// A third cable in the pair's plane (three anchors in a line, as on rectangle-6's long sides) makes
// the facet a hexagon, which the three pairs' parallelograms cover once the third cable is tried at
// both bounds; there T is not unique (a segment T + λν, ν the null vector of the three columns), and
// the minimum-norm T on it is one clamped λ.
//
// Every answer is then checked, not trusted: with r = τ − F, it is the nearest force exactly when the
// KKT conditions of the convex QP hold (w_kᵀr ≥ 0 where T_k = hi, ≤ 0 where T_k = lo, = 0 in between),
// and T is the minimum-norm one when at most two non-parallel cables have w_kᵀr = 0 (only those can
// move: T is unique), or three of rank two (the segment above). A lane that fails the check (more
// cables in one plane, parallel pairs, a tie within rounding) or whose τ is within rounding of Z is
// reported as not solved, for the general method of tension_distribution.cpp. No iteration: a lane
// warm from its previous facet costs one facet and the check; otherwise all N(N − 1)/2 facets.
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
  double facet[kMaxCables][L]; // scratch: the bound each cable takes on the current facet; then ν
  // A warm start: the previous answer's facet (its pair of cables i < j) is tried first, and the
  // other facets only where that answer fails the check. Between control steps τ and W change little,
  // so the answer usually stays on one facet; lanes run = 0 keep theirs.
  double pair[2][L];           // in: the facet to try first (where warm); out: the answer's (where ok)
  double warm[L];              // in: 1 = try `pair` first; out: ok (where run)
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

// The search's per-lane state. (Lane loops hold no inner loop over the three components: GCC would
// not vectorise them.)
template <int L>
struct Search {
  double centre[3][L];    // τ − F_c, F_c = (lo + hi)/2 Σ w_k
  double nv[3][L];        // σ n of the current pair
  double base[3][L];      // the other cables' force on the current facet
  double flip[3][L];      // w_m (other bound − its bound) of the pair's coplanar cable m
  double coplanar[L];     // how many other cables lie in the pair's plane
  double flipped_cable[L];// m
  double best[L];         // the best squared distance so far
  double a[L], b[L], better[L], flipped[L];  // the current facet's point; whether it is the best
  double wi[3][L], wj[3][L], pi[L], pj[L];   // the current pair (per lane: a warm start's differ)
  double bi[L], bj[L];    // the best facet's pair
  double redo[L];         // 1 = search every facet for this lane
};

// The pair's facet facing τ: every other cable at the bound σ w_kᵀn picks, and their force; a cable in
// the pair's plane (|w_kᵀn| ≤ 1e-10 ‖n‖ for unit w) is counted and its flip to the other bound kept.
template <int L>
[[gnu::always_inline]] inline void pair_facet(NearestForceLanes<L>& d, Search<L>& s, int n, double lo, double hi) {
  CDPR_NEAREST_LANES {  // σ n, n = w_i × w_j, on τ's side of the centre
    const double i0 = s.wi[0][l], i1 = s.wi[1][l], i2 = s.wi[2][l];
    const double j0 = s.wj[0][l], j1 = s.wj[1][l], j2 = s.wj[2][l];
    const double n0 = i1 * j2 - i2 * j1, n1 = i2 * j0 - i0 * j2, n2 = i0 * j1 - i1 * j0;
    const double side = n0 * s.centre[0][l] + n1 * s.centre[1][l] + n2 * s.centre[2][l];
    const double sigma = side < 0.0 ? -1.0 : 1.0;
    s.nv[0][l] = sigma * n0, s.nv[1][l] = sigma * n1, s.nv[2][l] = sigma * n2;
    s.base[0][l] = s.base[1][l] = s.base[2][l] = 0.0;
    s.coplanar[l] = 0.0;
  }
  for (int k = 0; k < n; ++k) {
    const double cable = k;
    CDPR_NEAREST_LANES {
      const bool pair = (cable == s.pi[l]) | (cable == s.pj[l]);  // (adds 0 to the base)
      const double w0 = d.w[k][0][l], w1 = d.w[k][1][l], w2 = d.w[k][2][l];
      const double n0 = s.nv[0][l], n1 = s.nv[1][l], n2 = s.nv[2][l];
      const double sk = w0 * n0 + w1 * n1 + w2 * n2;
      const double t = pair ? 0.0 : (sk > 0.0 ? hi : lo);
      d.facet[k][l] = t;
      s.base[0][l] += w0 * t, s.base[1][l] += w1 * t, s.base[2][l] += w2 * t;
      const bool in_plane = !pair & (sk * sk <= 1e-20 * (n0 * n0 + n1 * n1 + n2 * n2));
      const double change = t >= hi ? lo - hi : hi - lo;  // to the other bound
      s.flip[0][l] = in_plane ? w0 * change : s.flip[0][l];
      s.flip[1][l] = in_plane ? w1 * change : s.flip[1][l];
      s.flip[2][l] = in_plane ? w2 * change : s.flip[2][l];
      s.flipped_cable[l] = in_plane ? cable : s.flipped_cable[l];
      s.coplanar[l] += in_plane ? 1.0 : 0.0;
    }
  }
}

// The facet's two-variable box least squares min ‖r0 − w_i a − w_j b‖, r0 = τ − base (− flip where
// `flipped`: the coplanar cable at its other bound): from its unconstrained solution (a0, b0), a
// clamped and b solved for it and clamped, or b clamped and a solved for it; the better of the two
// points, kept where it beats the best so far.
template <int L>
[[gnu::always_inline]] inline void facet_least_squares(const NearestForceLanes<L>& d, Search<L>& s, double lo,
                                                       double hi, bool flipped) {
  CDPR_NEAREST_LANES {
    const double i0 = s.wi[0][l], i1 = s.wi[1][l], i2 = s.wi[2][l];
    const double j0 = s.wj[0][l], j1 = s.wj[1][l], j2 = s.wj[2][l];
    const bool flip = flipped & (s.coplanar[l] == 1.0);
    const double b0x = flip ? s.base[0][l] + s.flip[0][l] : s.base[0][l];
    const double b1x = flip ? s.base[1][l] + s.flip[1][l] : s.base[1][l];
    const double b2x = flip ? s.base[2][l] + s.flip[2][l] : s.base[2][l];
    const double r0 = d.tau[0][l] - b0x, r1 = d.tau[1][l] - b1x, r2 = d.tau[2][l] - b2x;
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
    const bool improves = (flip | !flipped) & (det > 1e-12 * aii * ajj) & (dist < s.best[l]);  // NaN: false
    s.best[l] = improves ? dist : s.best[l];
    s.a[l] = improves ? (first ? a1 : a2) : s.a[l];
    s.b[l] = improves ? (first ? b1 : b2) : s.b[l];
    s.better[l] = improves ? 1.0 : s.better[l];
    s.flipped[l] = improves ? (flipped ? 1.0 : 0.0) : s.flipped[l];
  }
}

// The current pair's facet: its two-variable least squares, and again with the coplanar cable at its
// other bound where some lane has one; the better point kept where it is the best so far and `keep`.
template <int L>
[[gnu::always_inline]] inline void pair_point(NearestForceLanes<L>& d, Search<L>& s, int n, double lo, double hi,
                                              const double (&keep)[L]) {
  pair_facet(d, s, n, lo, hi);
  CDPR_NEAREST_LANES s.better[l] = 0.0;
  facet_least_squares(d, s, lo, hi, false);
  double coplanar = 0.0;  // a plain reduction after the lane loop, which has none
  for (int l = 0; l < L; ++l) coplanar += s.coplanar[l] == 1.0 ? 1.0 : 0.0;
  if (coplanar != 0.0) facet_least_squares(d, s, lo, hi, true);
  CDPR_NEAREST_LANES {
    s.better[l] *= keep[l];
    s.bi[l] = s.better[l] != 0.0 ? s.pi[l] : s.bi[l];
    s.bj[l] = s.better[l] != 0.0 ? s.pj[l] : s.bj[l];
  }
  for (int k = 0; k < n; ++k) {  // the best facet's tensions, where this one is it
    const double cable = k;
    CDPR_NEAREST_LANES {
      const bool is_i = cable == s.pi[l], is_j = cable == s.pj[l];
      const double tl = is_i ? s.a[l] : (is_j ? s.b[l] : d.facet[k][l]);
      const bool flip = (s.flipped[l] != 0.0) & (s.flipped_cable[l] == cable) & !is_i & !is_j;
      const double tk = flip ? (tl >= hi ? lo : hi) : tl;
      d.T[k][l] = s.better[l] != 0.0 ? tk : d.T[k][l];
    }
  }
}

// F = W T, summed in index order; and the scale of its rounding, 1 + ‖τ‖ + Σ T_k.
template <int L>
[[gnu::always_inline]] inline void applied_force(NearestForceLanes<L>& d, int n, double (&scale)[L]) {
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
}

// x·(u × v) on lane l.
template <int L>
[[gnu::always_inline]] inline double cross_dot(const double (&u)[3][L], const double (&v)[3][L], double x0, double x1,
                                               double x2, int l) {
  const double c0 = u[1][l] * v[2][l] - u[2][l] * v[1][l], c1 = u[2][l] * v[0][l] - u[0][l] * v[2][l],
               c2 = u[0][l] * v[1][l] - u[1][l] * v[0][l];
  return x0 * c0 + x1 * c1 + x2 * c2;
}

// τ − F_c, no best point yet, T = lo.
template <int L>
[[gnu::always_inline]] inline void start_search(NearestForceLanes<L>& d, Search<L>& s, int n, double lo, double hi) {
  const double mid = 0.5 * (lo + hi);
  CDPR_NEAREST_LANES {
    s.centre[0][l] = s.centre[1][l] = s.centre[2][l] = 0.0;
    s.flip[0][l] = s.flip[1][l] = s.flip[2][l] = 0.0;
    s.flipped_cable[l] = -1.0;
    s.best[l] = std::numeric_limits<double>::infinity();
    s.bi[l] = s.bj[l] = -1.0;
    s.a[l] = s.b[l] = s.better[l] = s.flipped[l] = 0.0;
    d.F[0][l] = d.F[1][l] = d.F[2][l] = 0.0;
  }
  for (int k = 0; k < n; ++k)
    CDPR_NEAREST_LANES {
      s.centre[0][l] += d.w[k][0][l], s.centre[1][l] += d.w[k][1][l], s.centre[2][l] += d.w[k][2][l];
      d.T[k][l] = lo;  // (kept where no facet is found: the lane then fails its check)
    }
  CDPR_NEAREST_LANES {
    s.centre[0][l] = d.tau[0][l] - mid * s.centre[0][l];
    s.centre[1][l] = d.tau[1][l] - mid * s.centre[1][l];
    s.centre[2][l] = d.tau[2][l] - mid * s.centre[2][l];
  }
}

// The warm lanes' previous facet (pairs differ between lanes: their columns gathered lane by lane).
template <int L>
[[gnu::always_inline]] inline void warm_facet(NearestForceLanes<L>& d, Search<L>& s, int n, double lo, double hi,
                                              const double (&warm)[L]) {
  CDPR_NEAREST_LANES {
    s.pi[l] = warm[l] != 0.0 ? d.pair[0][l] : 0.0, s.pj[l] = warm[l] != 0.0 ? d.pair[1][l] : 1.0;
    s.wi[0][l] = s.wi[1][l] = s.wi[2][l] = s.wj[0][l] = s.wj[1][l] = s.wj[2][l] = 0.0;
  }
  for (int k = 0; k < n; ++k) {  // (selects rather than gathers: they vectorise)
    const double cable = k;
    CDPR_NEAREST_LANES {
      const bool is_i = cable == s.pi[l], is_j = cable == s.pj[l];
      s.wi[0][l] = is_i ? d.w[k][0][l] : s.wi[0][l], s.wi[1][l] = is_i ? d.w[k][1][l] : s.wi[1][l];
      s.wi[2][l] = is_i ? d.w[k][2][l] : s.wi[2][l];
      s.wj[0][l] = is_j ? d.w[k][0][l] : s.wj[0][l], s.wj[1][l] = is_j ? d.w[k][1][l] : s.wj[1][l];
      s.wj[2][l] = is_j ? d.w[k][2][l] : s.wj[2][l];
    }
  }
  pair_point(d, s, n, lo, hi, warm);
}

// Every pair's facet facing τ, the best point of all into d.T, for the lanes with s.redo = 1.
template <int L>
[[gnu::always_inline]] inline void search_facets(NearestForceLanes<L>& d, Search<L>& s, int n, double lo, double hi) {
  CDPR_NEAREST_LANES s.best[l] = s.redo[l] != 0.0 ? std::numeric_limits<double>::infinity() : s.best[l];
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const double ci = i, cj = j;
      CDPR_NEAREST_LANES {
        s.pi[l] = ci, s.pj[l] = cj;
        s.wi[0][l] = d.w[i][0][l], s.wi[1][l] = d.w[i][1][l], s.wi[2][l] = d.w[i][2][l];
        s.wj[0][l] = d.w[j][0][l], s.wj[1][l] = d.w[j][1][l], s.wj[2][l] = d.w[j][2][l];
      }
      pair_point(d, s, n, lo, hi, s.redo);
    }
}

// What the check finds of an answer T, F (r = τ − F).
template <int L>
struct Check {
  double r[3][L], scale[L];
  double good[L];              // 1: KKT holds and T is the minimum-norm one (after the segment's λ)
  double moving[L];            // cables with w_kᵀr = 0
  double m1[3][L], m2[3][L], m3[3][L];  // the first three of them
  double nu[3][L], three[L];   // three movable of rank two: their null vector ν
};

// KKT for the QP; which cables can move (w_kᵀr = 0), the first three's columns kept; whether T is
// unique (two movable: unless parallel) or on a segment (three, all ⟂ r so coplanar: ν_a = r̂·(w_b × w_c)
// cyclically spans their null space when they have rank two).
template <int L>
[[gnu::always_inline]] inline void check_answer(const NearestForceLanes<L>& d, const Search<L>& s, Check<L>& x, int n,
                                                double lo, double hi) {
  CDPR_NEAREST_LANES {
    x.r[0][l] = d.tau[0][l] - d.F[0][l], x.r[1][l] = d.tau[1][l] - d.F[1][l], x.r[2][l] = d.tau[2][l] - d.F[2][l];
    x.good[l] = s.best[l] < std::numeric_limits<double>::infinity() ? 1.0 : 0.0;
    x.moving[l] = 0.0;
    x.m1[0][l] = x.m1[1][l] = x.m1[2][l] = x.m2[0][l] = x.m2[1][l] = x.m2[2][l] = 0.0;
    x.m3[0][l] = x.m3[1][l] = x.m3[2][l] = 0.0;
  }
  for (int k = 0; k < n; ++k)
    CDPR_NEAREST_LANES {
      const double w0 = d.w[k][0][l], w1 = d.w[k][1][l], w2 = d.w[k][2][l];
      const double q = w0 * x.r[0][l] + w1 * x.r[1][l] + w2 * x.r[2][l];  // −∂/∂T_k ½‖r‖²
      const double tol = 1e-12 * x.scale[l], t = d.T[k][l];              // rounding of sums up to |τ| + Σ T_i
      // (0/1 as doubles, not bools: GCC vectorises this loop only so.)
      const double zero = std::abs(q) <= tol ? 1.0 : 0.0;  // cable k can move
      const double kkt = t >= hi ? (q >= -tol ? 1.0 : 0.0) : (t <= lo ? (q <= tol ? 1.0 : 0.0) : zero);
      x.good[l] *= kkt;
      const double c = x.moving[l] + (1.0 - zero) * 8.0;  // its place among the movable ones (≥ 8: not one)
      double(&m1)[3][L] = x.m1, (&m2)[3][L] = x.m2, (&m3)[3][L] = x.m3;
      m1[0][l] = c == 0.0 ? w0 : m1[0][l], m1[1][l] = c == 0.0 ? w1 : m1[1][l], m1[2][l] = c == 0.0 ? w2 : m1[2][l];
      m2[0][l] = c == 1.0 ? w0 : m2[0][l], m2[1][l] = c == 1.0 ? w1 : m2[1][l], m2[2][l] = c == 1.0 ? w2 : m2[2][l];
      m3[0][l] = c == 2.0 ? w0 : m3[0][l], m3[1][l] = c == 2.0 ? w1 : m3[1][l], m3[2][l] = c == 2.0 ? w2 : m3[2][l];
      x.moving[l] += zero;
    }
  double three = 0.0;  // a plain reduction after the lane loop, which has none
  CDPR_NEAREST_LANES {
    const double c0 = x.m1[1][l] * x.m2[2][l] - x.m1[2][l] * x.m2[1][l];
    const double c1 = x.m1[2][l] * x.m2[0][l] - x.m1[0][l] * x.m2[2][l];
    const double c2 = x.m1[0][l] * x.m2[1][l] - x.m1[1][l] * x.m2[0][l];
    const bool parallel = (x.moving[l] == 2.0) & (c0 * c0 + c1 * c1 + c2 * c2 <= 1e-12);
    x.good[l] = (!parallel) & (x.moving[l] <= 3.0) ? x.good[l] : 0.0;
    x.three[l] = x.nu[0][l] = x.nu[1][l] = x.nu[2][l] = 0.0;
  }
  for (int l = 0; l < L; ++l) three += x.moving[l] == 3.0 ? x.good[l] : 0.0;
  if (three == 0.0) return;
  // ν_a = r·(w_b × w_c), cyclically: the scale of r changes neither the segment nor λ.
  CDPR_NEAREST_LANES {
    const double r0 = x.r[0][l], r1 = x.r[1][l], r2 = x.r[2][l];
    x.nu[0][l] = cross_dot(x.m2, x.m3, r0, r1, r2, l), x.nu[1][l] = cross_dot(x.m3, x.m1, r0, r1, r2, l);
    x.nu[2][l] = cross_dot(x.m1, x.m2, r0, r1, r2, l);
    const double nn = x.nu[0][l] * x.nu[0][l] + x.nu[1][l] * x.nu[1][l] + x.nu[2][l] * x.nu[2][l];
    const double rr = r0 * r0 + r1 * r1 + r2 * r2;
    // Three movable cables in one plane (|det| ≤ 1e-10 for unit columns, as pair_facet's in-plane
    // test) put T on a segment; three that are not (only nearly ⟂ r) fix T as it stands.
    const double det = cross_dot(x.m2, x.m3, x.m1[0][l], x.m1[1][l], x.m1[2][l], l);
    const bool three = x.moving[l] == 3.0, coplanar = std::abs(det) <= 1e-10;
    const bool segment = three & coplanar & (nn > 1e-12 * rr);
    x.three[l] = segment & (x.good[l] != 0.0) ? 1.0 : 0.0;  // (a failed lane's T is left alone)
    x.good[l] = (x.moving[l] <= 2.0) | segment | (three & !coplanar) ? x.good[l] : 0.0;
  }
}

// Three movable cables: T + λν over the segment in the box, λ = clamp(−T·ν/ν·ν) the minimum-norm T
// on it; then F = W T again.
template <int L>
[[gnu::always_inline]] inline void least_norm_on_segment(NearestForceLanes<L>& d, Check<L>& x, int n, double lo,
                                                         double hi, const double (&only)[L]) {
  double tn[L], nn[L], lam_lo[L], lam_hi[L], c[L], lambda[L];
  CDPR_NEAREST_LANES {
    tn[l] = nn[l] = c[l] = 0.0;
    lam_lo[l] = -std::numeric_limits<double>::infinity(), lam_hi[l] = std::numeric_limits<double>::infinity();
  }
  for (int k = 0; k < n; ++k)
    CDPR_NEAREST_LANES {  // ν_k, the segment's direction on cable k (0 off the three)
      const double q = d.w[k][0][l] * x.r[0][l] + d.w[k][1][l] * x.r[1][l] + d.w[k][2][l] * x.r[2][l];
      const bool zero = (std::abs(q) <= 1e-12 * x.scale[l]) & (x.three[l] * only[l] != 0.0);  // as in the check
      const double v = !zero ? 0.0 : (c[l] == 0.0 ? x.nu[0][l] : (c[l] == 1.0 ? x.nu[1][l] : x.nu[2][l]));
      c[l] += zero ? 1.0 : 0.0;
      d.facet[k][l] = v;
      const double t = d.T[k][l];
      tn[l] += t * v, nn[l] += v * v;
      const double from_lo = (lo - t) / v, from_hi = (hi - t) / v;  // (±∞ or NaN off the three: unused)
      const double lo_k = v > 0.0 ? from_lo : from_hi, hi_k = v > 0.0 ? from_hi : from_lo;
      const bool on = v != 0.0;
      lam_lo[l] = on & (lo_k > lam_lo[l]) ? lo_k : lam_lo[l];
      lam_hi[l] = on & (hi_k < lam_hi[l]) ? hi_k : lam_hi[l];
    }
  CDPR_NEAREST_LANES {
    const double v = -tn[l] / nn[l];
    lambda[l] = x.three[l] * only[l] != 0.0 ? clamp(v, lam_lo[l], lam_hi[l]) : 0.0;
  }
  for (int k = 0; k < n; ++k)
    CDPR_NEAREST_LANES {
      const double t = clamp(d.T[k][l] + lambda[l] * d.facet[k][l], lo, hi);
      d.T[k][l] = x.three[l] * only[l] != 0.0 ? t : d.T[k][l];
    }
  applied_force(d, n, x.scale);
}

// F, the check, the segment's λ and the verdict for the lanes with only = 1 (the others' T and ok
// stay, and F = W T is recomputed to the same bits).
template <int L>
[[gnu::always_inline]] inline void finish(NearestForceLanes<L>& d, const Search<L>& s, Check<L>& x, int n, double lo,
                                          double hi, const double (&only)[L]) {
  applied_force(d, n, x.scale);
  check_answer(d, s, x, n, lo, hi);
  double three = 0.0;  // a plain reduction after the lane loop, which has none
  for (int l = 0; l < L; ++l) three += x.three[l] * x.good[l] * only[l];
  if (three != 0.0) least_norm_on_segment(d, x, n, lo, hi, only);
  CDPR_NEAREST_LANES {
    const double rr = x.r[0][l] * x.r[0][l] + x.r[1][l] * x.r[1][l] + x.r[2][l] * x.r[2][l];
    const double t2 = d.tau[0][l] * d.tau[0][l] + d.tau[1][l] * d.tau[1][l] + d.tau[2][l] * d.tau[2][l];
    // Within this of Z, τ is feasible to rounding (the general method's rule), and a point inside Z
    // could pass the KKT check's tolerance: leave both to the general method.
    const double floor = std::max(1e-9 * std::max(1.0, std::sqrt(t2)), 1e-10 * x.scale[l]);
    const bool outside = rr > floor * floor;
    const double ok = (d.run[l] != 0.0) & (x.good[l] != 0.0) & outside ? 1.0 : 0.0;
    d.ok[l] = only[l] != 0.0 ? ok : d.ok[l];
  }
}

}  // namespace nearest_force_detail

/// Solves every lane with run[l] = 1 (n cables, limits [lo, hi]); leaves run[l] = 0 for all.
/// Allocates nothing.
template <int L>
[[gnu::always_inline]] inline void nearest_force_lanes(NearestForceLanes<L>& d, int n, double lo, double hi) {
  using namespace nearest_force_detail;
  Search<L> s;
  Check<L> x;
  start_search(d, s, n, lo, hi);
  double warm[L], warm_lanes = 0.0;
  CDPR_NEAREST_LANES {
    warm[l] = (d.run[l] != 0.0) & (d.warm[l] != 0.0) ? 1.0 : 0.0;
    d.ok[l] = 0.0;
  }
  for (int l = 0; l < L; ++l) warm_lanes += warm[l];
  if (warm_lanes != 0.0) {
    warm_facet(d, s, n, lo, hi, warm);
    finish(d, s, x, n, lo, hi, warm);
  }
  double redo = 0.0;
  CDPR_NEAREST_LANES s.redo[l] = (d.run[l] != 0.0) & (d.ok[l] == 0.0) ? 1.0 : 0.0;
  for (int l = 0; l < L; ++l) redo += s.redo[l];
  if (redo != 0.0) {
    search_facets(d, s, n, lo, hi);
    finish(d, s, x, n, lo, hi, s.redo);
  }
  CDPR_NEAREST_LANES {
    const bool run = d.run[l] != 0.0, ok = d.ok[l] != 0.0;
    d.pair[0][l] = run & ok ? s.bi[l] : d.pair[0][l];
    d.pair[1][l] = run & ok ? s.bj[l] : d.pair[1][l];
    d.warm[l] = run ? d.ok[l] : d.warm[l];
    d.run[l] = 0.0;
  }
}

#undef CDPR_NEAREST_LANES

}  // namespace cdpr
