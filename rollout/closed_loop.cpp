// The closed loop of model.md §3–§6, written once (see rollout.hpp).
#include "rollout/rollout.hpp"

#include "controller/fuzzy_axis.hpp"
#include "controller/laws.hpp"
#include "plant/dynamics.hpp"
#include "plant/closed_form_four.hpp"
#include "plant/dual_newton.hpp"
#include "plant/nearest_force.hpp"
#include "plant/target_clones.hpp"
#include "rollout/actuation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace cdpr {

namespace {

#define CDPR_LANES _Pragma("omp simd") for (int l = 0; l < L; ++l)

template <int L>
struct alignas(64) LaneState {
  double P[3][L], V[3][L];
  double phi[3][kRules][L];
  double gains[kLawGainSlots][3][L];  // the running law's gains (controller/laws.hpp)
  double adaptation[L];               // Ts·Γ (eq. 26)
  double itae[L], iae[L], ise[L], sumsq[L], mae[L], prev_eps[L];
  double tmin[L], tmax[L], diverged_at[L];
  double live[L];  // 1 while the lane has neither diverged nor stopped
  double bound[L], stopped[L];  // EarlyStop: the lane's bound (+∞: none); 1 once it stopped
  double samples[L], steps[L];  // counts, as doubles so they vectorise
  int infeasible[L];
  int scalar_tension_steps[L];  // steps that needed scalar_command (Metrics::scalar_tension_steps)
  double max_dT[L];               // max |T^a_k − T^a_{k−1}| so far: the tension rate × Ts (÷ Ts at the end)
  double Tprev[kMaxCables][L];    // T^a_{k−1} (ideal: the force), for the rate and the motor lag
  // model.md §8 (effects only): measured position, its previous value, the velocity estimate
  double Pm[3][L], Pm_prev[3][L], Vh[3][L];
  // per-step scratch
  double e[3][L], ed[3][L], tau[3][L], F[3][L], sig[3][L], eps[L];
  double u[4][3][L], T[4][L], solved[L], in_box[L];  // solved: the fast tension method found T
  double Tap[kMaxCables][L];      // the tensions applied over [t_k, t_{k+1}) (ideal: the force)
  double stepinf[L];              // 1 if this step's command was infeasible
  // N ≥ 5: the dual Newton method's lanes (plant/dual_newton.hpp) and each lane's warm start.
  DualNewtonLanes<L> dual;
  double y[3][L], yvalid[L];
  // N ≥ 4: the nearest feasible force's lanes (plant/nearest_force.hpp), for commands outside the set.
  NearestForceLanes<L> nearest;
};

// What every stage reads and none changes: the model's options and the scenario's tables, read once
// per rollout.
struct Loop {
  const RolloutModel& model;
  const Frame& frame;
  const ScenarioTables& tab;
  int n;      // real lanes; lanes n..L−1 repeat lane n − 1
  int K, S;   // control steps, RK4 substeps
  double Ts, h;
  ControllerType type;
  LawConstants law;
  double g, m, limit, lo, hi;
  bool cables, four, disturbed;
  int NT;  // entries of a command: tensions, or the force (ideal)
  // model.md §8: with every effect off none of their stages runs and the loop is §3–§6 exactly.
  bool effects, sensing, noisy, differencing, filtered, lag;
  double alpha, q, beta;
  int d;
  MembershipConstants basis;
  const EarlyStop& stop;
  bool stops;  // some lane has a bound

  Loop(const RolloutModel& model_, const ScenarioTables& tab_, const ControllerModel& c0, int n_, const EarlyStop& stop_)
      : model(model_), frame(model_.frame), tab(tab_), n(n_), K(tab_.steps), S(model_.simulation.substeps),
        Ts(model_.simulation.control_period), h(Ts / S), type(c0.type),
        law{c0.nominal_mass, c0.gain_convention == GainConvention::rate}, g(c0.gravity), m(tab_.mass),
        limit(model_.simulation.divergence_limit), lo(frame.tension_min), hi(frame.tension_max),
        cables(frame.actuation == Actuation::cables), four(cables && frame.cables() == 4),
        disturbed(!tab_.disturbance.empty()), NT(cables ? frame.cables() : 3), effects(model_.effects()),
        sensing(model_.sensing.active()), noisy(!tab_.noise.empty()),
        differencing(model_.sensing.velocity == VelocityEstimate::difference),
        filtered(model_.sensing.velocity_cutoff.has_value()),
        lag(frame.motor.time_constant > 0),
        alpha(filtered ? lowpass_alpha(*model_.sensing.velocity_cutoff, Ts) : 0.0),
        q(model_.sensing.position_resolution), beta(lag ? 1.0 - std::exp(-Ts / frame.motor.time_constant) : 0.0),
        d(model_.simulation.delay_steps), basis(membership_constants(c0.fuzzy)), stop(stop_),
        stops(!stop_.bounds.empty()) {}
};

// F̂ for the three axes of lane l, added to τ; φ updated (fuzzy_axis.hpp).
template <int L, bool Recurrence>
[[gnu::always_inline]] inline void fuzzy_lane(const MembershipConstants& basis, LaneState<L>& s, int l) {
  const double e[3] = {s.e[0][l], s.e[1][l], s.e[2][l]}, ed[3] = {s.ed[0][l], s.ed[1][l], s.ed[2][l]};
  const double sig[3] = {s.sig[0][l], s.sig[1][l], s.sig[2][l]};
  double* const phi[3] = {&s.phi[0][0][l], &s.phi[1][0][l], &s.phi[2][0][l]};
  double f[3];
  fuzzy_axes<L, Recurrence>(basis, e, ed, sig, s.adaptation[l], phi, f);
#pragma GCC unroll 3
  for (int ax = 0; ax < 3; ++ax) s.tau[ax][l] += f[ax];
}

// Padding lanes l ≥ n repeat candidate n − 1 step for step, so its force is theirs: the scalar
// tension method (one lane at a time) runs for the n real lanes only.
template <int R, int L>
inline void copy_to_padding(double (&F)[R][L], int n) {
  if constexpr (L == 1) return;  // no padding in a one-lane rollout
  for (int l = std::max(n, 1); l < L; ++l)
    for (int r = 0; r < R; ++r) F[r][l] = F[r][n - 1];
}

template <int L>
inline void copy_to_padding(double (&x)[L], int n) {
  if constexpr (L == 1) return;
  for (int l = std::max(n, 1); l < L; ++l) x[l] = x[n - 1];
}

template <int L>
[[gnu::always_inline]] inline void load_u(const LaneState<L>& s, int l, double (&u)[4][3]) {
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i)
#pragma GCC unroll 3
    for (int c = 0; c < 3; ++c) u[i][c] = s.u[i][c][l];
}

