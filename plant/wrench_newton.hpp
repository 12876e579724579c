#pragma once
// model.md §9: a platform's tensions for the 6-D wrench command τ — the minimum 2-norm T with W T = τ,
// T_min ≤ T ≤ T_max — by Newton's method on the dual, for L problems in lockstep (structure of arrays,
// one lane each). Written once: the batched platform rollout runs it on its lanes
// (rollout/platform_rollout.cpp) and wrench_distribution() on one (L = 1), so both give the same bits.
//
// As plant/dual_newton.hpp for three rows: T(y) = clamp(Wᵀy, lo, hi) for the y ∈ R⁶ with W T(y) = τ;
// a Newton step on the free set F (J = Σ_{i∈F} w_i w_iᵀ). Six rows need two more things:
//   - a ridge 1e-9 tr(W Wᵀ) on J: fewer than six free cables are common on a fully constrained frame
//     with cables on the floor, and make J singular;
//   - an exact line search on the concave dual ψ(y) = yᵀτ − Σ (s_i t_i − ½ t_i²), s = Wᵀy, which
//     keeps the ridged step an ascent, so the method still ends at the box QP's answer (g = 0).
// A lane starts from its previous step's y where it has one; where that does not converge it starts
// again from the unconstrained y0 = (W Wᵀ)⁻¹ τ, so the start never decides feasibility. A lane that
// still does not converge in kWrenchNewtonIterations steps (τ outside the wrench-feasible set: ψ is
// unbounded) is reported as failed, for the caller's nearest-wrench method (tension_distribution.cpp).
#include <cmath>

#include "plant/frame.hpp"
#include "plant/target_clones.hpp"

