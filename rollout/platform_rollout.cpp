// model.md §9's closed loop on lanes (see platform_rollout.hpp).
#include "rollout/platform_rollout.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "controller/fuzzy_axis.hpp"
#include "plant/nearest_wrench.hpp"
#include "plant/target_clones.hpp"
#include "plant/tension_distribution.hpp"
#include "plant/wrench_newton.hpp"
#include "rollout/actuation.hpp"

namespace cdpr {

PlatformGains PlatformGains::repeated(const ControllerModel& c) {
  PlatformGains g;
  with_control_law(c.type, [&]<class Law>() {
    for (int slot = 0; slot < Law::slots; ++slot)
      for (int a = 0; a < 6; ++a) g.slots[slot][a] = Law::gain(c, slot, a % 3);
  });
  return g;
}

std::optional<FieldError> PlatformModel::validate() const {
  if (auto e = frame.validate()) return e->within("plant");
  if (frame.cables() < 6)
    return FieldError{"plant.platform", "a platform on at least 6 cables (model.md §9: rank W = 6)",
                      {static_cast<double>(frame.cables())}, {}};
  if (auto e = platform.validate(frame.cables())) return e->within("plant.platform");
  if (auto e = simulation.validate()) return e->within("simulation");
  if (auto e = sensing.validate(simulation.control_period)) return e->within("sensing");
  const Quat& q0 = initial_state.orientation;
  if (!q0.allFinite() || !(q0.norm() > 0))
    return FieldError{"initial_state.orientation", "a non-zero quaternion [w, x, y, z]", {q0(0), q0(1), q0(2), q0(3)}, {}};
  const Quat& r0 = orientation.orientation;
  if (!r0.allFinite() || !(r0.norm() > 0))
    return FieldError{"trajectory.orientation", "a non-zero quaternion [w, x, y, z]", {r0(0), r0(1), r0(2), r0(3)}, {}};
  if (!orientation.axis.allFinite() || !(orientation.axis.norm() > 0))
    return FieldError{"trajectory.rotation.axis", "a non-zero axis", {orientation.axis(0), orientation.axis(1), orientation.axis(2)}, {}};
  // §9: rank W = 6 and a feasible hover (m̂ g e_z, no moment) at the initial pose.
  WrenchMatrix W;
  wrench_matrix(frame, platform, initial_state.position, rotation_matrix(q0 / norm4(q0)), W);
  Vec6 hover = Vec6::Zero();
  hover(2) = frame.mass * frame.gravity;
  WrenchDistribution d;
  wrench_distribution(W, hover, frame.tension_min, frame.tension_max, platform.radius(), d);
  if (Eigen::FullPivLU<WrenchMatrix>(W).rank() < 6 || !d.feasible)
    return FieldError{"plant.platform", "rank W = 6 and a feasible hover at the initial pose (model.md §9)", {},
                      "no tensions in the limits hold the platform there"};
  return std::nullopt;
}

namespace {

#define CDPR_LANES CDPR_IVDEP for (int l = 0; l < L; ++l)  // (plant/target_clones.hpp)

// Every lane's state: §9's 13-vector, the fuzzy weights on six axes, the gains, the metrics' running
// sums, and the per-step scratch of the stages. Structure of arrays, as the point mass's LaneState.
template <int L>
struct alignas(64) PlatformLanes {
  double P[3][L], q[4][L], V[3][L], w[3][L];  // P, q (unit), Ṗ, ω (world)
  double phi[6][kRules][L];
  double gains[2][kLawGainSlots][3][L];  // translation, rotation, each in the law's three-axis layout
  double adaptation[L];                  // Ts·Γ (eq. 26)
  double itae[L], iae[L], ise[L], sumsq[L], mae[L], prev_eps[L];
  double itae_o[L], iae_o[L], sumsq_o[L], mae_o[L], prev_theta[L];
  double tmin[L], tmax[L], max_dT[L], diverged_at[L];
  double live[L], samples[L], steps[L], infeasible[L];  // counts as doubles, so they vectorise
  double bound[L], stopped[L];  // EarlyStop: the lane's bound (+∞: none); 1 once it stopped
  double T[kMaxCables][L];  // T^a_k, held over [t_k, t_{k+1}); until record_tensions, T^a_{k−1}
  double Tnew[kMaxCables][L];
  // per-step scratch
  double e[6][L], ed[6][L], tau[6][L], sig[6][L], eps[L], theta[L], stepinf[L];
  double R[3][3][L];  // R(q̃_k), the controller's
  // model.md §8.1–§8.2 with §9's sensing: P̃_k, q̃_k, their previous values, V̂_k (Ṗ then ω)
  double Pm[3][L], qm[4][L], qm_prev[4][L], Vh[6][L];  // (Pm holds P̃_{k−1} until measure writes P̃_k)
  double yvalid[L];   // the dual Newton method's warm start (in dual.y) is valid
  WrenchNewtonLanes<L> dual;
  double nwarm[L];    // the last command was proven outside the set: its answer (in nearest) starts the next
  NearestWrenchLanes<L> nearest;
  double scalar[L];   // steps left to the general nearest_wrench() (Metrics::scalar_tension_steps)
  // RK4: the stage state and the four rates
  double xs[13][L], k[4][13][L];
  double Rk[3][3][L], Pk[3][L], f[6][L];  // the stage's R, P and W T
};

// What every stage reads and none changes.
struct PlatformLoop {
  const PlatformModel& model;
  const Scenario& scenario;
  int n, N, K, S;  // real lanes (n..L−1 repeat lane n − 1), cables, control steps, RK4 substeps
  bool cables;     // false: ideal actuation (§9: the wrench command acts itself, held over the period)
  int NT;          // entries of a command: N tensions, or the 6 of the wrench (ideal)
  double Ts, h, lo, hi, limit, radius;
  double m, g, mhat, gc;       // true mass and gravity, the controller's m̂ and g
  Mat3 Ib, It, Ii;             // Î_b (the controller's); the true body's I_b = mass_scale Î_b and I_b⁻¹
  double A[kMaxCables][3], b[kMaxCables][3];
  LawConstants unit;           // §9: each law with m̂ = 1, so τ_n is an acceleration command
  MembershipConstants basis;
  bool disturbed;
  int d;                       // model.md §8.4: the delay in control periods
  bool lag;                    // §8.5: a motor lag, T^a_k = T^a_{k−1} + β (T^c_{k−d} − T^a_{k−1})
  double beta;
  double hover[kMaxCables];    // T_h: the tensions of m̂ g e_z at P(0), R(0) (§8.4, §8.5; ideal: τ_h = [m̂ g e_z ; 0])
  // §8.1–§8.2 and §9, Sensing
  bool sensing, noisy, differencing, filtered;
  double resolution, alpha, sp, sv, so;  // q; the low-pass's α; σ_p, σ_v ("exact" only), σ_θ
  std::uint64_t seed;
  const EarlyStop& stop;
  bool stops;  // some lane has a bound

