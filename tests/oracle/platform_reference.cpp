// model.md §9's closed loop written a second time, for tests only: one candidate, Eigen vectors and
// whole-vector operations, the tensions by wrench_distribution() (see platform_reference.hpp).
#include "oracle/platform_reference.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <deque>
#include <limits>

#include "controller/fuzzy_axis.hpp"
#include "plant/sensing.hpp"
#include "plant/tension_distribution.hpp"

namespace cdpr::oracle {

namespace {

// The per-step state of the loop beyond the plant's: φ on six axes and the metrics' running sums.
struct LoopState {
  double phi[6][kRules];
  double itae = 0, iae = 0, ise = 0, sumsq = 0, mae = 0, prev_eps = 0;
  double itae_o = 0, iae_o = 0, sumsq_o = 0, mae_o = 0, prev_theta = 0;
  double tmin = std::numeric_limits<double>::infinity(), tmax = -std::numeric_limits<double>::infinity();
  double max_dT = 0;
  int infeasible = 0, steps = 0, samples = 0;
};

// §9, Errors: e = [P_d − P ; Log(R_d Rᵀ)], ė = [Ṗ_d − Ṗ ; ω_d − ω].
struct Errors {
  double e[6], e_dot[6];
  double eps, theta;
};

Errors errors_of(const Reference& ref, const Quat& qd, const Vec3& omega_d, const PlatformState& x) {
  Errors r;
  const Vec3 eR = orientation_error(qd, x.orientation);
  for (int a = 0; a < 3; ++a) {
    r.e[a] = ref.position(a) - x.position(a);
    r.e[3 + a] = eR(a);
    r.e_dot[a] = ref.velocity(a) - x.velocity(a);
    r.e_dot[3 + a] = omega_d(a) - x.angular_velocity(a);
  }
  r.eps = norm3(Vec3(r.e[0], r.e[1], r.e[2]));
  r.theta = norm3(eR);
  return r;
}

// F̂ on the six axes (eq. 18, 21, 26), axes 0–2 then 3–5 through the kernel's three-axis compensator
// (controller/fuzzy_axis.hpp).
void fuzzy_six(const MembershipConstants& basis, const Errors& err, const double (&sigma)[6], double gain,
               double (&phi_all)[6][kRules], double (&f)[6]) {
  for (int half = 0; half < 2; ++half) {
    const double e[3] = {err.e[3 * half], err.e[3 * half + 1], err.e[3 * half + 2]};
    const double ed[3] = {err.e_dot[3 * half], err.e_dot[3 * half + 1], err.e_dot[3 * half + 2]};
    const double sg[3] = {sigma[3 * half], sigma[3 * half + 1], sigma[3 * half + 2]};
    double* const phi[3] = {phi_all[3 * half], phi_all[3 * half + 1], phi_all[3 * half + 2]};
    double out[3];
    if (basis.recurrence) fuzzy_axes<1, true>(basis, e, ed, sg, gain, phi, out);
    else fuzzy_axes<1, false>(basis, e, ed, sg, gain, phi, out);
    for (int n = 0; n < 3; ++n) f[3 * half + n] = out[n];
  }
}

// §9, Controllers: the wrench command. Each law of §3 per axis (controller/laws.hpp) with m̂ = 1 and
// no gravity gives the acceleration command a_n (a force law, PD, gives a force or moment); then
// τ = [m̂ (a_{1:3} + g e_z) ; Î_w a_{4:6} + ω × (Î_w ω)] + F̂, the fuzzy F̂ adapting on σ_n.
template <class Law>
Vec6 wrench_command(const ControllerModel& c, const PlatformGains& k, const Errors& err, const double (&acc)[6],
                    const Mat3& R, const Mat3& Ib, const Vec3& omega, const MembershipConstants& basis, LoopState& s) {
  const LawConstants unit{1.0, c.gain_convention == GainConvention::rate};  // m̂ = 1: τ_n is a_n
  double a[6], sigma[6] = {};
  for (int half = 0; half < 2; ++half) {  // the law's three-axis gain layout, translation then rotation
    double g[kLawGainSlots][3][1] = {};
    for (int slot = 0; slot < Law::slots; ++slot)
      for (int ax = 0; ax < 3; ++ax) g[slot][ax][0] = k.slots[slot][3 * half + ax];
    for (int ax = 0; ax < 3; ++ax) {
      const int n = 3 * half + ax;
      a[n] = Law::template tau<1>(g, ax, 0, unit, err.e[n], err.e_dot[n], acc[n], 0.0, sigma[n]);
    }
  }
  const double mhat = c.nominal_mass;
  // Î_w x = R (Î_b (Rᵀ x)), Î_w = R Î_b Rᵀ
  auto Iw = [&](const Vec3& x) { return rotate(R, rotate(Ib, rotate_back(R, x))); };
  const Vec3 gyro = cross(omega, Iw(omega));
  Vec6 tau;
  if constexpr (Law::force_law) {  // §9: PD's translational part as §3, its rotational part kp e_R + kd ė_R + ω × Î_w ω
    tau << a[0], a[1], a[2] + mhat * c.gravity, Vec3(a[3], a[4], a[5]) + gyro;
  } else {
    tau.head<3>() = mhat * Vec3(a[0], a[1], a[2] + c.gravity);
    tau.tail<3>() = Iw(Vec3(a[3], a[4], a[5])) + gyro;
  }
  if constexpr (Law::adaptive) {
    double f[6];
    fuzzy_six(basis, err, sigma, c.control_period * c.fuzzy.adaptation_rate, s.phi, f);
    for (int n = 0; n < 6; ++n) tau(n) += f[n];
  }
  return tau;
}

// §6 with §9's orientation metrics: the trapezoid sums at t_k.
void score(LoopState& s, const Errors& r, int k, double t, double prev_t, double Ts) {
  if (k > 0) {
    const double tp = prev_t;  // t_{k−1} as the kernel keeps it
    s.itae += 0.5 * Ts * (tp * s.prev_eps + t * r.eps), s.iae += 0.5 * Ts * (s.prev_eps + r.eps);
    s.ise += 0.5 * Ts * (s.prev_eps * s.prev_eps + r.eps * r.eps);
    s.itae_o += 0.5 * Ts * (tp * s.prev_theta + t * r.theta), s.iae_o += 0.5 * Ts * (s.prev_theta + r.theta);
  }
  s.sumsq += r.eps * r.eps, s.sumsq_o += r.theta * r.theta;
  s.mae = std::max(s.mae, r.eps), s.mae_o = std::max(s.mae_o, r.theta);
  s.prev_eps = r.eps, s.prev_theta = r.theta;
  ++s.samples;
}

// §8.1–§8.2 with §9, Sensing: the measured pose and rates, kept step to step.
struct Measured {
  Vec3 position, previous_position, velocity, angular_velocity;  // P̃, P̃_{k−1}, V̂, ω̂
  Quat orientation, previous_orientation;                       // q̃, q̃_{k−1}
};

// P̃_k = Q(P_k + n_k), q̃_k = Exp(n_θ) ⊗ q_k; Ṽ_k, ω̃_k exact (Ṗ + n', ω) or differenced (P̃, Log(R̃_k R̃_{k−1}ᵀ)
// over Ts), then low-passed; the errors the controller sees.
Errors measure(const SensingOptions& sense, std::uint64_t seed, int k, double Ts, const Reference& ref, const Quat& qd,
               const Vec3& omega_d, const PlatformState& x, Measured& m) {
  double z[9] = {};
  if (sense.noisy()) platform_sensor_noise(seed, k, z);
  const bool differencing = sense.velocity == VelocityEstimate::difference;
  const double sv = differencing ? 0.0 : sense.velocity_noise;
  const Vec3 np = sense.position_noise * Vec3(z[0], z[1], z[2]), nv = sv * Vec3(z[6], z[7], z[8]);
  Vec3 P;
  for (int a = 0; a < 3; ++a)
    P(a) = quantise(sense.noisy() ? x.position(a) + np(a) : x.position(a), sense.position_resolution);
  const Quat q = quaternion_product(quaternion_exp(sense.orientation_noise * Vec3(z[3], z[4], z[5])), x.orientation);
  if (k == 0) m.previous_position = P, m.previous_orientation = q;
  const Vec3 V = differencing ? Vec3((P - m.previous_position) / Ts)
                              : Vec3(sense.noisy() ? Vec3(x.velocity + nv) : x.velocity);
  const Vec3 W = differencing ? Vec3(orientation_error(q, m.previous_orientation) / Ts) : x.angular_velocity;
  if (sense.velocity_cutoff) {
    const double alpha = lowpass_alpha(*sense.velocity_cutoff, Ts);
    for (int a = 0; a < 3; ++a) {
      m.velocity(a) = first_order_step(k > 0 ? m.velocity(a) : V(a), V(a), alpha);
      m.angular_velocity(a) = first_order_step(k > 0 ? m.angular_velocity(a) : W(a), W(a), alpha);
    }
  } else {
    m.velocity = V, m.angular_velocity = W;
  }
  m.position = m.previous_position = P;
  m.orientation = m.previous_orientation = q;
  PlatformState seen = x;
  seen.position = P, seen.orientation = q, seen.velocity = m.velocity, seen.angular_velocity = m.angular_velocity;
  return errors_of(ref, qd, omega_d, seen);
}

bool finite(const PlatformState& x) {
  return x.position.allFinite() && x.orientation.allFinite() && x.velocity.allFinite() &&
         x.angular_velocity.allFinite();
}

}  // namespace

PlatformMetrics platform_reference_rollout(const PlatformModel& model, const ControllerModel& controller,
                                 const PlatformGains& gains, const Scenario& scenario,
                                 std::vector<PlatformSample>* series) {
  const double mass_scale = scenario.mass_scale;
  const Frame& frame = model.frame;
  const SimulationOptions& sim = model.simulation;
  const int K = sim.steps(), S = sim.substeps, N = frame.cables();
  const double Ts = sim.control_period, h = Ts / S;
  const RigidBody body{mass_scale * frame.mass, mass_scale * model.platform.inertia, frame.gravity};
  const double radius = model.platform.radius();
  const MembershipConstants basis = membership_constants(controller.fuzzy);
  const RuleVector phi0 = initial_weights(controller.fuzzy);
  LoopState s;
  for (auto& axis : s.phi)
    for (int r = 0; r < kRules; ++r) axis[r] = phi0[r];
  PlatformState x = model.initial_state;
  x.orientation /= norm4(x.orientation);
  double prev_t = 0.0;
  WrenchMatrix W;
  WrenchDistribution dist;
  WrenchStart start;  // the 6-D dual Newton method's warm start, step to step
  // §8.4–§8.5: the commands on their way (T^c_{k−d} … T^c_k), the hover command before the first, and
  // the applied tensions T^a, T^a_{−1} = T_h.
  const bool cables = frame.actuation == Actuation::cables;  // else ideal: the wrench command acts itself
  Vec6 hover_wrench = Vec6::Zero();
  hover_wrench(2) = frame.mass * frame.gravity;
  TensionVector hover = hover_wrench;  // τ_h (ideal) or T_h
  if (cables) {
    wrench_matrix(frame, model.platform, x.position, rotation_matrix(x.orientation), W);
    wrench_distribution(W, hover_wrench, frame.tension_min, frame.tension_max, radius, dist);
    hover = dist.tensions;
  }
  const int NT = cables ? N : 6;
  std::deque<TensionVector> on_the_way;
  TensionVector applied = hover;
  const double tm = frame.motor.time_constant, beta = tm > 0 ? 1.0 - std::exp(-Ts / tm) : 0.0;
  double Tprev[kMaxCables] = {};
  const bool sensing = model.sensing.active();
  Measured seen_state;
  PlatformMetrics out;
  for (int k = 0; k <= K; ++k) {
    const double t = k * Ts;
    const Reference ref = model.trajectory.at(t);
    Mat3 Rd;
    Vec3 omega_d, omega_dot_d;
    model.orientation.at(t, Rd, omega_d, omega_dot_d);
    const Errors err = errors_of(ref, quaternion_of(Rd), omega_d, x);
    if (!finite(x) || !std::isfinite(err.theta) || !(err.eps <= sim.divergence_limit)) {  // (θ: q overflowed to 0)
      out.position.diverged = true;
      out.position.diverged_at = t;
      break;
    }
    score(s, err, k, t, prev_t, Ts);
    prev_t = t;
    auto record = [&](bool last) {
      if (!series) return;
      PlatformSample p{t, x.position, ref.position, x.orientation, quaternion_of(Rd), err.theta,
                       last || !cables ? TensionVector() : applied, !last && !dist.feasible};
      series->push_back(p);
    };
    if (k == K) {
      record(true);
      break;
    }
    // §9: the wrench command on the measured pose (§8: the true one without sensing), then its tensions.
    const Errors seen = sensing ? measure(model.sensing, scenario.noise_seed, k, Ts, ref, quaternion_of(Rd), omega_d, x, seen_state)
                                : err;
    const Vec3 P = sensing ? seen_state.position : x.position;
    const Vec3 omega = sensing ? seen_state.angular_velocity : x.angular_velocity;
    const Mat3 R = rotation_matrix(sensing ? seen_state.orientation : x.orientation);
    const double acc[6] = {ref.acceleration(0), ref.acceleration(1), ref.acceleration(2),
                           omega_dot_d(0),      omega_dot_d(1),      omega_dot_d(2)};
    Vec6 tau;
    with_control_law(controller.type, [&]<class Law>() {
      tau = wrench_command<Law>(controller, gains, seen, acc, R, model.platform.inertia, omega, basis, s);
    });
    if (cables) {
      wrench_matrix(frame, model.platform, P, R, W);
      wrench_distribution(W, tau, frame.tension_min, frame.tension_max, radius, dist, &start);
    } else {
      dist.tensions = tau, dist.feasible = true;
    }
    s.infeasible += dist.feasible ? 0 : 1;
    on_the_way.push_back(dist.tensions);
    TensionVector reaching = hover;
    if (static_cast<int>(on_the_way.size()) > sim.delay_steps) reaching = on_the_way.front(), on_the_way.pop_front();
    for (int i = 0; i < NT; ++i) applied(i) = tm > 0 ? first_order_step(applied(i), reaching(i), beta) : reaching(i);
    for (int i = 0; i < NT; ++i) {
      const double T = applied(i);
      if (cables) s.tmin = std::min(s.tmin, T), s.tmax = std::max(s.tmax, T);
      if (k > 0) s.max_dT = std::max(s.max_dT, std::abs(T - Tprev[i]));
      Tprev[i] = T;
    }
    record(false);
    // §9, Integration: the tensions held, the wrench recomputed at every stage.
    for (int sub = 0; sub < S; ++sub) {
      StepLoads loads;  // §9: D(t) and D_n(t) at the substep's RK4 stage times t0, t0 + h/2, t0 + h
      if (scenario.disturbed) {
        const double t0 = t + sub * h, at[3] = {t0, t0 + 0.5 * h, t0 + h};
        for (int j = 0; j < 3; ++j)
          loads.force[j] = scenario.disturbance.at(at[j]), loads.moment[j] = scenario.disturbance.moment_at(at[j]);
      }
      if (cables) platform_rk4_step(frame, model.platform, body, Tprev, loads, h, x);
      else platform_rk4_step(body, Vec6(applied), loads, h, x);  // §9: ideal actuation holds the wrench
    }
    ++s.steps;
  }
  Metrics& m = out.position;
  m.itae = s.itae, m.iae = s.iae, m.ise = s.ise, m.mae = s.mae, m.samples = s.samples;
  m.rmse = s.samples > 0 ? std::sqrt(s.sumsq / s.samples) : 0.0;
  m.max_tension_rate = s.max_dT / Ts;
  if (cables && s.steps > 0) {
    m.min_tension = s.tmin, m.max_tension = s.tmax;
    m.infeasible_fraction = static_cast<double>(s.infeasible) / s.steps;
  }
  out.itae_orientation = s.itae_o, out.iae_orientation = s.iae_o, out.mae_orientation = s.mae_o;
  out.rmse_orientation = s.samples > 0 ? std::sqrt(s.sumsq_o / s.samples) : 0.0;
  return out;
}

}  // namespace cdpr::oracle