// u_i = (P − A_i)/‖P − A_i‖ of the four cables in every lane, as cable_geometry computes them.
template <int L>
[[gnu::always_inline]] inline void four_unit_vectors(const Frame& frame, const double (*P)[L], LaneState<L>& s) {
  for (int i = 0; i < 4; ++i) {
    const Vec3& A = frame.anchors[i];
    const double ax0 = A.x(), ay0 = A.y(), az0 = A.z();
    CDPR_LANES {
      const double rx = P[0][l] - ax0, ry = P[1][l] - ay0, rz = P[2][l] - az0;
      const double inv = 1.0 / std::sqrt(rx * rx + ry * ry + rz * rz);
      s.u[i][0][l] = rx * inv, s.u[i][1][l] = ry * inv, s.u[i][2][l] = rz * inv;
    }
  }
}

// F = W T for the four cables of lane l (closed_form_four.hpp), from the tensions T[0..3][l].
template <int L>
[[gnu::always_inline]] inline void four_force(LaneState<L>& s, const double (*T)[L], int l) {
  double u[4][3], t[4], F[3];
  load_u(s, l, u);
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) t[i] = T[i][l];
  four_cable_force(u, t, F);
#pragma GCC unroll 3
  for (int c = 0; c < 3; ++c) s.F[c][l] = F[c];
}

// model.md §3, N = 4: the command tensions of every lane into s.T, s.solved = 1 where the closed form
// found them. Stage 1 on every lane; stage 2 only when some live lane's T0 leaves the box
// (closed_form_four.hpp).
template <int L>
[[gnu::always_inline]] inline void four_command(LaneState<L>& s, double lo, double hi) {
  CDPR_LANES {
    double u[4][3], T0[4];
    load_u(s, l, u);
    s.solved[l] = four_cable_least_norm(u, s.tau[0][l], s.tau[1][l], s.tau[2][l], T0);
#pragma GCC unroll 4
    for (int i = 0; i < 4; ++i) s.T[i][l] = T0[i];
    s.in_box[l] = four_cable_in_box(T0, lo, hi) | (s.live[l] == 0.0) ? 1.0 : 0.0;
  }
  double in_box = 0.0;
  for (int l = 0; l < L; ++l) in_box += s.in_box[l];
  if (in_box != L) {
    CDPR_LANES {
      double u[4][3], T0[4], T[4];
      load_u(s, l, u);
#pragma GCC unroll 4
      for (int i = 0; i < 4; ++i) T0[i] = s.T[i][l];
      const bool ok = four_cable_lambda(u, T0, lo, hi, T);
      // Lanes already in the box keep T0, as four_cable_tensions does, so that no lane's bits
      // depend on whether a neighbour needed stage 2.
      const bool keep = s.in_box[l] != 0.0;
      s.solved[l] = (s.solved[l] != 0.0) & (keep | ok) ? 1.0 : 0.0;
#pragma GCC unroll 4
      for (int i = 0; i < 4; ++i) s.T[i][l] = keep ? T0[i] : T[i];
    }
  }
}