  PlatformLoop(const PlatformModel& model_, const ControllerModel& c0, const Scenario& scenario_, int n_,
               const EarlyStop& stop_)
      : model(model_), scenario(scenario_), n(n_), N(model_.frame.cables()), K(model_.simulation.steps()),
        S(model_.simulation.substeps), cables(model_.frame.actuation == Actuation::cables), NT(cables ? N : 6), Ts(model_.simulation.control_period), h(Ts / S),
        lo(model_.frame.tension_min), hi(model_.frame.tension_max), limit(model_.simulation.divergence_limit),
        radius(model_.platform.radius()), m(scenario_.mass_scale * model_.frame.mass), g(model_.frame.gravity),
        mhat(c0.nominal_mass), gc(c0.gravity), Ib(model_.platform.inertia),
        It(scenario_.mass_scale * model_.platform.inertia), Ii(It.inverse()),
        unit{1.0, c0.gain_convention == GainConvention::rate}, basis(membership_constants(c0.fuzzy)),
        disturbed(scenario_.disturbed), d(model_.simulation.delay_steps), lag(model_.frame.motor.time_constant > 0),
        beta(lag ? 1.0 - std::exp(-Ts / model_.frame.motor.time_constant) : 0.0),
        sensing(model_.sensing.active()), noisy(model_.sensing.noisy()),
        differencing(model_.sensing.velocity == VelocityEstimate::difference),
        filtered(model_.sensing.velocity_cutoff.has_value()), resolution(model_.sensing.position_resolution),
        alpha(filtered ? lowpass_alpha(*model_.sensing.velocity_cutoff, Ts) : 0.0), sp(model_.sensing.position_noise),
        sv(differencing ? 0.0 : model_.sensing.velocity_noise), so(model_.sensing.orientation_noise),
        seed(scenario_.noise_seed), stop(stop_), stops(!stop_.bounds.empty()) {
    const Quat& q0 = model_.initial_state.orientation;
    Vec6 hover_wrench = Vec6::Zero();
    hover_wrench(2) = model_.frame.mass * model_.frame.gravity;
    if (cables) {
      WrenchMatrix W;
      wrench_matrix(model_.frame, model_.platform, model_.initial_state.position, rotation_matrix(q0 / norm4(q0)), W);
      WrenchDistribution held;  // (not `h`: that is the RK4 step)
      wrench_distribution(W, hover_wrench, lo, hi, radius, held);
      for (int i = 0; i < N; ++i) hover[i] = held.tensions(i);
    } else {
      for (int r = 0; r < 6; ++r) hover[r] = hover_wrench(r);
    }
    for (int i = 0; i < N; ++i)
      for (int c = 0; c < 3; ++c)
        A[i][c] = model_.frame.anchors[static_cast<std::size_t>(i)](c),
        b[i][c] = model_.platform.attachments[static_cast<std::size_t>(i)](c);
  }
};

// Small values the lane loops pass by value: no lane's private value has its address taken, so the
// loops vectorise (GCC 12 leaves an `omp simd` loop scalar when a temporary is bound to a reference).
struct V3 {
  double x, y, z;
};
struct M3 {
  V3 r0, r1, r2;  // rows
};
struct Column {
  V3 u, m;  // u_i and (R b_i) × u_i
};

template <int L>
[[gnu::always_inline]] inline V3 load(const double (*a)[L], int l) {  // rows a[0..2]
  return {a[0][l], a[1][l], a[2][l]};
}
template <int L>
[[gnu::always_inline]] inline M3 load(const double (&a)[3][3][L], int l) {
  return {{a[0][0][l], a[0][1][l], a[0][2][l]}, {a[1][0][l], a[1][1][l], a[1][2][l]}, {a[2][0][l], a[2][1][l], a[2][2][l]}};
}
template <int L>
[[gnu::always_inline]] inline void store(double (&a)[3][3][L], int l, M3 R) {
  a[0][0][l] = R.r0.x, a[0][1][l] = R.r0.y, a[0][2][l] = R.r0.z;
  a[1][0][l] = R.r1.x, a[1][1][l] = R.r1.y, a[1][2][l] = R.r1.z;
  a[2][0][l] = R.r2.x, a[2][1][l] = R.r2.y, a[2][2][l] = R.r2.z;
}
inline M3 to_m3(const Mat3& M) {
  return {{M(0, 0), M(0, 1), M(0, 2)}, {M(1, 0), M(1, 1), M(1, 2)}, {M(2, 0), M(2, 1), M(2, 2)}};
}

// R(q) for q as it is, the expression of rotation_matrix() (plant/platform.cpp), entry by entry.
[[gnu::always_inline]] inline M3 rotation_of(double w, double x, double y, double z) {
  return {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
          {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
          {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
}

// M v and Mᵀ v, each sum left to right (plant/platform.hpp's rotate, rotate_back), and a × b.
[[gnu::always_inline]] inline double dot(V3 a, V3 b) { return (a.x * b.x + a.y * b.y) + a.z * b.z; }
[[gnu::always_inline]] inline V3 times(M3 M, V3 v) { return {dot(M.r0, v), dot(M.r1, v), dot(M.r2, v)}; }
[[gnu::always_inline]] inline V3 times_transposed(M3 M, V3 v) {
  return {(M.r0.x * v.x + M.r1.x * v.y) + M.r2.x * v.z, (M.r0.y * v.x + M.r1.y * v.y) + M.r2.y * v.z,
          (M.r0.z * v.x + M.r1.z * v.y) + M.r2.z * v.z};
}
[[gnu::always_inline]] inline V3 cross_of(V3 a, V3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
[[gnu::always_inline]] inline V3 plus(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }

// Column i of W(P, R) (§9, Cables): u_i = (A_i − (P + R b_i))/‖·‖ and (R b_i) × u_i, as wrench_matrix().
[[gnu::always_inline]] inline Column wrench_column(V3 A, V3 b, V3 P, M3 R) {
  const V3 r = times(R, b);
  const V3 B = plus(P, r);
  const V3 c{A.x - B.x, A.y - B.y, A.z - B.z};
  const double inv = 1.0 / std::sqrt(dot(c, c));  // one division, not three
  const V3 u{c.x * inv, c.y * inv, c.z * inv};
  return {u, cross_of(r, u)};
}

// Î x = R (I (Rᵀ x)) for an inertia I in the body frame.
[[gnu::always_inline]] inline V3 in_world(M3 R, M3 I, V3 x) {
  return times(R, times(I, times_transposed(R, x)));
}

// ---- The stages of one control step, in the order the kernel runs them.

template <int L>
void start_lanes(const PlatformLoop& c, const ControllerModel* ctrl, const PlatformGains* gains, PlatformLanes<L>& s) {
  const RuleVector phi0 = initial_weights(ctrl[0].fuzzy);
  const PlatformState& x0 = c.model.initial_state;
  const Quat q0 = x0.orientation / norm4(x0.orientation);
  for (int l = 0; l < L; ++l) {
    const int from = std::min(l, c.n - 1);  // padding lanes repeat the last candidate
    for (int slot = 0; slot < kLawGainSlots; ++slot)
      for (int a = 0; a < 6; ++a) s.gains[a / 3][slot][a % 3][l] = gains[from].slots[slot][a];
    s.adaptation[l] = ctrl[from].control_period * ctrl[from].fuzzy.adaptation_rate;
    for (int a = 0; a < 3; ++a)
      s.P[a][l] = x0.position(a), s.V[a][l] = x0.velocity(a), s.w[a][l] = x0.angular_velocity(a);
    for (int a = 0; a < 4; ++a) s.q[a][l] = q0(a);
    for (int a = 0; a < 6; ++a)
      for (int r = 0; r < kRules; ++r) s.phi[a][r][l] = phi0[r];
    s.itae[l] = s.iae[l] = s.ise[l] = s.sumsq[l] = s.mae[l] = s.prev_eps[l] = 0.0;
    s.itae_o[l] = s.iae_o[l] = s.sumsq_o[l] = s.mae_o[l] = s.prev_theta[l] = 0.0;
    s.tmin[l] = std::numeric_limits<double>::infinity();
    s.tmax[l] = -std::numeric_limits<double>::infinity();
    s.max_dT[l] = s.diverged_at[l] = 0.0;
    s.live[l] = 1.0;
    s.bound[l] = c.stops ? c.stop.bounds[static_cast<std::size_t>(from)] : std::numeric_limits<double>::infinity();
    s.stopped[l] = 0.0;
    s.samples[l] = s.steps[l] = s.infeasible[l] = s.scalar[l] = 0.0;
    for (int i = 0; i < kMaxCables; ++i) {  // T^a_{−1} = T_h; every array a padding copy or a dead lane reads
      s.T[i][l] = i < c.NT ? c.hover[i] : 0.0;
      s.Tnew[i][l] = s.dual.T[i][l] = s.dual.s[i][l] = s.nearest.T[i][l] = s.nearest.bound[i][l] = 0.0;
    }
    s.nwarm[l] = 0.0;
    for (int r = 0; r < 6; ++r) s.dual.y[r][l] = 0.0;
    s.yvalid[l] = 0.0;  // the first step starts cold
    for (int r = 0; r < 3; ++r) s.Pm[r][l] = 0.0;
    for (int r = 0; r < 4; ++r) s.qm[r][l] = s.qm_prev[r][l] = 0.0;
    for (int r = 0; r < 6; ++r) s.Vh[r][l] = 0.0;
  }
}

// §9, Errors, and §6 with the orientation's metrics at t_k: e = [P_d − P ; Log(R_d Rᵀ)],
// ė = [Ṗ_d − Ṗ ; ω_d − ω], ε_k, θ_k, divergence, the trapezoid sums. False when every lane has diverged.
// Log(R_a R_bᵀ) from q_a ⊗ q̄_b on every lane into out[0..2] (orientation_error(), plant/platform.cpp):
// the product on the lanes, the factor θ/‖v‖ = 2 atan2(‖v‖, w)/‖v‖ lane by lane (libm's atan2 has no
// lane form here).
template <int L>
[[gnu::always_inline]] inline void log_error(const double (&qa)[4][L], const double (&qb)[4][L], double (*out)[L]) {
  double ew[L], sv[L], factor[L];
  CDPR_LANES {
    const double aw = qa[0][l], ax = qa[1][l], ay = qa[2][l], az = qa[3][l];
    const double w = qb[0][l], x = qb[1][l], y = qb[2][l], z = qb[3][l];
    const double e0 = ((aw * w + ax * x) + ay * y) + az * z;
    const double vx = (-(aw * x) + w * ax) - (ay * z - az * y), vy = (-(aw * y) + w * ay) - (az * x - ax * z),
                 vz = (-(aw * z) + w * az) - (ax * y - ay * x);
    const bool flip = e0 < 0;
    ew[l] = flip ? -e0 : e0;
    out[0][l] = flip ? -vx : vx, out[1][l] = flip ? -vy : vy, out[2][l] = flip ? -vz : vz;
    sv[l] = std::sqrt((out[0][l] * out[0][l] + out[1][l] * out[1][l]) + out[2][l] * out[2][l]);
  }
  for (int l = 0; l < L; ++l) factor[l] = sv[l] < 1e-12 ? 2.0 / ew[l] : 2.0 * std::atan2(sv[l], ew[l]) / sv[l];
  CDPR_LANES {
    out[0][l] = factor[l] * out[0][l], out[1][l] = factor[l] * out[1][l], out[2][l] = factor[l] * out[2][l];
  }
}

// EarlyStop: a live lane whose partial cost metric, the position's + λ × the orientation's (as
// TuningProblem::combined adds them), passed its bound stops; no lane live ends the loop.
template <int L>
void stop_lanes(const PlatformLoop& c, PlatformLanes<L>& s, double t) {
  const Metric m = c.stop.metric;
  const double w = c.stop.orientation_weight;
  const double(&pos)[L] = m == Metric::iae ? s.iae : m == Metric::ise ? s.ise : s.itae;
  const double(&ori)[L] = m == Metric::iae ? s.iae_o : s.itae_o;
  const bool oriented = m != Metric::ise;  // (ise has no orientation counterpart)
  CDPR_LANES {
    const double sum = oriented ? pos[l] + w * ori[l] : pos[l];
    const bool stop = (s.live[l] != 0.0) & (sum > s.bound[l]);
    s.stopped[l] = stop ? 1.0 : s.stopped[l];
    s.diverged_at[l] = stop ? t : s.diverged_at[l];
    s.live[l] = stop ? 0.0 : s.live[l];
  }
}

// §9, Errors, and §6 with the orientation's metrics at t_k, on the true state: e = [P_d − P ; Log(R_d Rᵀ)],
// ė = [Ṗ_d − Ṗ ; ω_d − ω], ε_k, θ_k, divergence, the trapezoid sums. False when every lane has diverged.
// qd is q_d on every lane.
template <int L>
bool score(const PlatformLoop& c, PlatformLanes<L>& s, const Reference& ref, const double (&qd)[4][L],
           const Vec3& omega_d, int k, double t, double prev_t) {
  log_error(qd, s.q, &s.e[3]);
  for (int a = 0; a < 3; ++a) {
    const double pd = ref.position(a), vd = ref.velocity(a), wd = omega_d(a);
    CDPR_LANES {
      s.e[a][l] = pd - s.P[a][l];
      s.ed[a][l] = vd - s.V[a][l];
      s.ed[3 + a][l] = wd - s.w[a][l];
    }
  }
  const double limit = c.limit;
  CDPR_LANES {
    s.eps[l] = std::sqrt((s.e[0][l] * s.e[0][l] + s.e[1][l] * s.e[1][l]) + s.e[2][l] * s.e[2][l]);
    s.theta[l] = std::sqrt((s.e[3][l] * s.e[3][l] + s.e[4][l] * s.e[4][l]) + s.e[5][l] * s.e[5][l]);
    bool finite = true;  // x − x ≠ 0 exactly when x is ±∞ or NaN
#pragma GCC unroll 3
    for (int a = 0; a < 3; ++a)
      finite &= (s.P[a][l] - s.P[a][l] == 0.0) & (s.V[a][l] - s.V[a][l] == 0.0) & (s.w[a][l] - s.w[a][l] == 0.0);
#pragma GCC unroll 4
    for (int a = 0; a < 4; ++a) finite &= s.q[a][l] - s.q[a][l] == 0.0;
    finite &= s.theta[l] - s.theta[l] == 0.0;  // q overflowed and normalised to 0: θ is NaN
    const bool bad = !(finite & (s.eps[l] <= limit));
    const bool was = s.live[l] != 0.0;
    s.diverged_at[l] = was & bad ? t : s.diverged_at[l];
    s.live[l] = was & !bad ? 1.0 : 0.0;
  }
  double alive = 0.0;
  for (int l = 0; l < L; ++l) alive += s.live[l];
  if (alive == 0.0) return false;
  const double Ts = c.Ts, w_prev = k > 0 ? 1.0 : 0.0;
  CDPR_LANES {
    const bool on = s.live[l] != 0.0, sum = on & (w_prev != 0.0);
    const double ep = s.eps[l], pe = s.prev_eps[l], th = s.theta[l], pt = s.prev_theta[l];
    s.itae[l] = sum ? s.itae[l] + 0.5 * Ts * (prev_t * pe + t * ep) : s.itae[l];
    s.iae[l] = sum ? s.iae[l] + 0.5 * Ts * (pe + ep) : s.iae[l];
    s.ise[l] = sum ? s.ise[l] + 0.5 * Ts * (pe * pe + ep * ep) : s.ise[l];
    s.itae_o[l] = sum ? s.itae_o[l] + 0.5 * Ts * (prev_t * pt + t * th) : s.itae_o[l];
    s.iae_o[l] = sum ? s.iae_o[l] + 0.5 * Ts * (pt + th) : s.iae_o[l];
    s.sumsq[l] = on ? s.sumsq[l] + ep * ep : s.sumsq[l];
    s.sumsq_o[l] = on ? s.sumsq_o[l] + th * th : s.sumsq_o[l];
    s.mae[l] = on & (ep > s.mae[l]) ? ep : s.mae[l];
    s.mae_o[l] = on & (th > s.mae_o[l]) ? th : s.mae_o[l];
    s.prev_eps[l] = on ? ep : pe;
    s.prev_theta[l] = on ? th : pt;
    s.samples[l] += s.live[l];
  }
  if (c.stops) stop_lanes(c, s, t);
  return true;
}

// model.md §8.1–§8.2 with §9, Sensing: what the controller measures, and its errors on six axes.
// P̃_k = Q(P_k + n_k), q̃_k = Exp(n_θ) ⊗ q_k; Ṽ_k = Ṗ_k + n'_k and ω̃_k = ω_k ("exact": the spec gives ω no
// noise), or (P̃_k − P̃_{k−1})/Ts and Log(R̃_k R̃_{k−1}ᵀ)/Ts ("difference", P̃_{−1} = P̃_0, R̃_{−1} = R̃_0);
// then the low-pass on all six. e = [P_d − P̃ ; Log(R_d R̃ᵀ)], ė = [Ṗ_d − V̂ ; ω_d − ω̂] replace score's.
template <int L>
[[gnu::always_inline]] inline void measure(const PlatformLoop& c, PlatformLanes<L>& s, const Reference& ref,
                                           const double (&qd)[4][L], const Vec3& omega_d, int k) {
  double n[9] = {};  // σ_p n_k, σ_θ n_θ, σ_v n'_k (plant/sensing.hpp's platform stream)
  if (c.noisy) {
    platform_sensor_noise(c.seed, k, n);
    for (int a = 0; a < 3; ++a) n[a] *= c.sp, n[3 + a] *= c.so, n[6 + a] *= c.sv;
  }
  const Quat nq = quaternion_exp(Vec3(n[3], n[4], n[5]));  // Exp(n_θ): the same on every lane
  const double nw = nq(0), nx = nq(1), ny = nq(2), nz = nq(3);
  const bool noisy = c.noisy, differencing = c.differencing, filtered = c.filtered, later = k > 0;
  const double q = c.resolution, Ts = c.Ts, alpha = c.alpha;
  CDPR_LANES {  // q̃ = Exp(n_θ) ⊗ q, quaternion_product()'s order (plant/platform.hpp)
    const double w = s.q[0][l], x = s.q[1][l], y = s.q[2][l], z = s.q[3][l];
    s.qm[0][l] = ((nw * w - nx * x) - ny * y) - nz * z;
    s.qm[1][l] = ((nw * x + nx * w) + ny * z) - nz * y;
    s.qm[2][l] = ((nw * y - nx * z) + ny * w) + nz * x;
    s.qm[3][l] = ((nw * z + nx * y) - ny * x) + nz * w;
  }
  double wm[3][L];  // ω̃_k
  if (differencing) {  // Log(R̃_k R̃_{k−1}ᵀ)/Ts, 0 at k = 0
    if (!later)
      for (int r = 0; r < 4; ++r) CDPR_LANES s.qm_prev[r][l] = s.qm[r][l];
    log_error(s.qm, s.qm_prev, wm);
    for (int a = 0; a < 3; ++a) CDPR_LANES wm[a][l] = wm[a][l] / Ts;
  } else {
    for (int a = 0; a < 3; ++a) CDPR_LANES wm[a][l] = s.w[a][l];
  }
  for (int a = 0; a < 3; ++a) {
    const double np = n[a], nv = n[6 + a], pd = ref.position(a), vd = ref.velocity(a), wd = omega_d(a);
    CDPR_LANES {
      const double pm = quantise(noisy ? s.P[a][l] + np : s.P[a][l], q);  // P̃_k = Q(P_k + n_k)
      const double prev = later ? s.Pm[a][l] : pm;                        // P̃_{−1} = P̃_0
      const double vm = differencing ? (pm - prev) / Ts : (noisy ? s.V[a][l] + nv : s.V[a][l]);
      const double vh = filtered ? first_order_step(later ? s.Vh[a][l] : vm, vm, alpha) : vm;
      const double wh = filtered ? first_order_step(later ? s.Vh[3 + a][l] : wm[a][l], wm[a][l], alpha) : wm[a][l];
      s.Pm[a][l] = pm, s.Vh[a][l] = vh, s.Vh[3 + a][l] = wh;
      s.e[a][l] = pd - pm;
      s.ed[a][l] = vd - vh;
      s.ed[3 + a][l] = wd - wh;
    }
  }
  log_error(qd, s.qm, &s.e[3]);
  for (int r = 0; r < 4; ++r) CDPR_LANES s.qm_prev[r][l] = s.qm[r][l];
}

// §9, Controllers: each law of §3 per axis with m̂ = 1 gives a_n; then
// τ = [m̂ (a_{1:3} + g e_z) ; Î_w a_{4:6} + ω × (Î_w ω)] + F̂ (a force law, PD: [a_{1:3} + m̂ g e_z ;
// a_{4:6} + ω × Î_w ω]), Î_w x = R (Î_b (Rᵀ x)); the fuzzy F̂ on all six axes, adapting on σ_n.
template <class Law, int L>
[[gnu::always_inline]] inline void control(const PlatformLoop& c, PlatformLanes<L>& s, const double (&acc)[6],
                                           const double (*Q)[L], const double (*Om)[L]) {
  const LawConstants unit = c.unit;
  double a[6][L];
  for (int half = 0; half < 2; ++half)
    for (int ax = 0; ax < 3; ++ax) {
      const int n = 3 * half + ax;
      const double an = acc[n];
      CDPR_LANES {
        s.sig[n][l] = 0.0;
        a[n][l] = Law::template tau<L>(s.gains[half], ax, l, unit, s.e[n][l], s.ed[n][l], an, 0.0, s.sig[n][l]);
      }
    }
  const M3 Ib = to_m3(c.Ib);
  const double mhat = c.mhat, g = c.gc;
  CDPR_LANES {
    const M3 R = rotation_of(Q[0][l], Q[1][l], Q[2][l], Q[3][l]);
    store(s.R, l, R);
    const V3 om = load(Om, l), ar{a[3][l], a[4][l], a[5][l]};
    const V3 gyro = cross_of(om, in_world(R, Ib, om));
    const V3 rot = Law::force_law ? ar : in_world(R, Ib, ar);
    if constexpr (Law::force_law) {
      s.tau[0][l] = a[0][l], s.tau[1][l] = a[1][l], s.tau[2][l] = a[2][l] + mhat * g;
    } else {
      s.tau[0][l] = mhat * a[0][l], s.tau[1][l] = mhat * a[1][l], s.tau[2][l] = mhat * (a[2][l] + g);
    }
    s.tau[3][l] = rot.x + gyro.x, s.tau[4][l] = rot.y + gyro.y, s.tau[5][l] = rot.z + gyro.z;
  }
  if constexpr (Law::adaptive) {
    for (int half = 0; half < 2; ++half) {
      auto lane = [&]<bool Recurrence>(int l) __attribute__((always_inline)) {
        const int o = 3 * half;
        const double e[3] = {s.e[o][l], s.e[o + 1][l], s.e[o + 2][l]};
        const double ed[3] = {s.ed[o][l], s.ed[o + 1][l], s.ed[o + 2][l]};
        const double sg[3] = {s.sig[o][l], s.sig[o + 1][l], s.sig[o + 2][l]};
        double* const phi[3] = {&s.phi[o][0][l], &s.phi[o + 1][0][l], &s.phi[o + 2][0][l]};
        double f[3];
        fuzzy_axes<L, Recurrence>(c.basis, e, ed, sg, s.adaptation[l], phi, f);
#pragma GCC unroll 3
        for (int ax = 0; ax < 3; ++ax) s.tau[o + ax][l] += f[ax];
      };
      if (c.basis.recurrence)
        CDPR_LANES lane.template operator()<true>(l);
      else
        CDPR_LANES lane.template operator()<false>(l);
    }
  }
}

// Padding lanes l ≥ n repeat lane n − 1, whose answer they take after a scalar step.
template <int R, int L>
inline void copy_to_padding(double (&F)[R][L], int n) {
  for (int l = std::max(n, 1); l < L; ++l)
    for (int r = 0; r < R; ++r) F[r][l] = F[r][n - 1];
}
template <int L>
inline void copy_to_padding(double (&x)[L], int n) {
  for (int l = std::max(n, 1); l < L; ++l) x[l] = x[n - 1];
}

// §9, Tension distribution: W(P̃_k, R̃_k) (§8.3: the measured geometry) and every live lane's tensions
// for τ into s.Tnew, each lane as wrench_distribution() with its WrenchStart: a lane whose last command
// was proven outside the set tries the lockstep nearest wrench first (plant/nearest_wrench.hpp), warm
// from that answer; the others, and those it does not prove outside again, the lockstep 6-D dual Newton
// method (plant/wrench_newton.hpp), warm from their last y; where that finds no answer, the nearest
// wrench from its clamps; where neither answers, nearest_wrench() on that lane (counted). The step's
// infeasibility counted. (One function: split into inlined stages, the same code ran the CoGiRo batch
// 7 % slower, from placement alone.)
template <int L>
[[gnu::always_inline]] inline void command(const PlatformLoop& c, PlatformLanes<L>& s, const double (*Pc)[L]) {
  if (!c.cables) {  // ideal actuation: the command is τ itself, always met
    for (int r = 0; r < 6; ++r) CDPR_LANES s.Tnew[r][l] = s.tau[r][l];
    CDPR_LANES s.stepinf[l] = 0.0;
    return;
  }
  WrenchNewtonLanes<L>& d = s.dual;
  NearestWrenchLanes<L>& nw = s.nearest;
  const int N = c.N;
  for (int i = 0; i < N; ++i) {
    const V3 A{c.A[i][0], c.A[i][1], c.A[i][2]}, b{c.b[i][0], c.b[i][1], c.b[i][2]};
    CDPR_LANES {
      const Column w = wrench_column(A, b, load(Pc, l), load(s.R, l));
      d.w[i][0][l] = w.u.x, d.w[i][1][l] = w.u.y, d.w[i][2][l] = w.u.z;
      d.w[i][3][l] = w.m.x, d.w[i][4][l] = w.m.y, d.w[i][5][l] = w.m.z;
    }
  }
  double outside[L], lanes = 0.0;
  CDPR_LANES {
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) d.tau[r][l] = s.tau[r][l];
    nw.run[l] = (s.live[l] != 0.0) & (s.nwarm[l] != 0.0) ? 1.0 : 0.0;
  }
  for (int l = 0; l < L; ++l) lanes += nw.run[l];  // a plain reduction after the lane loop, which has none
  if (lanes != 0.0) nearest_wrench_lanes<L>(d.w, d.tau, nw, N, c.lo, c.hi, c.radius);
  CDPR_LANES {
    outside[l] = (lanes != 0.0) & (nw.ok[l] != 0.0) ? 1.0 : 0.0;  // proven outside: no minimum-norm T to find
    d.warm[l] = s.yvalid[l];
    d.run[l] = (s.live[l] != 0.0) & (outside[l] == 0.0) ? 1.0 : 0.0;
  }
  wrench_newton_lanes<L>(d, N, c.lo, c.hi);
  lanes = 0.0;
  CDPR_LANES nw.run[l] = (s.live[l] != 0.0) & (outside[l] == 0.0) & (d.ok[l] == 0.0) ? 1.0 : 0.0;
  for (int l = 0; l < L; ++l) lanes += nw.run[l];
  if (lanes != 0.0) {
    for (int i = 0; i < N; ++i)
      CDPR_LANES {  // from the dual's last clamps: the cables it holds at a bound, and T
        const bool run = nw.run[l] != 0.0;
        const double si = d.s[i][l];
        nw.T[i][l] = run ? d.T[i][l] : nw.T[i][l];
        nw.bound[i][l] = run ? (si <= c.lo ? -1.0 : (si >= c.hi ? 1.0 : 0.0)) : nw.bound[i][l];
      }
    nearest_wrench_lanes<L>(d.w, d.tau, nw, N, c.lo, c.hi, c.radius);
  }
  CDPR_LANES {
    const bool near = (outside[l] != 0.0) | ((lanes != 0.0) & (nw.ok[l] != 0.0));
    s.yvalid[l] = d.ok[l];
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) d.y[r][l] = d.ok[l] != 0.0 ? d.y[r][l] : 0.0;  // as wrench_distribution() leaves its start
    s.nwarm[l] = near ? 1.0 : 0.0;
    s.stepinf[l] = near ? 1.0 : 0.0;
  }
  for (int i = 0; i < N; ++i) CDPR_LANES s.Tnew[i][l] = s.nwarm[l] != 0.0 ? nw.T[i][l] : d.T[i][l];
  bool scalar = false;
  for (int l = 0; l < c.n; ++l) {
    if (s.live[l] == 0.0 || d.ok[l] != 0.0 || s.nwarm[l] != 0.0) continue;
    scalar = true;
    WrenchMatrix W(6, N);
    Vec6 tau;
    for (int i = 0; i < N; ++i)
      for (int r = 0; r < 6; ++r) W(r, i) = d.w[i][r][l];
    for (int r = 0; r < 6; ++r) tau(r) = s.tau[r][l];
    WrenchDistribution out;
    nearest_wrench(W, tau, c.lo, c.hi, c.radius, out);
    for (int i = 0; i < N; ++i) s.Tnew[i][l] = out.tensions(i);
    s.stepinf[l] = out.feasible ? 0.0 : 1.0;
    s.scalar[l] += 1.0;
  }
  if (scalar) copy_to_padding(s.Tnew, c.n), copy_to_padding(s.stepinf, c.n);
  CDPR_LANES {
    const bool on = s.live[l] != 0.0;
    s.infeasible[l] += on & (s.stepinf[l] != 0.0) ? 1.0 : 0.0;
  }
}

// model.md §6, §8: the applied tensions' range and largest change per step (ideal: the wrench's, no
// range); T^a_k into s.T, held over [t_k, t_{k+1}).
template <int L>
[[gnu::always_inline]] inline void record_tensions(const PlatformLoop& c, PlatformLanes<L>& s, int k) {
  const bool later = k > 0, range = c.cables;
  for (int i = 0; i < c.NT; ++i)
    CDPR_LANES {
      const double T = s.Tnew[i][l];
      const bool on = s.live[l] != 0.0, ranged = on & range;
      s.tmin[l] = ranged & (T < s.tmin[l]) ? T : s.tmin[l];
      s.tmax[l] = ranged & (T > s.tmax[l]) ? T : s.tmax[l];
      const double change = std::abs(T - s.T[i][l]);
      s.max_dT[l] = on & later & (change > s.max_dT[l]) ? change : s.max_dT[l];
      s.T[i][l] = T;
    }
}

// The state's 13 entries in the RK4 arrays: P 0–2, q 3–6, Ṗ 7–9, ω 10–12.
enum : int { kP = 0, kQ = 3, kV = 7, kW = 10 };

// §9's right-hand side at one RK4 stage for every lane (plant/platform.cpp's rates(), lane by lane),
// from s.xs into s.k[stage]:
// R from the stage quaternion normalised, the wrench of the held tensions, Newton–Euler in the world
// frame, q̇ = ½ (0, ω) ⊗ q as q is.
template <int L>
[[gnu::always_inline]] inline void rates(const PlatformLoop& c, PlatformLanes<L>& s, int stage, const Vec3& D,
                                         const Vec3& Dn) {
  const M3 It = to_m3(c.It), Ii = to_m3(c.Ii);
  const double m = c.m, g = c.g, D0 = D(0), D1 = D(1), D2 = D(2), N0 = Dn(0), N1 = Dn(1), N2 = Dn(2);
  const int N = c.N;
  CDPR_LANES {
    const double w = s.xs[kQ][l], x = s.xs[kQ + 1][l], y = s.xs[kQ + 2][l], z = s.xs[kQ + 3][l];
    const double qn = std::sqrt(((w * w + x * x) + y * y) + z * z);
    store(s.Rk, l, rotation_of(w / qn, x / qn, y / qn, z / qn));
    s.Pk[0][l] = s.xs[kP][l], s.Pk[1][l] = s.xs[kP + 1][l], s.Pk[2][l] = s.xs[kP + 2][l];
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) s.f[r][l] = 0.0;
  }
  if (!c.cables)  // ideal actuation holds the wrench command (§9)
    for (int r = 0; r < 6; ++r) CDPR_LANES s.f[r][l] = s.T[r][l];
  for (int i = 0; i < (c.cables ? N : 0); ++i) {  // W T, summed over the cables in index order
    const V3 A{c.A[i][0], c.A[i][1], c.A[i][2]}, b{c.b[i][0], c.b[i][1], c.b[i][2]};
    CDPR_LANES {
      const Column col = wrench_column(A, b, load(s.Pk, l), load(s.Rk, l));
      const double T = s.T[i][l];
      s.f[0][l] += col.u.x * T, s.f[1][l] += col.u.y * T, s.f[2][l] += col.u.z * T;
      s.f[3][l] += col.m.x * T, s.f[4][l] += col.m.y * T, s.f[5][l] += col.m.z * T;
    }
  }
  CDPR_LANES {
    const M3 R = load(s.Rk, l);
    const V3 om{s.xs[kW][l], s.xs[kW + 1][l], s.xs[kW + 2][l]};
    const V3 gy = cross_of(om, in_world(R, It, om));  // ω × I_w ω
    const V3 rhs{(s.f[3][l] + N0) - gy.x, (s.f[4][l] + N1) - gy.y, (s.f[5][l] + N2) - gy.z};
    const V3 dw = in_world(R, Ii, rhs);  // I_w⁻¹ (n + D_n − ω × I_w ω)
    s.k[stage][kP][l] = s.xs[kV][l], s.k[stage][kP + 1][l] = s.xs[kV + 1][l], s.k[stage][kP + 2][l] = s.xs[kV + 2][l];
    s.k[stage][kW][l] = dw.x, s.k[stage][kW + 1][l] = dw.y, s.k[stage][kW + 2][l] = dw.z;
    s.k[stage][kV][l] = (s.f[0][l] + D0) / m - 0.0, s.k[stage][kV + 1][l] = (s.f[1][l] + D1) / m - 0.0;
    s.k[stage][kV + 2][l] = (s.f[2][l] + D2) / m - g;
    const double qw = s.xs[kQ][l];
    const V3 v{s.xs[kQ + 1][l], s.xs[kQ + 2][l], s.xs[kQ + 3][l]};
    const V3 ov = cross_of(om, v);
    s.k[stage][kQ][l] = -0.5 * dot(om, v);
    s.k[stage][kQ + 1][l] = 0.5 * (qw * om.x + ov.x), s.k[stage][kQ + 2][l] = 0.5 * (qw * om.y + ov.y), s.k[stage][kQ + 3][l] = 0.5 * (qw * om.z + ov.z);
  }
}

// §9, Integration: S classical RK4 steps of Ts/S with T_k held and the wrench recomputed at every
// stage; q ← q/‖q‖ after each; D(t), D_n(t) at each step's stage times t0, t0 + h/2, t0 + h.
template <int L>
[[gnu::always_inline]] inline void integrate(const PlatformLoop& c, PlatformLanes<L>& s, double t) {
  const double h = c.h;
  for (int sub = 0; sub < c.S; ++sub) {
    Vec3 D[3] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()}, Dn[3] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
    if (c.disturbed) {
      const double t0 = t + sub * h, at[3] = {t0, t0 + 0.5 * h, t0 + h};
      for (int j = 0; j < 3; ++j) D[j] = c.scenario.disturbance.at(at[j]), Dn[j] = c.scenario.disturbance.moment_at(at[j]);
    }
    CDPR_LANES {
#pragma GCC unroll 3
      for (int r = 0; r < 3; ++r) s.xs[kP + r][l] = s.P[r][l], s.xs[kV + r][l] = s.V[r][l], s.xs[kW + r][l] = s.w[r][l];
#pragma GCC unroll 4
      for (int r = 0; r < 4; ++r) s.xs[kQ + r][l] = s.q[r][l];
    }
    const double dt[3] = {0.5 * h, 0.5 * h, h};
    const int load[4] = {0, 1, 1, 2};
    for (int stage = 0; stage < 4; ++stage) {
      rates(c, s, stage, D[load[stage]], Dn[load[stage]]);
      if (stage == 3) break;
      const double step = dt[stage];
      CDPR_LANES {  // the next stage's state x + dt k
        s.xs[kP][l] = s.P[0][l] + step * s.k[stage][kP][l];
        s.xs[kP + 1][l] = s.P[1][l] + step * s.k[stage][kP + 1][l];
        s.xs[kP + 2][l] = s.P[2][l] + step * s.k[stage][kP + 2][l];
#pragma GCC unroll 4
        for (int r = 0; r < 4; ++r) s.xs[kQ + r][l] = s.q[r][l] + step * s.k[stage][kQ + r][l];
#pragma GCC unroll 3
        for (int r = 0; r < 3; ++r)
          s.xs[kV + r][l] = s.V[r][l] + step * s.k[stage][kV + r][l],
          s.xs[kW + r][l] = s.w[r][l] + step * s.k[stage][kW + r][l];
      }
    }
    const double sixth = h / 6.0;
    CDPR_LANES {
      double y[13];
#pragma GCC unroll 13
      for (int r = 0; r < 13; ++r)
        y[r] = sixth * (((s.k[0][r][l] + 2.0 * s.k[1][r][l]) + 2.0 * s.k[2][r][l]) + s.k[3][r][l]);
#pragma GCC unroll 3
      for (int r = 0; r < 3; ++r) s.P[r][l] += y[kP + r], s.V[r][l] += y[kV + r], s.w[r][l] += y[kW + r];
#pragma GCC unroll 4
      for (int r = 0; r < 4; ++r) s.q[r][l] += y[kQ + r];
      const double qn = std::sqrt(((s.q[0][l] * s.q[0][l] + s.q[1][l] * s.q[1][l]) + s.q[2][l] * s.q[2][l]) +
                                  s.q[3][l] * s.q[3][l]);
#pragma GCC unroll 4
      for (int r = 0; r < 4; ++r) s.q[r][l] /= qn;
    }
  }
  CDPR_LANES s.steps[l] += s.live[l];
}

template <int L>
void write_metrics(const PlatformLoop& c, const PlatformLanes<L>& s, PlatformMetrics* out) {
  for (int l = 0; l < c.n; ++l) {
    PlatformMetrics& o = out[l];
    o = PlatformMetrics{};
    Metrics& m = o.position;
    m.itae = s.itae[l], m.iae = s.iae[l], m.ise = s.ise[l], m.mae = s.mae[l];
    m.samples = static_cast<int>(s.samples[l]);
    m.rmse = m.samples > 0 ? std::sqrt(s.sumsq[l] / m.samples) : 0.0;
    m.stopped = s.stopped[l] != 0.0;
    m.diverged = s.live[l] == 0.0 && !m.stopped;
    (m.stopped ? m.stopped_at : m.diverged_at) = s.diverged_at[l];  // (the time it stopped living)
    m.max_tension_rate = s.max_dT[l] / c.Ts;
    if (c.cables && s.steps[l] > 0) {  // (ideal actuation: no tensions, no infeasible step)
      m.min_tension = s.tmin[l], m.max_tension = s.tmax[l];
      m.infeasible_fraction = s.infeasible[l] / s.steps[l];
    }
    m.scalar_tension_steps = static_cast<int>(s.scalar[l]);
    o.itae_orientation = s.itae_o[l], o.iae_orientation = s.iae_o[l], o.mae_orientation = s.mae_o[l];
    o.rmse_orientation = m.samples > 0 ? std::sqrt(s.sumsq_o[l] / m.samples) : 0.0;
  }
}

// One sample per k of lane 0 (the one-lane rollout with a series); the batch passes nullptr.
template <int L>
void observe(const PlatformLoop& c, const PlatformLanes<L>& s, std::vector<PlatformSample>* series, double t,
             const Reference& ref, const Quat& qd, bool last) {
  PlatformSample p;
  p.t = t;
  p.position = Vec3(s.P[0][0], s.P[1][0], s.P[2][0]);
  p.reference_position = ref.position;
  p.orientation = Quat(s.q[0][0], s.q[1][0], s.q[2][0], s.q[3][0]);
  p.reference_orientation = qd;
  p.theta = s.theta[0];
  if (!last) {
    p.tensions.resize(c.cables ? c.N : 0);  // (ideal actuation: none, as for a point mass)
    for (int i = 0; i < p.tensions.size(); ++i) p.tensions(i) = s.T[i][0];
    p.infeasible = s.stepinf[0] != 0.0;
  }
  series->push_back(p);
}

// The closed loop on L lanes, stage by stage; the law found once per step among ControlLaws
// (controller/laws.hpp). Compiled for three ISAs like the point mass's kernel; all give the same bits.
template <int L>
CDPR_TARGET_CLONES("arch=x86-64-v4", "arch=x86-64-v3", "default") void platform_kernel(
    const PlatformModel& model, const ControllerModel* ctrl, const PlatformGains* gains, const Scenario& scenario, int n,
    PlatformMetrics* out, PlatformLanes<L>& s, std::vector<PlatformSample>* series, const EarlyStop& stop) {
  const PlatformLoop c(model, ctrl[0], scenario, n, stop);
  std::vector<double> own_line;
  double* const line = delay_line(static_cast<std::size_t>(c.d > 0 ? c.d + 1 : 0) * c.NT * L, own_line);
  start_lanes(c, ctrl, gains, s);
  double prev_t = 0.0;
  for (int k = 0; k <= c.K; ++k) {
    const double t = k * c.Ts;
    const Reference ref = model.trajectory.at(t);
    Mat3 Rd;
    Vec3 omega_d, omega_dot_d;
    model.orientation.at(t, Rd, omega_d, omega_dot_d);
    const Quat qd = quaternion_of(Rd);
    double qd_lanes[4][L];
    for (int r = 0; r < 4; ++r) CDPR_LANES qd_lanes[r][l] = qd(r);
    if (!score(c, s, ref, qd_lanes, omega_d, k, t, prev_t)) break;
    prev_t = t;
    if (k == c.K) {
      if (series) observe(c, s, series, t, ref, qd, true);
      break;
    }
    const double acc[6] = {ref.acceleration(0), ref.acceleration(1), ref.acceleration(2),
                           omega_dot_d(0),      omega_dot_d(1),      omega_dot_d(2)};
    if (c.sensing) measure(c, s, ref, qd_lanes, omega_d, k);
    const double(*const Pc)[L] = c.sensing ? s.Pm : s.P;  // the pose and rates the controller believes
    const double(*const Qc)[L] = c.sensing ? s.qm : s.q;
    const double(*const Wc)[L] = c.sensing ? &s.Vh[3] : s.w;
    with_control_law(ctrl[0].type,
                     [&]<class Law>() __attribute__((always_inline)) { control<Law>(c, s, acc, Qc, Wc); });
    command(c, s, Pc);
    if (c.d > 0) delay_lanes(s.Tnew, c.NT, c.hover, c.d, k, line);  // §8.4 (rollout/actuation.hpp)
    if (c.lag) motor_lag_lanes(s.Tnew, s.T, c.NT, c.beta);           // §8.5
    record_tensions(c, s, k);
    if (series) observe(c, s, series, t, ref, qd, false);
    integrate(c, s, t);
  }
  write_metrics(c, s, out);
}

}  // namespace

void platform_rollout_batch(const PlatformModel& model, std::span<const ControllerModel> controllers,
                            std::span<const PlatformGains> gains, const Scenario& scenario,
                            std::span<PlatformMetrics> out, const EarlyStop& stop) {
  const int n = static_cast<int>(controllers.size());
  if (n == 0) return;
  if (n > kLanes || gains.size() != controllers.size() || out.size() < controllers.size())
    throw std::invalid_argument("platform_rollout_batch: 1..kLanes controllers, one gain set and one result each");
  if (!stop.bounds.empty() && (stop.bounds.size() != controllers.size() || !EarlyStop::qualifies(stop.metric)))
    throw std::invalid_argument("platform_rollout_batch: early stop needs one bound a controller, on itae, iae or ise");
  for (int l = 1; l < n; ++l)
    if (const char* field = lane_mismatch(controllers[0], controllers[l]))
      throw std::invalid_argument(std::string("platform_rollout_batch: lane ") + std::to_string(l) +
                                  " differs from lane 0 in " + field + " (only gains may differ between lanes)");
  if (n <= kLanes / 2) {  // a half-width kernel for small tails: same operations per lane, half the work
    PlatformLanes<kLanes / 2> state;
    platform_kernel<kLanes / 2>(model, controllers.data(), gains.data(), scenario, n, out.data(), state, nullptr, stop);
  } else {
    PlatformLanes<kLanes> state;
    platform_kernel<kLanes>(model, controllers.data(), gains.data(), scenario, n, out.data(), state, nullptr, stop);
  }
}

PlatformMetrics platform_rollout(const PlatformModel& model, const ControllerModel& controller,
                                 const PlatformGains& gains, const Scenario& scenario,
                                 std::vector<PlatformSample>* series) {
  PlatformMetrics m;
  if (series) series->reserve(series->size() + static_cast<std::size_t>(model.simulation.steps()) + 1);
  PlatformLanes<1> state;
  platform_kernel<1>(model, &controller, &gains, scenario, 1, &m, state, series, {});
  return m;
}

}  // namespace cdpr