namespace cdpr {

inline constexpr int kWrenchNewtonIterations = 30;
inline constexpr int kWrenchLineSearchSteps = 30;

template <int L>
struct WrenchNewtonLanes {
  double w[kMaxCables][6][L];  // in: the columns w_i = [u_i ; (R b_i) × u_i] of W (§9, Cables)
  double tau[6][L];            // in: τ
  double y[6][L];              // in: the start (where warm[l] = 1); out: the dual solution
  double warm[L];              // in: 1 = start from y, 0 = from y0; out: 0 where the cold retry ran
  double run[L];               // in: 1 = solve this lane; out: 0
  double ok[L];                // out: 1 = converged (T holds the answer), 0 = failed
  double T[kMaxCables][L];     // out: T = clamp(Wᵀy)
  double s[kMaxCables][L];     // scratch: Wᵀy
};

/// The packed lower triangle of a symmetric 6 × 6 matrix: entry (i, j), i ≥ j, at i(i+1)/2 + j.
constexpr int packed6(int i, int j) { return i * (i + 1) / 2 + j; }

/// x = A⁻¹ b for symmetric A (packed lower triangle) by LDLᵀ without pivoting; false when a pivot is not
/// > tiny (A is positive semi-definite here: a small pivot means a singular J).
[[gnu::always_inline]] inline bool solve_symmetric6(const double (&a)[21], const double (&b)[6], double tiny,
                                                     double (&x)[6]) {
  double Lw[21], d[6], z[6];
  bool ok = true;
#pragma GCC unroll 6
  for (int j = 0; j < 6; ++j) {
    double dj = a[packed6(j, j)];
#pragma GCC unroll 6
    for (int k = 0; k < j; ++k) dj -= Lw[packed6(j, k)] * Lw[packed6(j, k)] * d[k];
    d[j] = dj;
    ok &= dj > tiny;
#pragma GCC unroll 6
    for (int i = j + 1; i < 6; ++i) {
      double v = a[packed6(i, j)];
#pragma GCC unroll 6
      for (int k = 0; k < j; ++k) v -= Lw[packed6(i, k)] * Lw[packed6(j, k)] * d[k];
      Lw[packed6(i, j)] = v / dj;
    }
  }
#pragma GCC unroll 6
  for (int i = 0; i < 6; ++i) {  // L z = b
    double v = b[i];
#pragma GCC unroll 6
    for (int k = 0; k < i; ++k) v -= Lw[packed6(i, k)] * z[k];
    z[i] = v;
  }
#pragma GCC unroll 6
  for (int i = 5; i >= 0; --i) {  // D Lᵀ x = z
    double v = z[i] / d[i];
#pragma GCC unroll 6
    for (int k = i + 1; k < 6; ++k) v -= Lw[packed6(k, i)] * x[k];
    x[i] = v;
  }
  return ok;
}

#define CDPR_WRENCH_LANES CDPR_IVDEP for (int l = 0; l < L; ++l)

namespace wrench_newton_detail {

// s = Wᵀy and t = clamp(s) for the y in `y`.
template <int L>
[[gnu::always_inline]] inline void primal(const WrenchNewtonLanes<L>& d, int n, double lo, double hi,
                                          const double (&y)[6][L], double (&s)[kMaxCables][L],
                                          double (&t)[kMaxCables][L]) {
  for (int i = 0; i < n; ++i)
    CDPR_WRENCH_LANES {
      double v = d.w[i][0][l] * y[0][l];
#pragma GCC unroll 5
      for (int r = 1; r < 6; ++r) v += d.w[i][r][l] * y[r][l];
      const double c = v < lo ? lo : (v > hi ? hi : v);
      s[i][l] = v, t[i][l] = c;
    }
}

// Σ_i f_i w_i w_iᵀ, packed: f_i = 1 for every cable (W Wᵀ), or, FreeOnly, for the cables strictly
// inside the box at s = Wᵀy (J). (1 · x is x: both are one formula.)
template <int L, bool FreeOnly>
[[gnu::always_inline]] inline void gram(const WrenchNewtonLanes<L>& d, int n, double lo, double hi, double (&m)[21][L]) {
  CDPR_WRENCH_LANES {
#pragma GCC unroll 21
    for (int e = 0; e < 21; ++e) m[e][l] = 0.0;
  }
  for (int i = 0; i < n; ++i)
    CDPR_WRENCH_LANES {
      double f = 1.0;
      if constexpr (FreeOnly) f = (d.s[i][l] > lo) & (d.s[i][l] < hi) ? 1.0 : 0.0;
#pragma GCC unroll 6
      for (int r = 0; r < 6; ++r)
#pragma GCC unroll 6
        for (int c = 0; c <= r; ++c) m[packed6(r, c)][l] += f * (d.w[i][r][l] * d.w[i][c][l]);
    }
}

// y0 = (W Wᵀ)⁻¹ τ on the running lanes that start cold (warm[l] = 0); such a lane fails where W has
// rank < 6.
template <int L>
[[gnu::always_inline]] inline void cold_start(WrenchNewtonLanes<L>& d, int n, double lo, double hi, const double (&tr)[L],
                                              double (&m)[21][L]) {
  double cold = 0.0;
  for (int l = 0; l < L; ++l) cold += d.run[l] != 0.0 && d.warm[l] == 0.0 ? 1.0 : 0.0;
  if (cold == 0.0) return;
  gram<L, false>(d, n, lo, hi, m);
  double rejected[L];
  CDPR_WRENCH_LANES {
    double a[21], b[6], y0[6];
#pragma GCC unroll 21
    for (int e = 0; e < 21; ++e) a[e] = m[e][l];
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) b[r] = d.tau[r][l];
    const bool ok = solve_symmetric6(a, b, 1e-12 * tr[l], y0);
    const bool cold_lane = (d.run[l] != 0.0) & (d.warm[l] == 0.0);
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) d.y[r][l] = cold_lane ? y0[r] : d.y[r][l];
    d.run[l] = (d.run[l] != 0.0) & (ok | !cold_lane) ? 1.0 : 0.0;  // W of rank < 6: no cold start
    rejected[l] = cold_lane & !ok ? 1.0 : 0.0;
  }
  for (int i = 0; i < n; ++i)  // a rejected lane's s = T = lo: a defined answer for the caller to start from
    CDPR_WRENCH_LANES {
      const bool r = rejected[l] != 0.0;
      d.s[i][l] = r ? lo : d.s[i][l];
      d.T[i][l] = r ? lo : d.T[i][l];
    }
}