// model.md §3, N ≥ 5: every live lane's command tensions for τ on the geometry at Pc, by the
// lockstep dual Newton method (plant/dual_newton.hpp), warm-started from the lane's previous step
// exactly as tension_distribution() is by its DualStart. s.dual.T, s.dual.F hold the answer where
// s.solved = 1; s.solved = 0 on a live lane: the general method must run (dead lanes: s.solved = 1).
// Padding lanes l ≥ n are not solved: they take lane n − 1's answer and warm start, here and after
// its fallback (the caller's copy_to_padding), so that they repeat it step for step.
template <int L>
[[gnu::always_inline]] inline void dual_command(const Frame& frame, const double (*Pc)[L], LaneState<L>& s,
                                                double lo, double hi, int n) {
  DualNewtonLanes<L>& d = s.dual;
  const int N = frame.cables();
  for (int i = 0; i < N; ++i) {
    const Vec3& A = frame.anchors[i];
    const double ax0 = A.x(), ay0 = A.y(), az0 = A.z();
    CDPR_LANES {  // w_i = −u_i, u_i = (P − A_i)/‖P − A_i‖ as cable_geometry computes them
      const double rx = Pc[0][l] - ax0, ry = Pc[1][l] - ay0, rz = Pc[2][l] - az0;
      const double inv = 1.0 / std::sqrt(rx * rx + ry * ry + rz * rz);
      d.w[i][0][l] = -(rx * inv), d.w[i][1][l] = -(ry * inv), d.w[i][2][l] = -(rz * inv);
    }
  }
  CDPR_LANES {
    for (int c = 0; c < 3; ++c) d.tau[c][l] = s.tau[c][l], d.y[c][l] = s.y[c][l];
    d.warm[l] = s.yvalid[l];
    d.run[l] = l < n ? s.live[l] : 0.0;
  }
  dual_newton_lanes<L>(d, N, lo, hi);
  copy_to_padding(d.T, n), copy_to_padding(d.F, n), copy_to_padding(d.y, n), copy_to_padding(d.ok, n);
  CDPR_LANES {
    for (int c = 0; c < 3; ++c) s.y[c][l] = d.y[c][l];
    s.yvalid[l] = d.ok[l];
    s.solved[l] = (d.ok[l] != 0.0) | (s.live[l] == 0.0) ? 1.0 : 0.0;
  }
}

// model.md §3: the live lanes the fast method left unsolved (τ outside the wrench-feasible set, almost
// always) by the lockstep nearest force (plant/nearest_force.hpp), on the geometry at Pc, as
// tension_distribution() tries it next: where it answers, T^c_k and F = W T, the step infeasible and
// s.solved = 1; the rest stay for the general method. False when no lane needed it.
// Not inlined into the kernel: there its code slowed the feasible steps of the four-cable rollout by
// half (as the dual Newton method's did, see kernel), although they never run it. Its own clones keep
// the kernel's ISA and bits.
template <int L>
[[gnu::noinline]] CDPR_TARGET_CLONES("arch=x86-64-v4", "arch=x86-64-v3", "default") void nearest_lanes(
    const Frame& frame, LaneState<L>& s, double lo, double hi, int n, bool four) {
  NearestForceLanes<L>& f = s.nearest;
  const int N = frame.cables();
  if (four) {  // w_i = −u_i: W's columns as cable_geometry computes them
    for (int i = 0; i < 4; ++i)
      for (int c = 0; c < 3; ++c) CDPR_LANES f.w[i][c][l] = -s.u[i][c][l];
  } else {
    for (int i = 0; i < N; ++i)
      for (int c = 0; c < 3; ++c) CDPR_LANES f.w[i][c][l] = s.dual.w[i][c][l];
  }
  CDPR_LANES {
    for (int c = 0; c < 3; ++c) f.tau[c][l] = s.tau[c][l];
    f.run[l] = l < n && s.live[l] != 0.0 && s.solved[l] == 0.0 ? 1.0 : 0.0;
  }
  nearest_force_lanes<L>(f, N, lo, hi);
  for (int i = 0; i < N; ++i) CDPR_LANES s.Tap[i][l] = f.ok[l] != 0.0 ? f.T[i][l] : s.Tap[i][l];
  CDPR_LANES {
    const bool ok = f.ok[l] != 0.0;
    for (int c = 0; c < 3; ++c) s.F[c][l] = ok ? f.F[c][l] : s.F[c][l];
    s.stepinf[l] = ok ? 1.0 : s.stepinf[l];
    s.solved[l] = ok ? 1.0 : s.solved[l];
  }
}

template <int L>
[[gnu::always_inline]] inline bool nearest_command(const Frame& frame, LaneState<L>& s, double lo, double hi, int n,
                                                   bool four) {
  double unsolved = 0.0;
  for (int l = 0; l < n; ++l) unsolved += s.live[l] != 0.0 && s.solved[l] == 0.0 ? 1.0 : 0.0;
  if (unsolved == 0.0) return false;
  nearest_lanes(frame, s, lo, hi, n, four);
  return true;
}

bool uses_dual_newton(const Frame& frame) { return frame.actuation == Actuation::cables && frame.cables() >= 5; }

// The scalar tension distribution of one lane (plant/tension_distribution.hpp) and its workspace.
struct ScalarTensions {
  CableGeometry geometry;
  TensionDistribution dist;
  DualStart start;  // N ≥ 5: the lane's warm start for its next step, as tension_distribution() recovers it
};

