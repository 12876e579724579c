#pragma once
// model.md §9, Tension distribution: where no tensions in the box give the wrench command τ, the
// nearest wrench — T* = argmin ‖S (W T − τ)‖₂ over [lo, hi]^N, S = diag(1, 1, 1, 1/ℓ, 1/ℓ, 1/ℓ) — for
// L problems in lockstep (structure of arrays, one lane each). Written once: the batched platform
// rollout runs it on its lanes (rollout/platform_rollout.cpp) and wrench_distribution() on one
// (L = 1), so both give the same bits.
//
// BVLS (Stark & Parker: Lawson & Hanson's NNLS with two bounds) on A = S W, b = S τ, through the normal
// equations G = AᵀA, c = Aᵀb. Each iteration solves the free cables' least squares
// G_FF z_F = c_F − G_FB T_B by one LDLᵀ of G with the bound cables' rows and columns replaced by the
// identity (so every lane factors the same N × N shape); where z_F lies in the box, T_F = z_F and the
// bound cable whose gradient g = c − G T most wants to leave its bound is freed (none: KKT holds, the
// lane is done); where it does not, T moves toward z as far as the box allows and the cables that stop
// it are bound. A lane starts from the bound pattern it is given (its previous step's answer, or the
// dual Newton method's clamps) and, the first time a free set's columns are dependent (a pivot ≤ 1e-10
// of its diagonal), once more from every cable at lo; the second time it has failed. A cable freed and
// bound again at once (α = 0: rounding, which would cycle) fails the lane too.
//
// Every answer is then checked, not trusted. With tol = 1e-12 (1 + ‖S τ‖ + N max(|lo|, |hi|)), the
// scale of the gradient's rounding, a lane is ok where
//   - it converged within kNearestWrenchIterations(N) with independent free columns;
//   - KKT holds with room: |g_i| ≤ tol on the free cables, and on every bound cable g_i points out of
//     the box by more than tol. No bound cable can then move, so T* is unique, and so it is also the
//     minimum-norm T that gives W T*, which §9 applies ({T : W T = W T*} in the box is the set of
//     minimisers);
//   - τ is outside the wrench-feasible set by more than rounding: ρ = ‖S (W T* − τ)‖ > 1e-9 max(1, ‖S τ‖)
//     (nearest_wrench()'s infeasible), and the unscaled distance that proves, ρ / max(1, 1/ℓ), is
//     > 1e-10 max(1, ‖τ‖), which the dual Newton method's 1e-12 max(1, ‖τ‖) can never meet: a lane
//     proven outside has no minimum-norm answer to find, so the caller may skip that method there.
// The other lanes (a degenerate facet, τ within rounding of the set) are left to the general method
// (nearest_wrench(), tension_distribution.cpp). No allocation; loops over cables outside, lanes inside.
#include <cmath>

#include "plant/frame.hpp"
#include "plant/target_clones.hpp"