// g = τ − W T(y) = ∇ψ on every lane; a running lane with ‖g‖ ≤ tol is done (ok = 1, run = 0). True when
// no lane runs any more.
template <int L>
[[gnu::always_inline]] inline bool converged(WrenchNewtonLanes<L>& d, int n, const double (&tol)[L], double (&g)[6][L]) {
  CDPR_WRENCH_LANES {
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) g[r][l] = 0.0;
  }
  for (int i = 0; i < n; ++i)
    CDPR_WRENCH_LANES {
#pragma GCC unroll 6
      for (int r = 0; r < 6; ++r) g[r][l] += d.w[i][r][l] * d.T[i][l];
    }
  CDPR_WRENCH_LANES {
    double q = 0.0;
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) {
      g[r][l] = d.tau[r][l] - g[r][l];
      q += g[r][l] * g[r][l];
    }
    const bool run = d.run[l] != 0.0;
    const bool done = run & (std::sqrt(q) <= tol[l]);
    d.ok[l] = done ? 1.0 : d.ok[l];
    d.run[l] = run & !done ? 1.0 : 0.0;
  }
  double unsolved = 0.0;
  for (int l = 0; l < L; ++l) unsolved += d.run[l];  // a plain reduction after the lane loop, which has none
  return unsolved == 0.0;
}

// The ridged Newton step on the free set at y, (J + 1e-9 tr I) Δ = g, and gᵀΔ; a lane whose J is
// singular fails.
template <int L>
[[gnu::always_inline]] inline void newton_step(WrenchNewtonLanes<L>& d, int n, double lo, double hi,
                                               const double (&tr)[L], const double (&g)[6][L], double (&m)[21][L],
                                               double (&step)[6][L], double (&gs)[L]) {
  gram<L, true>(d, n, lo, hi, m);
  CDPR_WRENCH_LANES {
    double a[21], b[6], x[6];
#pragma GCC unroll 21
    for (int e = 0; e < 21; ++e) a[e] = m[e][l];
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) a[packed6(r, r)] += 1e-9 * tr[l], b[r] = g[r][l];
    const bool solved = solve_symmetric6(a, b, 1e-12 * tr[l], x);
    double dot = 0.0;
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) step[r][l] = x[r], dot += g[r][l] * x[r];
    gs[l] = dot;
    d.run[l] = (d.run[l] != 0.0) & solved ? 1.0 : 0.0;  // a singular J: this lane has failed
  }
}