// Lane l's command on the geometry at Pc by tension_distribution(): where neither the fast method nor
// the nearest force's lanes answered (N = 4: no feasible λ and no checked nearest force; N ≥ 5: the
// dual Newton method did not converge and τ is not certified outside the set), and for N = 3. It
// falls back as tension_distribution() does: the automatic method for N ≤ 4 (which tries the closed
// form and a cold nearest force again, failing as the lanes did: time only), the general one for N ≥ 5.
template <int L, bool Dual>
void scalar_command(const Loop& c, const double (*Pc)[L], LaneState<L>& s, int l, ScalarTensions& x) {
  cable_geometry(c.frame, Vec3(Pc[0][l], Pc[1][l], Pc[2][l]), x.geometry);
  x.start.valid = false;
  for (int r = 0; r < 3; ++r) x.start.y[r] = s.y[r][l];
  tension_distribution(x.geometry.structure, Vec3(s.tau[0][l], s.tau[1][l], s.tau[2][l]), c.lo, c.hi, x.dist,
                       Dual ? TensionMethod::general : TensionMethod::automatic, Dual ? &x.start : nullptr);
  if (Dual) {
    for (int r = 0; r < 3; ++r) s.y[r][l] = x.start.y[r];
    s.yvalid[l] = x.start.valid ? 1.0 : 0.0;
  }
}

// ---- The stages of one control step, in the order the kernel runs them.

// Every lane at t = 0 (model.md §3, §5, §8): the initial state, the law's gains, the fuzzy weights'
// initial singletons, empty metrics, T^a_{−1} = T_h.
template <int L>
void start_lanes(const Loop& c, const ControllerModel* ctrl, LaneState<L>& s) {
  const RuleVector phi0 = initial_weights(ctrl[0].fuzzy);
  for (int l = 0; l < L; ++l) {
    const ControllerModel& cl = ctrl[std::min(l, c.n - 1)];  // padding lanes repeat the last candidate
    with_control_law(c.type, [&]<class Law>() {
      for (int slot = 0; slot < Law::slots; ++slot)
        for (int ax = 0; ax < 3; ++ax) s.gains[slot][ax][l] = Law::gain(cl, slot, ax);
    });
    for (int ax = 0; ax < 3; ++ax) {
      s.P[ax][l] = c.model.initial_state.position(ax);
      s.V[ax][l] = c.model.initial_state.velocity(ax);
      for (int r = 0; r < kRules; ++r) s.phi[ax][r][l] = phi0[r];
    }
    s.adaptation[l] = cl.control_period * cl.fuzzy.adaptation_rate;
    s.itae[l] = s.iae[l] = s.ise[l] = s.sumsq[l] = s.mae[l] = s.prev_eps[l] = 0.0;
    s.tmin[l] = std::numeric_limits<double>::infinity();
    s.tmax[l] = -std::numeric_limits<double>::infinity();
    s.diverged_at[l] = 0.0;
    s.live[l] = 1.0;
    s.bound[l] = c.stops ? c.stop.bounds[static_cast<std::size_t>(std::min(l, c.n - 1))]
                         : std::numeric_limits<double>::infinity();
    s.stopped[l] = 0.0;
    s.samples[l] = s.steps[l] = 0.0;
    s.infeasible[l] = s.scalar_tension_steps[l] = 0;
    s.max_dT[l] = 0.0;
    for (int i = 0; i < c.NT; ++i) s.Tprev[i][l] = c.tab.hover[static_cast<std::size_t>(i)];  // T^a_{−1} = T_h
    s.y[0][l] = s.y[1][l] = s.y[2][l] = 0.0;
    s.yvalid[l] = 0.0;  // the first step starts cold, as a new DualStart does
    s.nearest.warm[l] = 0.0, s.nearest.pair[0][l] = 0.0, s.nearest.pair[1][l] = 1.0;
    for (int i = 0; i < kMaxCables; ++i) s.dual.T[i][l] = 0.0;  // (read for lanes that never converge)
    for (int r = 0; r < 3; ++r) s.dual.F[r][l] = 0.0;
  }
}

// EarlyStop: a live lane whose partial metric passed its bound stops (its cost is proven above it).
// It is no longer live, so that the loop ends once no lane is.
template <int L>
inline void stop_lanes(const Loop& c, LaneState<L>& s, double t) {
  const Metric m = c.stop.metric;
  const double(&sum)[L] = m == Metric::iae ? s.iae : m == Metric::ise ? s.ise : s.itae;
  CDPR_LANES {
    const bool stop = (s.live[l] != 0.0) & (sum[l] > s.bound[l]);
    s.stopped[l] = stop ? 1.0 : s.stopped[l];
    s.diverged_at[l] = stop ? t : s.diverged_at[l];
    s.live[l] = stop ? 0.0 : s.live[l];
  }
}

