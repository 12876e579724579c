// The closed loop of model.md §3–§6, written once (see rollout.hpp).
#include "rollout/rollout.hpp"

#include "controller/fuzzy_axis.hpp"
#include "plant/dynamics.hpp"
#include "plant/closed_form_four.hpp"
#include "plant/dual_newton.hpp"
#include "plant/target_clones.hpp"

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
  double v[3][L], w[3][L], gain[L];  // gain = Ts·Γ
  double lambda[3][L], reach[3][L], eta[3][L], layer[L];
  double kp[3][L], kd[3][L];
  double itae[L], iae[L], ise[L], sumsq[L], mae[L], prev_eps[L];
  double tmin[L], tmax[L], diverged_at[L];
  double live[L];  // 1 while the lane has not diverged
  double samples[L], steps[L];  // counts, as doubles so they vectorise
  int infeasible[L];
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
};

// F̂ for the three axes of lane l, added to τ; φ updated (fuzzy_axis.hpp).
template <int L, bool Recurrence>
[[gnu::always_inline]] inline void fuzzy_lane(const MembershipConstants& basis, LaneState<L>& s, int l) {
  const double e[3] = {s.e[0][l], s.e[1][l], s.e[2][l]}, ed[3] = {s.ed[0][l], s.ed[1][l], s.ed[2][l]};
  const double sig[3] = {s.sig[0][l], s.sig[1][l], s.sig[2][l]};
  double* const phi[3] = {&s.phi[0][0][l], &s.phi[1][0][l], &s.phi[2][0][l]};
  double f[3];
  fuzzy_axes<L, Recurrence>(basis, e, ed, sig, s.gain[l], phi, f);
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
[[gnu::always_inline]] inline void four_force(LaneState<L>& s, const double (*T)[L], int l, double (&t)[4]) {
  double u[4][3], F[3];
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
[[gnu::always_inline]] inline void general_command(const Frame& frame, const double (*Pc)[L], LaneState<L>& s,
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

bool uses_dual_newton(const Frame& frame) { return frame.actuation == Actuation::cables && frame.cables() >= 5; }

// The delay lines the threads keep (one per thread, shared by every kernel instantiation).
constexpr std::size_t kKeptDelayDoubles = 32768;  // 256 KB: d = 255 on 16 cables × 8 lanes
thread_local std::vector<double> t_delay_line;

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

// One binary, three ISAs chosen at load time: x86-64-v4 (AVX-512), v3 (AVX2), baseline x86-64; all give
// the same bits (no implicit FMA contraction, CMakeLists.txt; the explicit std::fma is exact on each).
// Dual: N ≥ 5 with cables, the instance with the dual Newton method's lanes (plant/dual_newton.hpp);
// the others do not contain it (inlined but never run, it slowed the four-cable loop by a half).
template <int L, class Observer, bool Dual>
CDPR_TARGET_CLONES("arch=x86-64-v4", "arch=x86-64-v3", "default") void kernel(
    const RolloutModel& model, const ScenarioTables& tab, const ControllerModel* ctrl, int n, Metrics* out,
    LaneState<L>& s, Observer& observer) {
  const Frame& frame = model.frame;
  const SimulationOptions& sim = model.simulation;
  const ControllerModel& c0 = ctrl[0];
  const FuzzyOptions& fz = c0.fuzzy;
  const int K = tab.steps, S = sim.substeps;
  const double Ts = sim.control_period, h = Ts / S;
  const bool cables = frame.actuation == Actuation::cables;
  const bool four = cables && frame.cables() == 4;
  // Where the fast method finds no answer: N = 4 and 3, the automatic method (closed form, then
  // nearest force); N ≥ 5, the general method, as tension_distribution() falls back to it.
  const TensionMethod fallback = Dual ? TensionMethod::general : TensionMethod::automatic;
  const double mhat = c0.nominal_mass, g = c0.gravity, m = tab.mass, limit = sim.divergence_limit;
  const double lo = frame.tension_min, hi = frame.tension_max;
  const ControllerType type = c0.type;
  const bool fuzzy = c0.adaptive();
  const bool rate = c0.gain_convention == GainConvention::rate;
  const bool disturbed = !tab.disturbance.empty();
  // model.md §8: with every effect off none of this runs and the loop is §3–§6 exactly.
  const bool effects = model.effects();
  const SensingOptions& sense = model.sensing;
  const bool sensing = sense.active(), noisy = !tab.noise.empty();
  const bool differencing = sense.velocity == VelocityEstimate::difference;
  const bool filtered = sense.velocity_cutoff.has_value();
  const double alpha = filtered ? lowpass_alpha(*sense.velocity_cutoff, Ts) : 0.0;
  const double q = sense.position_resolution;
  const int d = sim.delay_steps;
  const bool lag = frame.motor.time_constant > 0;
  const double beta = lag ? 1.0 - std::exp(-Ts / frame.motor.time_constant) : 0.0;
  const int NT = cables ? frame.cables() : 3;  // entries of a command: tensions, or the force (ideal)
  // The delay line: d + 1 commands per lane. Up to kKeptDelayDoubles it is the thread's own buffer,
  // grown once and kept (no allocation after the first rollout); a longer one (long delays on many
  // cables) is this call's, so no thread keeps megabytes after it.
  const std::size_t delay_doubles = effects && d > 0 ? static_cast<std::size_t>(d + 1) * NT * L : 0;
  std::vector<double> long_delay_line;
  double* delay_line = nullptr;
  if (delay_doubles > kKeptDelayDoubles) {
    long_delay_line.resize(delay_doubles);
    delay_line = long_delay_line.data();
  } else if (delay_doubles > 0) {
    if (t_delay_line.size() < delay_doubles) t_delay_line.resize(kKeptDelayDoubles);
    delay_line = t_delay_line.data();
  }

  const RuleVector phi0 = initial_weights(fz);
  const MembershipConstants basis = membership_constants(fz);
  for (int l = 0; l < L; ++l) {
    const ControllerModel& c = ctrl[std::min(l, n - 1)];  // padding lanes repeat the last candidate
    for (int ax = 0; ax < 3; ++ax) {
      s.P[ax][l] = model.initial_state.position(ax);
      s.V[ax][l] = model.initial_state.velocity(ax);
      s.v[ax][l] = c.v(ax), s.w[ax][l] = c.w(ax);
      s.lambda[ax][l] = c.sliding.lambda(ax), s.reach[ax][l] = c.sliding.reaching_gain(ax);
      s.eta[ax][l] = c.sliding.switching_gain(ax);
      s.kp[ax][l] = c.pd.kp(ax), s.kd[ax][l] = c.pd.kd(ax);
      for (int r = 0; r < kRules; ++r) s.phi[ax][r][l] = phi0[r];
    }
    s.gain[l] = c.control_period * c.fuzzy.adaptation_rate;
    s.layer[l] = c.sliding.boundary_layer;  // Φ itself, divided as the scalar path does: 1/(1/Φ) need not be Φ
    s.itae[l] = s.iae[l] = s.ise[l] = s.sumsq[l] = s.mae[l] = s.prev_eps[l] = 0.0;
    s.tmin[l] = std::numeric_limits<double>::infinity();
    s.tmax[l] = -std::numeric_limits<double>::infinity();
    s.diverged_at[l] = 0.0;
    s.live[l] = 1.0;
    s.samples[l] = s.steps[l] = 0.0;
    s.infeasible[l] = 0;
    s.max_dT[l] = 0.0;
    for (int i = 0; i < NT; ++i) s.Tprev[i][l] = tab.hover[static_cast<std::size_t>(i)];  // T^a_{−1} = T_h
    s.y[0][l] = s.y[1][l] = s.y[2][l] = 0.0;
    s.yvalid[l] = 0.0;  // the first step starts cold, as a new DualStart does
    for (int i = 0; i < kMaxCables; ++i) s.dual.T[i][l] = 0.0;  // (read for lanes that never converge)
    for (int c = 0; c < 3; ++c) s.dual.F[c][l] = 0.0;
  }
  CableGeometry geometry;
  TensionDistribution dist;
  // The scalar tension distribution for lane l (N = 3; N = 4 where the closed form found no feasible
  // λ; N ≥ 5 where the dual Newton method did not converge).
  DualStart start;  // N ≥ 5: a fallback lane's warm start for its next step, as tension_distribution() recovers it
  auto fallback_tensions = [&](const double (*Pc)[L], int l) {
    cable_geometry(frame, Vec3(Pc[0][l], Pc[1][l], Pc[2][l]), geometry);
    start.valid = false;
    for (int c = 0; c < 3; ++c) start.y[c] = s.y[c][l];
    tension_distribution(geometry.structure, Vec3(s.tau[0][l], s.tau[1][l], s.tau[2][l]), lo, hi, dist, fallback,
                         Dual ? &start : nullptr);
    if (Dual) {
      for (int c = 0; c < 3; ++c) s.y[c][l] = start.y[c];
      s.yvalid[l] = start.valid ? 1.0 : 0.0;
    }
  };
  auto scalar_tensions = [&](int l) {
    fallback_tensions(s.P, l);
    for (int ax = 0; ax < 3; ++ax) s.F[ax][l] = dist.force(ax);
    for (int i = 0; i < dist.tensions.size(); ++i) s.Tap[i][l] = dist.tensions(i);
    s.tmin[l] = std::min(s.tmin[l], dist.tensions.minCoeff());
    s.tmax[l] = std::max(s.tmax[l], dist.tensions.maxCoeff());
    s.infeasible[l] += dist.feasible ? 0 : 1;
    s.stepinf[l] = dist.feasible ? 0.0 : 1.0;
  };
  // model.md §8.3–§8.6, every lane: the command on the measured geometry, d periods of delay, the
  // motor lag, and the applied tensions on the true geometry. T^a goes to s.Tap, the force to s.F.
  auto actuate_with_effects = [&](int k, const double (*Pc)[L]) {
    // §8.3: the command T^c_k (ideal: τ^c_k) into s.Tap for now; its infeasibility is the step's.
    if (!cables) {
      for (int ax = 0; ax < 3; ++ax) CDPR_LANES s.Tap[ax][l] = s.tau[ax][l];
    } else {
      if (four) {
        four_command(s, lo, hi);
        CDPR_LANES {
#pragma GCC unroll 4
          for (int i = 0; i < 4; ++i) s.Tap[i][l] = s.T[i][l];
          s.stepinf[l] = 0.0;
          s.solved[l] = (s.solved[l] != 0.0) | (s.live[l] == 0.0) ? 1.0 : 0.0;
        }
      } else if constexpr (Dual) {
        general_command(frame, Pc, s, lo, hi, n);  // W(P̃_k)
        for (int i = 0; i < NT; ++i) CDPR_LANES s.Tap[i][l] = s.dual.T[i][l];
        CDPR_LANES s.stepinf[l] = 0.0;
      }
      for (int l = 0; l < n; ++l) {
        if (s.live[l] == 0.0 || ((four || Dual) && s.solved[l] != 0.0)) continue;
        fallback_tensions(Pc, l);  // W(P̃_k)
        for (int i = 0; i < NT; ++i) s.Tap[i][l] = dist.tensions(i);
        s.stepinf[l] = dist.feasible ? 0.0 : 1.0;
      }
      copy_to_padding(s.Tap, n), copy_to_padding(s.stepinf, n);
      if constexpr (Dual) copy_to_padding(s.y, n), copy_to_padding(s.yvalid, n);
      CDPR_LANES s.infeasible[l] += s.live[l] != 0.0 && s.stepinf[l] != 0.0 ? 1 : 0;
    }
    // §8.4: the command that reaches the motors is T^c_{k−d}; before the first, the hover command.
    if (d > 0) {
      double* slot = &delay_line[static_cast<std::size_t>(k % (d + 1)) * NT * L];
      const double* due = &delay_line[static_cast<std::size_t>((k + 1) % (d + 1)) * NT * L];  // = (k − d) mod (d + 1)
      for (int i = 0; i < NT; ++i) {
        const double hover = tab.hover[static_cast<std::size_t>(i)];
        CDPR_LANES {
          slot[i * L + l] = s.Tap[i][l];
          s.Tap[i][l] = k >= d ? due[i * L + l] : hover;
        }
      }
    }
    // §8.5: T^a_k = T^a_{k−1} + β (T^c_{k−d} − T^a_{k−1}).
    if (lag)
      for (int i = 0; i < NT; ++i) CDPR_LANES s.Tap[i][l] = first_order_step(s.Tprev[i][l], s.Tap[i][l], beta);
    // §8.6: F_k = W(P_k) T^a_k on the true geometry (ideal: τ^a_k); tension range over T^a.
    if (!cables) {
      for (int ax = 0; ax < 3; ++ax) CDPR_LANES s.F[ax][l] = s.Tap[ax][l];
      return;
    }
    for (int i = 0; i < NT; ++i)
      CDPR_LANES {
        const bool on = s.live[l] != 0.0;
        s.tmin[l] = on & (s.Tap[i][l] < s.tmin[l]) ? s.Tap[i][l] : s.tmin[l];
        s.tmax[l] = on & (s.Tap[i][l] > s.tmax[l]) ? s.Tap[i][l] : s.tmax[l];
      }
    if (four) {
      four_unit_vectors(frame, s.P, s);  // the true u_i
      CDPR_LANES {
        double T[4];
        four_force(s, s.Tap, l, T);
      }
    } else {
      for (int l = 0; l < n; ++l) {
        if (s.live[l] == 0.0) continue;
        cable_geometry(frame, Vec3(s.P[0][l], s.P[1][l], s.P[2][l]), geometry);
        double T[kMaxCables], F[3];
        for (int i = 0; i < NT; ++i) T[i] = s.Tap[i][l];
        applied_force(geometry, T, NT, F);
        for (int c = 0; c < 3; ++c) s.F[c][l] = F[c];
      }
      copy_to_padding(s.F, n);
    }
  };
  double prev_t = 0.0;

  for (int k = 0; k <= K; ++k) {
    const double t = k * Ts;
    const double* ref = &tab.reference[static_cast<std::size_t>(k) * 9];
    // ε_k = ‖P_d − P‖₂ as Eigen's norm() sums it, sqrt((e0² + e1²) + e2²) (the oracle's order).
    for (int ax = 0; ax < 3; ++ax) {
      const double pd = ref[ax];
      CDPR_LANES s.e[ax][l] = pd - s.P[ax][l];
    }
    CDPR_LANES s.eps[l] = std::sqrt(s.e[0][l] * s.e[0][l] + s.e[1][l] * s.e[1][l] + s.e[2][l] * s.e[2][l]);
    // Divergence (model.md §6): a non-finite state (x − x ≠ 0 exactly when x is ±∞ or NaN) or ε > limit.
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
    if (alive == 0.0) break;
    // model.md §6, trapezoid rule; a diverged lane keeps its metrics.
    const double half = 0.5 * Ts, w_prev = k > 0 ? 1.0 : 0.0;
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
    prev_t = t;
    if (k == K) {
      if constexpr (Observer::kActive) observer.sample(t, Vec3(s.P[0][0], s.P[1][0], s.P[2][0]), ref, nullptr, 0, false);
      break;
    }

    // model.md §8.1–§8.2: what the controller measures; the control error becomes P_d − P̃.
    if (sensing) {
      const double* noise = noisy ? &tab.noise[static_cast<std::size_t>(k) * 6] : nullptr;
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
    const double (*const Pc)[L] = sensing ? s.Pm : s.P;  // what the controller believes P is
    const double (*const Vc)[L] = sensing ? s.Vh : s.V;

    // model.md §3, N = 4: the cable directions depend only on P, so they are computed before the
    // control law (their square roots overlap with it).
    if (four) four_unit_vectors(frame, Pc, s);

    // model.md §3: the control law at t_k (controller/controller.hpp).
    for (int ax = 0; ax < 3; ++ax) {
      const double vd = ref[3 + ax], acc = ref[6 + ax];
      const double grav = ax == 2 ? mhat * g : 0.0;
      if (type == ControllerType::pd) {
        CDPR_LANES {
          s.ed[ax][l] = vd - Vc[ax][l];
          s.tau[ax][l] = pd_law(s.kp[ax][l], s.kd[ax][l], s.e[ax][l], s.ed[ax][l], grav);
        }
      } else if (type == ControllerType::afsmc) {
        CDPR_LANES {
          s.ed[ax][l] = vd - Vc[ax][l];
          s.tau[ax][l] = sliding_mode_law(s.lambda[ax][l], s.reach[ax][l], s.eta[ax][l], s.layer[l], mhat, s.e[ax][l],
                                          s.ed[ax][l], acc, grav, s.sig[ax][l]);
        }
      } else {
        CDPR_LANES {
          s.ed[ax][l] = vd - Vc[ax][l];
          s.tau[ax][l] =
              synergetic_law(s.v[ax][l], s.w[ax][l], rate, mhat, s.e[ax][l], s.ed[ax][l], acc, grav, s.sig[ax][l]);
        }
      }
    }
    // eq. 18, 21, 26: the shared compensator, all three axes at once, lane by lane.
    if (fuzzy) {
      if (basis.recurrence)
        CDPR_LANES fuzzy_lane<L, true>(basis, s, l);
      else
        CDPR_LANES fuzzy_lane<L, false>(basis, s, l);
    }

    // model.md §3: tension distribution; N = 4 closed form across lanes, the scalar method elsewhere.
    if (!effects && !cables) {
      for (int ax = 0; ax < 3; ++ax) CDPR_LANES s.F[ax][l] = s.Tap[ax][l] = s.tau[ax][l];
    } else if (!effects && four) {
      four_command(s, lo, hi);
      CDPR_LANES {
        double T[4];
        four_force(s, s.T, l, T);
#pragma GCC unroll 4
        for (int i = 0; i < 4; ++i) s.Tap[i][l] = T[i];  // (the general method overwrites where it runs)
        s.stepinf[l] = 0.0;
        // (Ternaries, not std::min: references into T would keep it out of registers.)
        const double min01 = T[1] < T[0] ? T[1] : T[0], min23 = T[3] < T[2] ? T[3] : T[2];
        const double max01 = T[0] < T[1] ? T[1] : T[0], max23 = T[2] < T[3] ? T[3] : T[2];
        const double tmn = min23 < min01 ? min23 : min01, tmx = max01 < max23 ? max23 : max01;
        const bool use = (s.live[l] != 0.0) & (s.solved[l] != 0.0);
        s.tmin[l] = use & (tmn < s.tmin[l]) ? tmn : s.tmin[l];
        s.tmax[l] = use & (tmx > s.tmax[l]) ? tmx : s.tmax[l];
        s.solved[l] = use | (s.live[l] == 0.0) ? 1.0 : 0.0;  // from here on: 0 = needs the general method
      }
      double fallback = 0.0;
      for (int l = 0; l < L; ++l) fallback += 1.0 - s.solved[l];
      // Outside the wrench-feasible set (or degenerate): the general method of tension_distribution().
      for (int l = 0; fallback != 0.0 && l < n; ++l)
        if (s.solved[l] == 0.0) scalar_tensions(l);
      if (fallback != 0.0) copy_to_padding(s.F, n), copy_to_padding(s.Tap, n);
    } else if (Dual && !effects) {
      if constexpr (Dual) general_command(frame, s.P, s, lo, hi, n);
      for (int i = 0; i < NT; ++i)
        CDPR_LANES {
          const double T = s.dual.T[i][l];
          s.Tap[i][l] = T;
          const bool use = (s.live[l] != 0.0) & (s.yvalid[l] != 0.0);
          s.tmin[l] = use & (T < s.tmin[l]) ? T : s.tmin[l];
          s.tmax[l] = use & (T > s.tmax[l]) ? T : s.tmax[l];
        }
      CDPR_LANES {
        for (int c = 0; c < 3; ++c) s.F[c][l] = s.dual.F[c][l];
        s.stepinf[l] = 0.0;
      }
      double fallback_lanes = 0.0;
      for (int l = 0; l < L; ++l) fallback_lanes += 1.0 - s.solved[l];
      for (int l = 0; fallback_lanes != 0.0 && l < n; ++l)
        if (s.solved[l] == 0.0) scalar_tensions(l);
      if (fallback_lanes != 0.0)
        copy_to_padding(s.F, n), copy_to_padding(s.Tap, n), copy_to_padding(s.y, n), copy_to_padding(s.yvalid, n);
    } else if (!effects) {
      for (int l = 0; l < n; ++l)
        if (s.live[l] != 0.0) scalar_tensions(l);
      copy_to_padding(s.F, n), copy_to_padding(s.Tap, n);
    } else {
      actuate_with_effects(k, Pc);
    }
    // The applied tensions' largest change per step (§8: max_tension_rate), and T^a_{k−1} for the next.
    for (int i = 0; i < NT; ++i)
      CDPR_LANES {
        const double change = std::abs(s.Tap[i][l] - s.Tprev[i][l]);
        const bool use = (s.live[l] != 0.0) & (k > 0) & (change > s.max_dT[l]);
        s.max_dT[l] = use ? change : s.max_dT[l];
        s.Tprev[i][l] = s.Tap[i][l];
      }

    if constexpr (Observer::kActive) {  // lane 0 is the only lane, and it is live
      double T[kMaxCables] = {};
      const int nT = cables ? NT : 0;
      for (int i = 0; i < nT; ++i) T[i] = s.Tap[i][0];
      observer.sample(t, Vec3(s.P[0][0], s.P[1][0], s.P[2][0]), ref, T, nT, cables && s.stepinf[0] != 0.0);
    }

    // model.md §2, §4: F_k held over [t_k, t_{k+1}), S RK4 substeps, D(t) from the tables.
    for (int sub = 0; sub < S; ++sub) {
      const double* D = disturbed ? &tab.disturbance[(static_cast<std::size_t>(k) * S + sub) * 9] : nullptr;
      for (int ax = 0; ax < 3; ++ax) {
        const double gz = ax == 2 ? g : 0.0;
        const double d0 = D ? D[ax] : 0.0, d_mid = D ? D[3 + ax] : 0.0, d1 = D ? D[6 + ax] : 0.0;
        CDPR_LANES {
          const double f = s.F[ax][l];
          rk4_held_force_step(s.P[ax][l], s.V[ax][l], plant_acceleration(f, disturbed, d0, m, gz),
                              plant_acceleration(f, disturbed, d_mid, m, gz),
                              plant_acceleration(f, disturbed, d1, m, gz), h);
        }
      }
    }
    CDPR_LANES s.steps[l] += s.live[l];
  }

  for (int l = 0; l < n; ++l) {
    Metrics& r = out[l];
    r = Metrics{};
    r.itae = s.itae[l], r.iae = s.iae[l], r.ise = s.ise[l], r.mae = s.mae[l];
    r.samples = static_cast<int>(s.samples[l]);
    r.rmse = r.samples > 0 ? std::sqrt(s.sumsq[l] / r.samples) : 0.0;
    r.diverged = s.live[l] == 0.0;
    r.diverged_at = s.diverged_at[l];
    r.max_tension_rate = s.max_dT[l] / Ts;  // max |ΔT|/Ts = (max |ΔT|)/Ts: division by Ts > 0 is monotone
    if (cables && s.steps[l] > 0) {
      r.min_tension = s.tmin[l];
      r.max_tension = s.tmax[l];
      r.infeasible_fraction = static_cast<double>(s.infeasible[l]) / s.steps[l];
    }
  }
}

}  // namespace

std::size_t batch_state_bytes() { return sizeof(LaneState<kLanes>); }

namespace {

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

}  // namespace

void rollout_batch(const RolloutModel& model, const ScenarioTables& tables, std::span<const ControllerModel> controllers,
                   std::span<Metrics> out) {
  const int n = static_cast<int>(controllers.size());
  if (n == 0) return;
  if (n > kLanes) throw std::invalid_argument("rollout_batch: more than kLanes controllers");
  for (int l = 1; l < n; ++l)
    if (const char* field = lane_mismatch(controllers[0], controllers[l]))
      throw std::invalid_argument(std::string("rollout_batch: lane ") + std::to_string(l) + " differs from lane 0 in " +
                                  field + " (only gains may differ between lanes)");
  const bool dual = uses_dual_newton(model.frame);
  NoObserver none;
  if (n <= kLanes / 2) {  // a half-width kernel for small tails: same operations per lane, half the work
    LaneState<kLanes / 2> state;
    if (dual) kernel<kLanes / 2, NoObserver, true>(model, tables, controllers.data(), n, out.data(), state, none);
    else kernel<kLanes / 2, NoObserver, false>(model, tables, controllers.data(), n, out.data(), state, none);
  } else {
    LaneState<kLanes> state;
    if (dual) kernel<kLanes, NoObserver, true>(model, tables, controllers.data(), n, out.data(), state, none);
    else kernel<kLanes, NoObserver, false>(model, tables, controllers.data(), n, out.data(), state, none);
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
  if (uses_dual_newton(model.frame)) kernel<1, SeriesObserver, true>(model, tables, &controller, 1, &m, state, observer);
  else kernel<1, SeriesObserver, false>(model, tables, &controller, 1, &m, state, observer);
  return m;
}

}  // namespace cdpr