// The exact line search: along Δ, φ(α) = ψ(y + αΔ) is concave and piecewise quadratic, with
// φ'(α) = Δᵀτ − Σ_i δ_i clamp(s_i + α δ_i), δ = WᵀΔ, piecewise linear and non-increasing. α = 1
// where φ'(1) ≥ 0 (the full step stops short of the maximum); else the root of φ' in (0, 1), by
// Newton's method on φ' kept inside a bracket [a, b] with φ'(a) > 0 > φ'(b) (bisection where a step
// leaves it). On its last linear piece Newton lands on the root. A ridged step on a face of fewer
// than six free cables is long in J's null space; a backtracking search halves it ten times
// there (IPAnema), this one costs a few clamps per trial. A lane with gᵀΔ ≤ 0 (no ascent), or whose
// bracket never leaves 0, fails.
template <int L>
[[gnu::always_inline]] inline void line_search(WrenchNewtonLanes<L>& d, int n, double lo, double hi,
                                               const double (&step)[6][L], const double (&gs)[L],
                                               double (&alpha)[L]) {
  double delta[kMaxCables][L];  // δ = WᵀΔ
  for (int i = 0; i < n; ++i)
    CDPR_WRENCH_LANES {
      double v = d.w[i][0][l] * step[0][l];
#pragma GCC unroll 5
      for (int r = 1; r < 6; ++r) v += d.w[i][r][l] * step[r][l];
      delta[i][l] = v;
    }
  double dtau[L], a[L], b[L], searching[L], scale[L];
  CDPR_WRENCH_LANES {
    double v = step[0][l] * d.tau[0][l];
#pragma GCC unroll 5
    for (int r = 1; r < 6; ++r) v += step[r][l] * d.tau[r][l];
    dtau[l] = v;
    a[l] = 0.0, b[l] = 1.0, alpha[l] = 1.0;
    searching[l] = d.run[l] != 0.0 && gs[l] > 0.0 ? 1.0 : 0.0;  // gᵀΔ = φ'(0): an ascent direction
    d.run[l] = searching[l];
  }
  for (int trial = 0; trial < kWrenchLineSearchSteps; ++trial) {
    double slope[L], curve[L];  // φ'(α) and Σ_{lo < s_i + α δ_i < hi} δ_i², at each lane's α
    CDPR_WRENCH_LANES slope[l] = dtau[l], curve[l] = 0.0, scale[l] = std::abs(dtau[l]);
    for (int i = 0; i < n; ++i)
      CDPR_WRENCH_LANES {
        const double di = delta[i][l], v = d.s[i][l] + alpha[l] * di;
        const double c = v < lo ? lo : (v > hi ? hi : v);
        const bool free = (v > lo) & (v < hi);
        slope[l] -= di * c;
        scale[l] += std::abs(di * c);
        curve[l] += free ? di * di : 0.0;
      }
    double waiting = 0.0;
    CDPR_WRENCH_LANES {
      const bool on = searching[l] != 0.0;
      const double p = slope[l], al = alpha[l];
      const bool first = trial == 0;
      const bool done = on & ((first & (p >= 0.0)) | (std::abs(p) <= 1e-12 * scale[l]));
      a[l] = on & !done & (p > 0.0) ? al : a[l];
      b[l] = on & !done & (p < 0.0) ? al : b[l];
      const double newton = curve[l] > 0.0 ? al + p / curve[l] : -1.0;
      const bool inside = (newton > a[l]) & (newton < b[l]);
      const double next = inside ? newton : 0.5 * (a[l] + b[l]);
      alpha[l] = on & !done ? next : al;
      searching[l] = on & !done ? 1.0 : 0.0;
    }
    for (int l = 0; l < L; ++l) waiting += searching[l];  // a plain reduction after the lane loop
    if (waiting == 0.0) break;
  }
  CDPR_WRENCH_LANES {  // out of trials: the bracket's left end, still an ascent (a > 0) or a failure
    const bool cut = searching[l] != 0.0;
    alpha[l] = cut ? a[l] : alpha[l];
    d.run[l] = (d.run[l] != 0.0) & !(cut & (a[l] == 0.0)) ? 1.0 : 0.0;
  }
}

// y ← y + α Δ on the running lanes, with s = Wᵀy and T = clamp(s) there; the other lanes keep theirs.
template <int L>
[[gnu::always_inline]] inline void move(WrenchNewtonLanes<L>& d, int n, double lo, double hi, const double (&step)[6][L],
                                        const double (&alpha)[L]) {
  double y2[6][L], t2[kMaxCables][L], s2[kMaxCables][L];
  CDPR_WRENCH_LANES {
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) y2[r][l] = d.y[r][l] + alpha[l] * step[r][l];
  }
  primal(d, n, lo, hi, y2, s2, t2);
  CDPR_WRENCH_LANES {
    const bool take = d.run[l] != 0.0;
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) d.y[r][l] = take ? y2[r][l] : d.y[r][l];
  }
  for (int i = 0; i < n; ++i)
    CDPR_WRENCH_LANES {
      const bool take = d.run[l] != 0.0;
      d.s[i][l] = take ? s2[i][l] : d.s[i][l];
      d.T[i][l] = take ? t2[i][l] : d.T[i][l];
    }
}