// model.md §6 at t_k on the true state: e = P_d − P, ε_k, divergence, the trapezoid sums. False when
// no lane is live (every lane has diverged or stopped).
template <int L>
[[gnu::always_inline]] inline bool score(const Loop& c, LaneState<L>& s, const double* ref, int k, double t,
                                         double prev_t) {
  // ε_k = ‖P_d − P‖₂ as Eigen's norm() sums it, sqrt((e0² + e1²) + e2²) (the oracle's order).
  for (int ax = 0; ax < 3; ++ax) {
    const double pd = ref[ax];
    CDPR_LANES s.e[ax][l] = pd - s.P[ax][l];
  }
  CDPR_LANES s.eps[l] = std::sqrt(s.e[0][l] * s.e[0][l] + s.e[1][l] * s.e[1][l] + s.e[2][l] * s.e[2][l]);
  // Divergence (model.md §6): a non-finite state (x − x ≠ 0 exactly when x is ±∞ or NaN) or ε > limit.
  const double limit = c.limit;
  CDPR_LANES {
    const bool finite = (s.P[0][l] - s.P[0][l] == 0.0) & (s.P[1][l] - s.P[1][l] == 0.0) &
                        (s.P[2][l] - s.P[2][l] == 0.0) & (s.V[0][l] - s.V[0][l] == 0.0) &
                        (s.V[1][l] - s.V[1][l] == 0.0) & (s.V[2][l] - s.V[2][l] == 0.0);
    const bool bad = !(finite & (s.eps[l] <= limit));
    const bool was = s.live[l] != 0.0;
    s.diverged_at[l] = was & bad ? t : s.diverged_at[l];
    s.live[l] = was & !bad ? 1.0 : 0.0;
  }
  double alive = 0.0;  // a plain reduction after the lane loop, which has none
  for (int l = 0; l < L; ++l) alive += s.live[l];
  if (alive == 0.0) return false;
  // Trapezoid rule; a diverged lane keeps its metrics.
  const double Ts = c.Ts, half = 0.5 * Ts, w_prev = k > 0 ? 1.0 : 0.0;
  CDPR_LANES {
    const bool on = s.live[l] != 0.0;
    const double ep = s.eps[l], pe = s.prev_eps[l];
    const double di = 0.5 * Ts * (prev_t * pe + t * ep), da = half * (pe + ep), ds = half * (pe * pe + ep * ep);
    s.itae[l] = on && w_prev != 0.0 ? s.itae[l] + di : s.itae[l];
    s.iae[l] = on && w_prev != 0.0 ? s.iae[l] + da : s.iae[l];
    s.ise[l] = on && w_prev != 0.0 ? s.ise[l] + ds : s.ise[l];
    s.sumsq[l] = on ? s.sumsq[l] + ep * ep : s.sumsq[l];
    s.mae[l] = on && ep > s.mae[l] ? ep : s.mae[l];
    s.prev_eps[l] = on ? ep : pe;
  }
  CDPR_LANES s.samples[l] += s.live[l];
  if (c.stops) stop_lanes(c, s, t);
  return true;
}

// model.md §8.1–§8.2: what the controller measures, P̃_k and V̂_k; the control error becomes P_d − P̃.
template <int L>
[[gnu::always_inline]] inline void measure(const Loop& c, LaneState<L>& s, const double* ref, int k) {
  const double* noise = c.noisy ? &c.tab.noise[static_cast<std::size_t>(k) * 6] : nullptr;
  const bool noisy = c.noisy, differencing = c.differencing, filtered = c.filtered;
  const double q = c.q, Ts = c.Ts, alpha = c.alpha;
  for (int ax = 0; ax < 3; ++ax) {
    const double np = noisy ? noise[ax] : 0.0, nv = noisy ? noise[3 + ax] : 0.0, pd = ref[ax];
    CDPR_LANES {
      const double pm = quantise(noisy ? s.P[ax][l] + np : s.P[ax][l], q);  // P̃_k = Q(P_k + n_k)
      const double prev = k > 0 ? s.Pm_prev[ax][l] : pm;                   // P̃_{−1} = P̃_0
      const double vm = differencing ? (pm - prev) / Ts : (noisy ? s.V[ax][l] + nv : s.V[ax][l]);
      const double vh = filtered ? first_order_step(k > 0 ? s.Vh[ax][l] : vm, vm, alpha) : vm;
      s.Pm[ax][l] = pm, s.Pm_prev[ax][l] = pm, s.Vh[ax][l] = vh;
      s.e[ax][l] = pd - pm;
    }
  }
}

// model.md §3: the law's τ at t_k on every axis (controller/laws.hpp), then, for an adaptive law,
// the shared compensator (eq. 18, 21, 26), all three axes at once, lane by lane.
template <class Law, int L>
[[gnu::always_inline]] inline void control(const Loop& c, LaneState<L>& s, const double* ref, const double (*Vc)[L]) {
  const LawConstants law = c.law;
  for (int ax = 0; ax < 3; ++ax) {
    const double vd = ref[3 + ax], acc = ref[6 + ax];
    const double grav = ax == 2 ? law.nominal_mass * c.g : 0.0;
    CDPR_LANES {
      s.ed[ax][l] = vd - Vc[ax][l];
      s.tau[ax][l] = Law::template tau<L>(s.gains, ax, l, law, s.e[ax][l], s.ed[ax][l], acc, grav, s.sig[ax][l]);
    }
  }
  if constexpr (Law::adaptive) {
    if (c.basis.recurrence)
      CDPR_LANES fuzzy_lane<L, true>(c.basis, s, l);
    else
      CDPR_LANES fuzzy_lane<L, false>(c.basis, s, l);
  }
}