namespace cdpr {

/// The iteration cap: each iteration frees one cable or binds at least one.
constexpr int kNearestWrenchIterations(int n) { return 3 * n + 12; }

template <int L>
struct NearestWrenchLanes {
  double run[L];                // in: 1 = solve this lane; out: 0
  double ok[L];                 // out: 1 = τ is outside and T is checked to be its nearest wrench's tensions
  double T[kMaxCables][L];      // in: a start in the box; out: T* (where ok)
  double bound[kMaxCables][L];  // in: the start's pattern (−1 at lo, 0 free, +1 at hi); out: T*'s
};

#define CDPR_NEAREST_WRENCH_LANES CDPR_IVDEP for (int l = 0; l < L; ++l)

namespace nearest_wrench_detail {

/// The packed lower triangle of a symmetric matrix: entry (i, j), i ≥ j.
constexpr int packed(int i, int j) { return i * (i + 1) / 2 + j; }
inline constexpr int kPacked = kMaxCables * (kMaxCables + 1) / 2;

template <int L>
struct Work {
  double G[kPacked][L];       // AᵀA
  double c[kMaxCables][L];    // Aᵀb
  double Lw[kPacked][L];      // the masked matrix's unit lower factor
  double D[kMaxCables][L];    // and its pivots
  double z[kMaxCables][L];    // the free set's least-squares point (= T on bound cables)
  double g[kMaxCables][L];    // c − G T
  double bnorm[L], tnorm[L];  // ‖S τ‖, ‖τ‖
  double tol[L];              // 1e-12 (1 + ‖S τ‖ + N max(|lo|, |hi|))
  double freed[L];            // the cable the last iteration freed (−1: none)
  double active[L], done[L], restarted[L], pivots[L];
};

// G = AᵀA and c = Aᵀb with A = S W, b = S τ (S: 1/ℓ on the moment rows), each sum over the rows in order.
template <int L>
[[gnu::always_inline]] inline void normal_equations(const double (&w)[kMaxCables][6][L], const double (&tau)[6][L],
                                                    Work<L>& x, int n, double inv_radius) {
  CDPR_NEAREST_WRENCH_LANES {
    double bb = 0.0, tt = 0.0;
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) {
      const double br = r < 3 ? tau[r][l] : tau[r][l] * inv_radius;
      bb += br * br, tt += tau[r][l] * tau[r][l];
    }
    x.bnorm[l] = std::sqrt(bb), x.tnorm[l] = std::sqrt(tt);
  }
  for (int i = 0; i < n; ++i) {
    CDPR_NEAREST_WRENCH_LANES {
      double v = 0.0;
#pragma GCC unroll 6
      for (int r = 0; r < 6; ++r) {
        const double s2 = r < 3 ? 1.0 : inv_radius * inv_radius;
        v += (w[i][r][l] * tau[r][l]) * s2;
      }
      x.c[i][l] = v;
    }
    for (int j = 0; j <= i; ++j)
      CDPR_NEAREST_WRENCH_LANES {
        double v = 0.0;
#pragma GCC unroll 6
        for (int r = 0; r < 6; ++r) {
          const double s2 = r < 3 ? 1.0 : inv_radius * inv_radius;
          v += (w[i][r][l] * w[j][r][l]) * s2;
        }
        x.G[packed(i, j)][l] = v;
      }
  }
}

// z: the free cables' least squares with the bound ones held (z_B = T_B), by LDLᵀ of G masked to the
// identity on the bound cables; pivots[l] = 0 where a free pivot is ≤ 1e-10 of its diagonal.
template <int L>
[[gnu::always_inline]] inline void free_least_squares(NearestWrenchLanes<L>& d, Work<L>& x, int n) {
  CDPR_NEAREST_WRENCH_LANES x.pivots[l] = 1.0;
  double v[L];
  for (int j = 0; j < n; ++j) {
    CDPR_NEAREST_WRENCH_LANES v[l] = d.bound[j][l] == 0.0 ? x.G[packed(j, j)][l] : 1.0;
    for (int k = 0; k < j; ++k)
      CDPR_NEAREST_WRENCH_LANES v[l] -= (x.Lw[packed(j, k)][l] * x.Lw[packed(j, k)][l]) * x.D[k][l];
    CDPR_NEAREST_WRENCH_LANES {
      const double tiny = d.bound[j][l] == 0.0 ? 1e-10 * x.G[packed(j, j)][l] : 0.5;
      x.D[j][l] = v[l];
      x.pivots[l] = v[l] > tiny ? x.pivots[l] : 0.0;
    }
    for (int i = j + 1; i < n; ++i) {
      CDPR_NEAREST_WRENCH_LANES {
        const bool both = (d.bound[i][l] == 0.0) & (d.bound[j][l] == 0.0);
        v[l] = both ? x.G[packed(i, j)][l] : 0.0;
      }
      for (int k = 0; k < j; ++k)
        CDPR_NEAREST_WRENCH_LANES v[l] -= (x.Lw[packed(i, k)][l] * x.Lw[packed(j, k)][l]) * x.D[k][l];
      CDPR_NEAREST_WRENCH_LANES x.Lw[packed(i, j)][l] = v[l] / x.D[j][l];
    }
  }
  for (int i = 0; i < n; ++i) {  // the right-hand side (T on a bound cable), then L y = it
    CDPR_NEAREST_WRENCH_LANES v[l] = x.c[i][l];
    for (int j = 0; j < n; ++j) {
      const int e = j <= i ? packed(i, j) : packed(j, i);
      CDPR_NEAREST_WRENCH_LANES v[l] -= d.bound[j][l] != 0.0 ? x.G[e][l] * d.T[j][l] : 0.0;
    }
    CDPR_NEAREST_WRENCH_LANES v[l] = d.bound[i][l] == 0.0 ? v[l] : d.T[i][l];
    for (int k = 0; k < i; ++k) CDPR_NEAREST_WRENCH_LANES v[l] -= x.Lw[packed(i, k)][l] * x.z[k][l];
    CDPR_NEAREST_WRENCH_LANES x.z[i][l] = v[l];
  }
  for (int i = n - 1; i >= 0; --i) {  // D Lᵀ z = y
    CDPR_NEAREST_WRENCH_LANES v[l] = x.z[i][l] / x.D[i][l];
    for (int k = i + 1; k < n; ++k) CDPR_NEAREST_WRENCH_LANES v[l] -= x.Lw[packed(k, i)][l] * x.z[k][l];
    CDPR_NEAREST_WRENCH_LANES x.z[i][l] = v[l];
  }
}

// g = c − G t for the tensions t (−∇½‖A t − b‖²), each sum over the cables in order.
template <int L>
[[gnu::always_inline]] inline void gradient(const double (&t)[kMaxCables][L], Work<L>& x, int n) {
  for (int i = 0; i < n; ++i) {
    double v[L];
    CDPR_NEAREST_WRENCH_LANES v[l] = 0.0;
    for (int j = 0; j < n; ++j) {
      const int e = j <= i ? packed(i, j) : packed(j, i);
      CDPR_NEAREST_WRENCH_LANES v[l] += x.G[e][l] * t[j][l];
    }
    CDPR_NEAREST_WRENCH_LANES x.g[i][l] = x.c[i][l] - v[l];
  }
}

// One BVLS iteration on the active lanes (see the file's comment).
template <int L>
[[gnu::always_inline]] inline void iterate(NearestWrenchLanes<L>& d, Work<L>& x, int n, double lo, double hi) {
  free_least_squares(d, x, n);
  double inside[L], alpha[L], blocker[L];
  CDPR_NEAREST_WRENCH_LANES inside[l] = 1.0, alpha[l] = 1.0, blocker[l] = -1.0;
  for (int i = 0; i < n; ++i) {
    const double cable = i;
    CDPR_NEAREST_WRENCH_LANES {  // the largest step toward z that stays in the box, and the cable it binds
      const bool fi = d.bound[i][l] == 0.0;
      const double zi = x.z[i][l], ti = d.T[i][l];
      const bool below = fi & (zi < lo), above = fi & (zi > hi);
      inside[l] = below | above ? 0.0 : inside[l];
      const double ratio = below ? (lo - ti) / (zi - ti) : (above ? (hi - ti) / (zi - ti) : 2.0);
      const bool first = ratio < alpha[l];
      alpha[l] = first ? ratio : alpha[l];
      blocker[l] = first ? cable : blocker[l];
    }
  }
  // Where z is in the box, T = z, and the gradient there.
  double t[kMaxCables][L];
  for (int i = 0; i < n; ++i) CDPR_NEAREST_WRENCH_LANES t[i][l] = inside[l] != 0.0 ? x.z[i][l] : d.T[i][l];
  gradient(t, x, n);
  double worst[L], release[L], restart[L], update[L];
  CDPR_NEAREST_WRENCH_LANES worst[l] = x.tol[l], release[l] = -1.0;
  for (int i = 0; i < n; ++i) {
    const double cable = i;
    CDPR_NEAREST_WRENCH_LANES {  // the bound cable whose gradient points furthest into the box
      const double b = d.bound[i][l], gi = x.g[i][l];
      const double pull = b < 0.0 ? gi : (b > 0.0 ? -gi : 0.0);
      const bool more = pull > worst[l];
      worst[l] = more ? pull : worst[l];
      release[l] = more ? cable : release[l];
    }
  }
  CDPR_NEAREST_WRENCH_LANES {
    const bool on = x.active[l] != 0.0, solved = x.pivots[l] != 0.0;
    const bool in = inside[l] != 0.0;
    const bool converged = on & solved & in & (release[l] < 0.0);
    // A dependent free set: once more from every cable at lo; twice, the lane has failed. So has one
    // whose freed cable is bound again at once.
    const bool again = on & !solved & (x.restarted[l] == 0.0);
    const bool cycles = solved & !in & (alpha[l] == 0.0) & (blocker[l] == x.freed[l]);
    restart[l] = again ? 1.0 : 0.0;
    update[l] = on & solved & !cycles ? 1.0 : 0.0;
    x.restarted[l] = again ? 1.0 : x.restarted[l];
    x.done[l] = converged ? 1.0 : x.done[l];
    x.active[l] = on & !converged & !cycles & (solved | again) ? 1.0 : 0.0;
    x.freed[l] = on & solved & in ? release[l] : (on ? -1.0 : x.freed[l]);
  }
  for (int i = 0; i < n; ++i) {
    const double cable = i;
    CDPR_NEAREST_WRENCH_LANES {
      const bool step = update[l] != 0.0;
      const bool in = inside[l] != 0.0, fi = d.bound[i][l] == 0.0;
      // z in the box: T = z, and `release` freed; else T + α (z − T), the cables that reach a bound
      // (the blocker exactly) bound there.
      const double zi = x.z[i][l], ti = d.T[i][l];
      const double moved = ti + alpha[l] * (zi - ti);
      const bool blocks = cable == blocker[l];
      const bool at_lo = fi & ((blocks & (zi < lo)) | (moved <= lo));
      const bool at_hi = fi & !at_lo & ((blocks & (zi > hi)) | (moved >= hi));
      const double stepped = at_lo ? lo : (at_hi ? hi : (fi ? moved : ti));
      const double b_step = at_lo ? -1.0 : (at_hi ? 1.0 : d.bound[i][l]);
      const double t_new = in ? t[i][l] : stepped;
      const double b_new = in ? (cable == release[l] ? 0.0 : d.bound[i][l]) : b_step;
      const bool reset = restart[l] != 0.0;
      d.T[i][l] = reset ? lo : (step ? t_new : ti);
      d.bound[i][l] = reset ? -1.0 : (step ? b_new : d.bound[i][l]);
    }
  }
}

// The check of the file's comment, on the lanes that converged.
template <int L>
[[gnu::always_inline]] inline void check(const double (&w)[kMaxCables][6][L], const double (&tau)[6][L],
                                         NearestWrenchLanes<L>& d, Work<L>& x, int n, double inv_radius) {
  gradient(d.T, x, n);
  double kkt[L], r[6][L];
  CDPR_NEAREST_WRENCH_LANES {
    kkt[l] = 1.0;
#pragma GCC unroll 6
    for (int c = 0; c < 6; ++c) r[c][l] = 0.0;
  }
  for (int i = 0; i < n; ++i)
    CDPR_NEAREST_WRENCH_LANES {
      const double t = d.T[i][l], b = d.bound[i][l], gi = x.g[i][l], tol = x.tol[l];
#pragma GCC unroll 6
      for (int c = 0; c < 6; ++c) r[c][l] += w[i][c][l] * t;
      // Free: g_i = 0 to rounding; at lo: g_i < −tol (T_i would fall); at hi: g_i > tol. (False for NaN.)
      const bool holds = b < 0.0 ? gi < -tol : (b > 0.0 ? gi > tol : (gi <= tol) & (gi >= -tol));
      kkt[l] = holds ? kkt[l] : 0.0;
    }
  const double stretch = inv_radius > 1.0 ? inv_radius : 1.0;  // max(1, 1/ℓ)
  CDPR_NEAREST_WRENCH_LANES {
    double rr = 0.0;
#pragma GCC unroll 6
    for (int c = 0; c < 6; ++c) {
      const double e = c < 3 ? r[c][l] - tau[c][l] : (r[c][l] - tau[c][l]) * inv_radius;
      rr += e * e;
    }
    const double rho = std::sqrt(rr);
    const bool outside = (rho > 1e-9 * (x.bnorm[l] > 1.0 ? x.bnorm[l] : 1.0)) &
                         (rho / stretch > 1e-10 * (x.tnorm[l] > 1.0 ? x.tnorm[l] : 1.0));
    d.ok[l] = (x.done[l] != 0.0) & (kkt[l] != 0.0) & outside ? 1.0 : 0.0;
  }
}

}  // namespace nearest_wrench_detail