// One pass over the lanes with run[l] = 1, each from its warm y or from y0.
template <int L>
[[gnu::always_inline]] inline void pass(WrenchNewtonLanes<L>& d, int n, double lo, double hi) {
  double tr[L], tol[L];  // tr(W Wᵀ) = Σ ‖w_i‖², the scale of J's pivots; 1e-12 max(1, ‖τ‖) on ‖g‖
  CDPR_WRENCH_LANES {
    tr[l] = 0.0;
    double q = d.tau[0][l] * d.tau[0][l];
#pragma GCC unroll 5
    for (int r = 1; r < 6; ++r) q += d.tau[r][l] * d.tau[r][l];
    const double nt = std::sqrt(q);
    tol[l] = 1e-12 * (nt > 1.0 ? nt : 1.0);
  }
  for (int i = 0; i < n; ++i)
    CDPR_WRENCH_LANES {
#pragma GCC unroll 6
      for (int r = 0; r < 6; ++r) tr[l] += d.w[i][r][l] * d.w[i][r][l];
    }
  double m[21][L], g[6][L], step[6][L], gs[L], alpha[L];
  cold_start(d, n, lo, hi, tr, m);
  CDPR_WRENCH_LANES d.ok[l] = 0.0;
  {  // s and T at the start; lanes that are not solved keep their answer
    double t2[kMaxCables][L], s2[kMaxCables][L];
    primal(d, n, lo, hi, d.y, s2, t2);
    for (int i = 0; i < n; ++i)
      CDPR_WRENCH_LANES {
        const bool run = d.run[l] != 0.0;
        d.s[i][l] = run ? s2[i][l] : d.s[i][l];
        d.T[i][l] = run ? t2[i][l] : d.T[i][l];
      }
  }
  for (int iteration = 0;; ++iteration) {
    if (converged(d, n, tol, g)) return;  // (checked once more after the last step)
    if (iteration == kWrenchNewtonIterations) break;
    newton_step(d, n, lo, hi, tr, g, m, step, gs);
    line_search(d, n, lo, hi, step, gs, alpha);
    move(d, n, lo, hi, step, alpha);
  }
  CDPR_WRENCH_LANES d.run[l] = 0.0;  // not converged: failed (ok stays 0)
}

}  // namespace wrench_newton_detail

/// Solves every lane with run[l] = 1 (n cables, limits [lo, hi]): from its warm y where warm[l] = 1
/// and, where that does not converge, once more from y0. Leaves run[l] = 0 for all. Allocates nothing.
template <int L>
[[gnu::always_inline]] inline void wrench_newton_lanes(WrenchNewtonLanes<L>& d, int n, double lo, double hi) {
  double asked[L] = {};
  CDPR_WRENCH_LANES asked[l] = d.run[l];
  wrench_newton_detail::pass(d, n, lo, hi);
  double again = 0.0;
  CDPR_WRENCH_LANES {
    const bool retry = (asked[l] != 0.0) & (d.ok[l] == 0.0) & (d.warm[l] != 0.0);
    d.run[l] = retry ? 1.0 : 0.0;
    d.warm[l] = retry ? 0.0 : d.warm[l];
  }
  for (int l = 0; l < L; ++l) again += d.run[l];
  if (again == 0.0) return;
  double had[L];  // lanes that converged warm keep their answer through the cold pass
  CDPR_WRENCH_LANES had[l] = d.ok[l];
  wrench_newton_detail::pass(d, n, lo, hi);
  CDPR_WRENCH_LANES d.ok[l] = had[l] != 0.0 ? 1.0 : d.ok[l];
}

#undef CDPR_WRENCH_LANES

}  // namespace cdpr