// model.md §3 (§8.3 with effects): the command T^c_k for τ on the geometry at Pc into s.Tap (ideal
// actuation: τ itself), the step's infeasibility counted. N = 4 by the closed form and N ≥ 5 by the
// dual Newton method across lanes, then, for τ outside the set, the nearest force across lanes; the
// scalar method where none of them answers (and for N = 3).
// Without effects the command is applied as it is, so its force W(P_k) T^c_k goes to s.F here.
template <int L, bool Dual>
[[gnu::always_inline]] inline void command(const Loop& c, LaneState<L>& s, const double (*Pc)[L], ScalarTensions& x) {
  const int n = c.n, NT = c.NT;
  if (!c.cables) {
    for (int ax = 0; ax < 3; ++ax) CDPR_LANES s.Tap[ax][l] = s.tau[ax][l];
    return;
  }
  const bool fast = c.four || Dual;  // a lockstep method runs before the scalar one
  if (c.four) {
    four_command(s, c.lo, c.hi);  // on s.u, the directions at Pc
    const bool effects = c.effects;
    CDPR_LANES {
#pragma GCC unroll 4
      for (int i = 0; i < 4; ++i) s.Tap[i][l] = s.T[i][l];
      if (!effects) four_force(s, s.T, l);
      s.stepinf[l] = 0.0;
      s.solved[l] = (s.solved[l] != 0.0) | (s.live[l] == 0.0) ? 1.0 : 0.0;
    }
  } else if constexpr (Dual) {
    dual_command(c.frame, Pc, s, c.lo, c.hi, n);
    for (int i = 0; i < NT; ++i) CDPR_LANES s.Tap[i][l] = s.dual.T[i][l];
    CDPR_LANES {
      for (int r = 0; r < 3; ++r) s.F[r][l] = s.dual.F[r][l];
      s.stepinf[l] = 0.0;
    }
  }
  const bool nearest = fast && nearest_command(c.frame, s, c.lo, c.hi, n, c.four);
  bool scalar = false;  // whether any lane needed the scalar method
  for (int l = 0; l < n; ++l) {
    if (s.live[l] == 0.0 || (fast && s.solved[l] != 0.0)) continue;
    scalar = true;
    ++s.scalar_tension_steps[l];
    scalar_command<L, Dual>(c, Pc, s, l, x);
    for (int i = 0; i < NT; ++i) s.Tap[i][l] = x.dist.tensions(i);
    for (int r = 0; r < 3; ++r) s.F[r][l] = x.dist.force(r);
    s.stepinf[l] = x.dist.feasible ? 0.0 : 1.0;
  }
  if (!scalar && !nearest) return;  // every lane's fast answer is in the box: padding lanes computed their own
  copy_to_padding(s.Tap, n), copy_to_padding(s.stepinf, n), copy_to_padding(s.F, n);
  if constexpr (Dual) copy_to_padding(s.y, n), copy_to_padding(s.yvalid, n);
  CDPR_LANES s.infeasible[l] += s.live[l] != 0.0 && s.stepinf[l] != 0.0 ? 1 : 0;
}

// model.md §6, §8: the applied tensions' range, their largest change per step (max_tension_rate),
// and T^a_{k−1} for the next step.
template <int L>
[[gnu::always_inline]] inline void record_tensions(const Loop& c, LaneState<L>& s, int k) {
  const bool range = c.cables;  // (ideal actuation: Tap holds forces, not tensions)
  for (int i = 0; i < c.NT; ++i)
    CDPR_LANES {  // one pass: each T^a is read once
      const double T = s.Tap[i][l];
      const bool on = s.live[l] != 0.0, ranged = range & on;
      s.tmin[l] = ranged & (T < s.tmin[l]) ? T : s.tmin[l];
      s.tmax[l] = ranged & (T > s.tmax[l]) ? T : s.tmax[l];
      const double change = std::abs(T - s.Tprev[i][l]);
      const bool use = on & (k > 0) & (change > s.max_dT[l]);
      s.max_dT[l] = use ? change : s.max_dT[l];
      s.Tprev[i][l] = T;
    }
}

// model.md §8.6: with effects the applied tensions act on the true geometry, F_k = W(P_k) T^a_k
// (ideal: F_k = τ^a_k, with or without effects).
template <int L>
[[gnu::always_inline]] inline void apply(const Loop& c, LaneState<L>& s, ScalarTensions& x) {
  if (!c.cables) {
    for (int ax = 0; ax < 3; ++ax) CDPR_LANES s.F[ax][l] = s.Tap[ax][l];
    return;
  }
  if (!c.effects) return;  // command() applied T^c_k = T^a_k on W(P_k)
  if (c.four) {
    four_unit_vectors(c.frame, s.P, s);  // the true u_i
    CDPR_LANES four_force(s, s.Tap, l);
    return;
  }
  for (int l = 0; l < c.n; ++l) {
    if (s.live[l] == 0.0) continue;
    cable_geometry(c.frame, Vec3(s.P[0][l], s.P[1][l], s.P[2][l]), x.geometry);
    double T[kMaxCables], F[3];
    for (int i = 0; i < c.NT; ++i) T[i] = s.Tap[i][l];
    applied_force(x.geometry, T, c.NT, F);
    for (int r = 0; r < 3; ++r) s.F[r][l] = F[r];
  }
  copy_to_padding(s.F, c.n);
}