/// Solves every lane with d.run[l] = 1 for the columns w_i = [u_i ; (R b_i) × u_i] of W and the command
/// τ, limits [lo, hi], ℓ = radius, from its start (d.T, d.bound); sets d.ok and leaves run[l] = 0 for
/// all. The other lanes' T and bound stay as they are. Allocates nothing.
template <int L>
[[gnu::always_inline]] inline void nearest_wrench_lanes(const double (&w)[kMaxCables][6][L], const double (&tau)[6][L],
                                                        NearestWrenchLanes<L>& d, int n, double lo, double hi,
                                                        double radius) {
  using namespace nearest_wrench_detail;
  Work<L> x;
  const double inv_radius = 1.0 / radius;
  double any = 0.0;
  CDPR_NEAREST_WRENCH_LANES {
    x.active[l] = d.run[l] != 0.0 ? 1.0 : 0.0;
    x.done[l] = x.restarted[l] = 0.0;
    x.freed[l] = -1.0;
    d.ok[l] = 0.0;
  }
  for (int l = 0; l < L; ++l) any += x.active[l];  // a plain reduction after the lane loop, which has none
  if (any == 0.0) return;
  for (int i = 0; i < n; ++i)
    CDPR_NEAREST_WRENCH_LANES {  // the start, made consistent: bound cables at their bound, free ones in the box
      const double b = d.bound[i][l], t = d.T[i][l];
      const double in_box = t >= lo ? (t <= hi ? t : hi) : lo;  // (NaN: lo)
      const double start = b < 0.0 ? lo : (b > 0.0 ? hi : in_box);
      d.T[i][l] = x.active[l] != 0.0 ? start : t;
    }
  normal_equations(w, tau, x, n, inv_radius);
  const double lo_abs = lo < 0.0 ? -lo : lo, hi_abs = hi < 0.0 ? -hi : hi;
  const double box = n * (lo_abs > hi_abs ? lo_abs : hi_abs);
  CDPR_NEAREST_WRENCH_LANES x.tol[l] = 1e-12 * (1.0 + x.bnorm[l] + box);
  for (int iteration = 0; iteration < kNearestWrenchIterations(n); ++iteration) {
    iterate(d, x, n, lo, hi);
    double running = 0.0;
    for (int l = 0; l < L; ++l) running += x.active[l];
    if (running == 0.0) break;
  }
  check(w, tau, d, x, n, inv_radius);
  CDPR_NEAREST_WRENCH_LANES d.ok[l] = d.run[l] != 0.0 ? d.ok[l] : 0.0, d.run[l] = 0.0;
}

#undef CDPR_NEAREST_WRENCH_LANES

}  // namespace cdpr