// model.md §2, §4: F_k held over [t_k, t_{k+1}), S RK4 substeps, D(t) from the tables.
template <int L>
[[gnu::always_inline]] inline void integrate(const Loop& c, LaneState<L>& s, int k) {
  const bool disturbed = c.disturbed;
  const double m = c.m, h = c.h;
  for (int sub = 0; sub < c.S; ++sub) {
    const double* D = disturbed ? &c.tab.disturbance[(static_cast<std::size_t>(k) * c.S + sub) * 9] : nullptr;
    for (int ax = 0; ax < 3; ++ax) {
      const double gz = ax == 2 ? c.g : 0.0;
      const double d0 = D ? D[ax] : 0.0, d_mid = D ? D[3 + ax] : 0.0, d1 = D ? D[6 + ax] : 0.0;
      CDPR_LANES {
        const double f = s.F[ax][l];
        rk4_held_force_step(s.P[ax][l], s.V[ax][l], plant_acceleration(f, disturbed, d0, m, gz),
                            plant_acceleration(f, disturbed, d_mid, m, gz), plant_acceleration(f, disturbed, d1, m, gz),
                            h);
      }
    }
  }
  CDPR_LANES s.steps[l] += s.live[l];
}

template <int L>
void write_metrics(const Loop& c, const LaneState<L>& s, Metrics* out) {
  for (int l = 0; l < c.n; ++l) {
    Metrics& r = out[l];
    r = Metrics{};
    r.itae = s.itae[l], r.iae = s.iae[l], r.ise = s.ise[l], r.mae = s.mae[l];
    r.samples = static_cast<int>(s.samples[l]);
    r.rmse = r.samples > 0 ? std::sqrt(s.sumsq[l] / r.samples) : 0.0;
    r.stopped = s.stopped[l] != 0.0;
    r.diverged = s.live[l] == 0.0 && !r.stopped;
    (r.stopped ? r.stopped_at : r.diverged_at) = s.diverged_at[l];  // (the time it stopped living)
    r.scalar_tension_steps = s.scalar_tension_steps[l];
    r.max_tension_rate = s.max_dT[l] / c.Ts;  // max |ΔT|/Ts = (max |ΔT|)/Ts: division by Ts > 0 is monotone
    if (c.cables && s.steps[l] > 0) {
      r.min_tension = s.tmin[l];
      r.max_tension = s.tmax[l];
      r.infeasible_fraction = static_cast<double>(s.infeasible[l]) / s.steps[l];
    }
  }
}

// What the one-lane rollout records (Sample per k); the batch passes NoObserver, which compiles away.
struct NoObserver {
  static constexpr bool kActive = false;
  void sample(double, const Vec3&, const double*, const double*, int, bool) {}
};

struct SeriesObserver {
  static constexpr bool kActive = true;
  std::vector<Sample>* series;
  // t_k, P_k, P_d(t_k) and the tensions applied over [t_k, t_{k+1}) (none: n = 0).
  void sample(double t, const Vec3& P, const double* Pd, const double* T, int n, bool infeasible) {
    Sample x{t, P, Vec3(Pd[0], Pd[1], Pd[2]), TensionVector(n), infeasible};
    for (int i = 0; i < n; ++i) x.tensions(i) = T[i];
    series->push_back(x);
  }
};

template <int L, class Observer>
[[gnu::always_inline]] inline void observe(const Loop& c, const LaneState<L>& s, Observer& observer, double t,
                                           const double* ref, bool last) {
  if constexpr (Observer::kActive) {  // lane 0 is the only lane, and it is live
    double T[kMaxCables] = {};
    const int nT = c.cables && !last ? c.NT : 0;
    for (int i = 0; i < nT; ++i) T[i] = s.Tap[i][0];
    observer.sample(t, Vec3(s.P[0][0], s.P[1][0], s.P[2][0]), ref, T, nT, c.cables && !last && s.stepinf[0] != 0.0);
  }
}

// One binary, three ISAs chosen at load time: x86-64-v4 (AVX-512), v3 (AVX2), baseline x86-64; all give
// the same bits (no implicit FMA contraction, CMakeLists.txt; the explicit std::fma is exact on each).
// Dual: N ≥ 5 with cables, the instance with the dual Newton method's lanes (plant/dual_newton.hpp);
// the others do not contain it (inlined but never run, it slowed the four-cable loop by a half).
// The law is found once per step among ControlLaws (controller/laws.hpp), outside the lane loops.
template <int L, class Observer, bool Dual>
CDPR_TARGET_CLONES("arch=x86-64-v4", "arch=x86-64-v3", "default") void kernel(
    const RolloutModel& model, const ScenarioTables& tab, const ControllerModel* ctrl, int n, Metrics* out,
    LaneState<L>& s, Observer& observer, const EarlyStop& stop) {
  const Loop c(model, tab, ctrl[0], n, stop);
  std::vector<double> own_delay_line;  // §8.4: d + 1 commands per lane
  double* const line =
      delay_line(c.effects && c.d > 0 ? static_cast<std::size_t>(c.d + 1) * c.NT * L : 0, own_delay_line);
  ScalarTensions scalar;
  start_lanes(c, ctrl, s);
  const double (*const Pc)[L] = c.sensing ? s.Pm : s.P;  // what the controller believes P is
  const double (*const Vc)[L] = c.sensing ? s.Vh : s.V;
  double prev_t = 0.0;
  for (int k = 0; k <= c.K; ++k) {
    const double t = k * c.Ts;
    const double* ref = &tab.reference[static_cast<std::size_t>(k) * 9];
    if (!score(c, s, ref, k, t, prev_t)) break;
    prev_t = t;
    if (k == c.K) {
      observe(c, s, observer, t, ref, true);
      break;
    }
    if (c.sensing) measure(c, s, ref, k);
    // N = 4: the cable directions depend only on P, so they are computed before the control law
    // (their square roots overlap with it).
    if (c.four) four_unit_vectors(c.frame, Pc, s);
    with_control_law(c.type, [&]<class Law>() __attribute__((always_inline)) { control<Law>(c, s, ref, Vc); });
    command<L, Dual>(c, s, Pc, scalar);
    if (c.effects && c.d > 0) delay_lanes(s.Tap, c.NT, c.tab.hover.data(), c.d, k, line);  // rollout/actuation.hpp
    if (c.effects && c.lag) motor_lag_lanes(s.Tap, s.Tprev, c.NT, c.beta);
    apply(c, s, scalar);
    record_tensions(c, s, k);
    observe(c, s, observer, t, ref, false);
    integrate(c, s, k);
  }
  write_metrics(c, s, out);
}

}  // namespace

std::size_t batch_state_bytes() { return sizeof(LaneState<kLanes>); }

// The kernel reads these from lane 0 for every lane; only gains (and Γ) may differ between lanes.
const char* lane_mismatch(const ControllerModel& a, const ControllerModel& b) {
  if (a.type != b.type) return "type";
  if (a.gain_convention != b.gain_convention) return "gain_convention";
  if (a.nominal_mass != b.nominal_mass || a.gravity != b.gravity || a.control_period != b.control_period)
    return "nominal_mass, gravity or control_period";
  const FuzzyOptions &fa = a.fuzzy, &fb = b.fuzzy;
  if (fa.centers != fb.centers || fa.width != fb.width || fa.output_centers != fb.output_centers ||
      fa.input_scale != fb.input_scale)
    return "fuzzy membership functions";
  return nullptr;
}

void rollout_batch(const RolloutModel& model, const ScenarioTables& tables, std::span<const ControllerModel> controllers,
                   std::span<Metrics> out, const EarlyStop& stop) {
  const int n = static_cast<int>(controllers.size());
  if (n == 0) return;
  if (n > kLanes) throw std::invalid_argument("rollout_batch: more than kLanes controllers");
  if (!stop.bounds.empty() && (stop.bounds.size() != controllers.size() || !EarlyStop::qualifies(stop.metric)))
    throw std::invalid_argument("rollout_batch: early stop needs one bound a controller, on itae, iae or ise");
  for (int l = 1; l < n; ++l)
    if (const char* field = lane_mismatch(controllers[0], controllers[l]))
      throw std::invalid_argument(std::string("rollout_batch: lane ") + std::to_string(l) + " differs from lane 0 in " +
                                  field + " (only gains may differ between lanes)");
  const bool dual = uses_dual_newton(model.frame);
  NoObserver none;
  if (n <= kLanes / 2) {  // a half-width kernel for small tails: same operations per lane, half the work
    LaneState<kLanes / 2> state;
    if (dual) kernel<kLanes / 2, NoObserver, true>(model, tables, controllers.data(), n, out.data(), state, none, stop);
    else kernel<kLanes / 2, NoObserver, false>(model, tables, controllers.data(), n, out.data(), state, none, stop);
  } else {
    LaneState<kLanes> state;
    if (dual) kernel<kLanes, NoObserver, true>(model, tables, controllers.data(), n, out.data(), state, none, stop);
    else kernel<kLanes, NoObserver, false>(model, tables, controllers.data(), n, out.data(), state, none, stop);
  }
}

Metrics rollout(const RolloutModel& model, const ScenarioTables& tables, const ControllerModel& controller,
                std::vector<Sample>* series) {
  Metrics m;
  if (!series) {
    rollout_batch(model, tables, std::span(&controller, 1), std::span(&m, 1));
    return m;
  }
  series->reserve(series->size() + static_cast<std::size_t>(tables.steps) + 1);
  LaneState<1> state;
  SeriesObserver observer{series};
  if (uses_dual_newton(model.frame)) kernel<1, SeriesObserver, true>(model, tables, &controller, 1, &m, state, observer, {});
  else kernel<1, SeriesObserver, false>(model, tables, &controller, 1, &m, state, observer, {});
  return m;
}

}  // namespace cdpr
