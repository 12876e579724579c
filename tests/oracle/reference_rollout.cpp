#include "oracle/reference_rollout.hpp"

#include <cmath>
#include <limits>

#include "controller/fuzzy_axis.hpp"
#include "plant/closed_form_four.hpp"

#include <deque>

namespace cdpr::oracle {
namespace {

bool finite(const PlantState& s) { return s.position.allFinite() && s.velocity.allFinite(); }

// model.md §6: ε_k into the metrics by the trapezoid rule; false (and diverged) at the first
// non-finite state or ε above the limit.
struct MetricSums {
  Metrics& m;
  double Ts;
  double sum_sq = 0.0, prev_eps = 0.0, prev_t = 0.0;

  bool sample(int k, double t, double eps, bool finite_state, double limit) {
    if (!finite_state || !(eps <= limit)) {
      m.diverged = true;
      m.diverged_at = t;
      return false;
    }
    if (k > 0) {
      m.itae += 0.5 * Ts * (prev_t * prev_eps + t * eps);
      m.iae += 0.5 * Ts * (prev_eps + eps);
      m.ise += 0.5 * Ts * (prev_eps * prev_eps + eps * eps);
    }
    sum_sq += eps * eps;
    m.mae = std::max(m.mae, eps);
    ++m.samples;
    prev_eps = eps;
    prev_t = t;
    return true;
  }
  double min_t = std::numeric_limits<double>::infinity(), max_t = -std::numeric_limits<double>::infinity();
  double max_change = 0.0;  // of the applied tensions (ideal: the force) between steps
  int infeasible = 0, steps_done = 0;

  void finish(bool cables) {
    m.rmse = m.samples > 0 ? std::sqrt(sum_sq / m.samples) : 0.0;
    m.max_tension_rate = max_change / Ts;
    if (cables && steps_done > 0) {
      m.min_tension = min_t;
      m.max_tension = max_t;
      m.infeasible_fraction = static_cast<double>(infeasible) / steps_done;
    }
  }
};

// F̂_n = φ_nᵀ z_n for each axis, then φ_n ← φ_n + Ts·Γ·σ_n·z_n (eq. 21 and 26). The compensator
// itself is the shared fuzzy_axis.hpp (tested on its own against fuzzy_basis in fuzzy_compensator_test).
Vec3 fuzzy_compensation(const ControllerModel& m, ControllerState& state, const Vec3& e, const Vec3& e_dot,
                        const Vec3& sigma) {
  const double gain = m.control_period * m.fuzzy.adaptation_rate;
  const double ea[3] = {e(0), e(1), e(2)}, eda[3] = {e_dot(0), e_dot(1), e_dot(2)};
  const double sa[3] = {sigma(0), sigma(1), sigma(2)};
  double* const phi[3] = {state.phi[0].data(), state.phi[1].data(), state.phi[2].data()};
  double f_hat[3];
  if (state.basis.recurrence)
    fuzzy_axes<1, true>(state.basis, ea, eda, sa, gain, phi, f_hat);
  else
    fuzzy_axes<1, false>(state.basis, ea, eda, sa, gain, phi, f_hat);
  return Vec3(f_hat[0], f_hat[1], f_hat[2]);
}

}  // namespace

void reset(const ControllerModel& model, ControllerState& state) {
  state.phi.fill(initial_weights(model.fuzzy));
  state.basis = membership_constants(model.fuzzy);
}

Vec3 control(const ControllerModel& m, ControllerState& state, const Reference& ref, const Vec3& position,
             const Vec3& velocity) {
  const Vec3 e = ref.position - position;      // e = P_d − P
  const Vec3 e_dot = ref.velocity - velocity;  // ė = Ṗ_d − Ṗ
  const Vec3 gravity_compensation(0.0, 0.0, m.nominal_mass * m.gravity);  // m̂ g e_z
  switch (m.type) {
    case ControllerType::pd:
      return m.pd.kp.cwiseProduct(e) + m.pd.kd.cwiseProduct(e_dot) + gravity_compensation;
    case ControllerType::synergetic:
    case ControllerType::afsc: {
      const Vec3 sigma = e_dot + m.v.cwiseProduct(e);  // eq. 10
      const Vec3 reaching = m.gain_convention == GainConvention::rate ? Vec3(m.w.cwiseProduct(sigma))
                                                                      : Vec3(sigma.cwiseQuotient(m.w));
      Vec3 tau = m.nominal_mass * (reaching + ref.acceleration + m.v.cwiseProduct(e_dot)) + gravity_compensation;
      if (m.type == ControllerType::afsc) tau += fuzzy_compensation(m, state, e, e_dot, sigma);  // eq. 21
      return tau;
    }
    case ControllerType::afsmc: {
      const SlidingModeOptions& o = m.sliding;
      const Vec3 s = e_dot + o.lambda.cwiseProduct(e);
      const Vec3 sat = (s / o.boundary_layer).cwiseMax(-1.0).cwiseMin(1.0);
      Vec3 tau = m.nominal_mass * (ref.acceleration + o.lambda.cwiseProduct(e_dot) + o.reaching_gain.cwiseProduct(s) +
                                   o.switching_gain.cwiseProduct(sat)) +
                 gravity_compensation;
      return tau + fuzzy_compensation(m, state, e, e_dot, s);
    }
  }
  return gravity_compensation;
}

Vec3 TruePlant::acceleration(const Vec3& force, double t) const {
  Vec3 total = force;
  if (disturbed) total += disturbance.at(t);
  Vec3 a = total / mass;
  a.z() -= gravity;
  return a;
}

void integrate_held_force(const TruePlant& plant, const Vec3& force, double t, double period, int substeps,
                          PlantState& state) {
  const double h = period / substeps;
  for (int s = 0; s < substeps; ++s) {
    const double t0 = t + s * h;
    const Vec3 p = state.position;
    const Vec3 v = state.velocity;
    const Vec3 k1p = v;
    const Vec3 k1v = plant.acceleration(force, t0);
    const Vec3 k2p = v + 0.5 * h * k1v;
    const Vec3 k2v = plant.acceleration(force, t0 + 0.5 * h);
    const Vec3 k3p = v + 0.5 * h * k2v;
    const Vec3 k3v = k2v;  // a(t0 + h/2) again: the stage state does not enter a
    const Vec3 k4p = v + h * k3v;
    const Vec3 k4v = plant.acceleration(force, t0 + h);
    state.position = p + (h / 6.0) * (k1p + 2.0 * k2p + 2.0 * k3p + k4p);
    state.velocity = v + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
  }
}

namespace {

// model.md §8, step by step as written there, in whole vectors: measurement, velocity estimate,
// control on the measured state, command on the measured geometry, delay, motor lag, applied force
// on the true geometry.
Metrics effects_rollout(const RolloutModel& model, const ControllerModel& controller, const Scenario& scenario,
                        TensionMethod method, std::vector<Sample>* series) {
  const SimulationOptions& sim = model.simulation;
  const SensingOptions& sense = model.sensing;
  const Frame& frame = model.frame;
  const int K = sim.steps(), N = frame.cables();
  const double Ts = sim.control_period;
  const bool cables = frame.actuation == Actuation::cables;
  const int NT = cables ? N : 3;

  TruePlant plant;
  plant.mass = scenario.mass_scale * frame.mass;
  plant.gravity = frame.gravity;
  plant.disturbed = scenario.disturbed;
  plant.disturbance = scenario.disturbance;

  // T_h: the distribution of m̂ g e_z at P(0) (ideal: τ_h).
  const Vec3 hover_force(0.0, 0.0, frame.mass * frame.gravity);
  Eigen::VectorXd hover(NT);
  CableGeometry geometry;
  TensionDistribution tension;
  if (cables) {
    cable_geometry(frame, model.initial_state.position, geometry);
    tension_distribution(geometry.structure, hover_force, frame.tension_min, frame.tension_max, tension, method);
    for (int i = 0; i < N; ++i) hover(i) = tension.tensions(i);
  } else {
    hover = hover_force;
  }
  const double alpha = sense.velocity_cutoff ? 1.0 - std::exp(-2.0 * 3.14159265358979323846 * *sense.velocity_cutoff * Ts) : 0.0;
  const double beta = frame.motor.time_constant > 0 ? 1.0 - std::exp(-Ts / frame.motor.time_constant) : 0.0;
  const double sv = sense.velocity == VelocityEstimate::exact ? sense.velocity_noise : 0.0;

  ControllerState cs;
  reset(controller, cs);
  PlantState x = model.initial_state;
  DualStart start;  // N ≥ 5: each step warm-starts from the last, as every rollout does
  Vec3 Pm_prev = Vec3::Zero(), Vh = Vec3::Zero();
  std::deque<Eigen::VectorXd> commands;  // T^c_0 … T^c_k
  Eigen::VectorXd applied_prev = hover;   // T^a_{−1} = T_h
  Metrics m;
  MetricSums metrics{m, Ts};
  double &min_t = metrics.min_t, &max_t = metrics.max_t, &max_change = metrics.max_change;
  int &infeasible = metrics.infeasible, &steps_done = metrics.steps_done;
  for (int k = 0; k <= K; ++k) {
    const double t = k * Ts;
    const Reference ref = model.trajectory.at(t);
    if (!metrics.sample(k, t, (ref.position - x.position).norm(), finite(x), sim.divergence_limit)) break;
    if (k == K) {
      if (series) series->push_back(Sample{t, x.position, ref.position, TensionVector(), false});
      break;
    }
    // 1. Measurement. 2. Velocity estimate.
    double z[6] = {};
    if (sense.noisy()) sensor_noise(scenario.noise_seed, k, z);
    Vec3 Pm, Vm;
    for (int i = 0; i < 3; ++i) {
      const double noisy = sense.position_noise > 0 ? x.position(i) + sense.position_noise * z[i] : x.position(i);
      Pm(i) = sense.position_resolution > 0
                  ? sense.position_resolution * std::round(noisy / sense.position_resolution)
                  : noisy;
    }
    if (k == 0) Pm_prev = Pm;
    for (int i = 0; i < 3; ++i)
      Vm(i) = sense.velocity == VelocityEstimate::difference
                  ? (Pm(i) - Pm_prev(i)) / Ts
                  : (sense.noisy() ? x.velocity(i) + sv * z[3 + i] : x.velocity(i));
    if (k == 0) Vh = Vm;
    if (sense.velocity_cutoff) Vh = Vh + alpha * (Vm - Vh);
    else Vh = Vm;
    Pm_prev = Pm;
    // 3. Control on the measured state; the command on the measured geometry.
    const Vec3 tau = control(controller, cs, ref, Pm, Vh);
    Eigen::VectorXd command(NT);
    bool step_infeasible = false;
    if (cables) {
      cable_geometry(frame, Pm, geometry);
      tension_distribution(geometry.structure, tau, frame.tension_min, frame.tension_max, tension, method, &start);
      for (int i = 0; i < N; ++i) command(i) = tension.tensions(i);
      step_infeasible = !tension.feasible;
      if (step_infeasible) ++infeasible;
    } else {
      command = tau;
    }
    // 4. Delay. 5. Motor lag.
    commands.push_back(command);
    const int d = sim.delay_steps;
    const Eigen::VectorXd reaching = k >= d ? commands[static_cast<std::size_t>(k - d)] : hover;
    Eigen::VectorXd applied(NT);
    for (int i = 0; i < NT; ++i)
      applied(i) = frame.motor.time_constant > 0 ? applied_prev(i) + beta * (reaching(i) - applied_prev(i)) : reaching(i);
    if (k > 0) max_change = std::max(max_change, (applied - applied_prev).cwiseAbs().maxCoeff());
    applied_prev = applied;
    // 6. The applied force on the true geometry.
    Vec3 force;
    if (cables) {
      min_t = std::min(min_t, applied.minCoeff());
      max_t = std::max(max_t, applied.maxCoeff());
      cable_geometry(frame, x.position, geometry);
      double T[kMaxCables], F[3];
      for (int i = 0; i < N; ++i) T[i] = applied(i);
      if (N == 4) {
        double u[4][3], T4[4] = {T[0], T[1], T[2], T[3]};
        for (int i = 0; i < 4; ++i)
          for (int c = 0; c < 3; ++c) u[i][c] = geometry.jacobian(i, c);
        four_cable_force(u, T4, F);
      } else {
        applied_force(geometry, T, N, F);
      }
      force = Vec3(F[0], F[1], F[2]);
    } else {
      force = applied;
    }
    if (series) {
      TensionVector shown = cables ? TensionVector(applied) : TensionVector();
      series->push_back(Sample{t, x.position, ref.position, shown, cables && step_infeasible});
    }
    integrate_held_force(plant, force, t, Ts, sim.substeps, x);
    ++steps_done;
  }
  metrics.finish(cables);
  return m;
}

}  // namespace

Metrics reference_rollout(const RolloutModel& model, const ControllerModel& controller, const Scenario& scenario,
                          TensionMethod method, std::vector<Sample>* series) {
  if (model.effects()) return effects_rollout(model, controller, scenario, method, series);
  const SimulationOptions& sim = model.simulation;
  const Frame& frame = model.frame;
  const int K = sim.steps();
  const double Ts = sim.control_period;
  const bool cables = frame.actuation == Actuation::cables;

  TruePlant plant;
  plant.mass = scenario.mass_scale * frame.mass;
  plant.gravity = frame.gravity;
  plant.disturbed = scenario.disturbed;
  plant.disturbance = scenario.disturbance;

  ControllerState cs;
  CableGeometry geometry;
  TensionDistribution tension;
  DualStart start;  // N ≥ 5: each step warm-starts from the last, as every rollout does
  reset(controller, cs);
  PlantState x = model.initial_state;
  Metrics m;
  MetricSums metrics{m, Ts};
  double &min_t = metrics.min_t, &max_t = metrics.max_t, &max_change = metrics.max_change;
  int &infeasible = metrics.infeasible, &steps_done = metrics.steps_done;
  Eigen::VectorXd applied_prev;

  for (int k = 0; k <= K; ++k) {
    const double t = k * Ts;
    const Reference ref = model.trajectory.at(t);
    if (!metrics.sample(k, t, (ref.position - x.position).norm(), finite(x), sim.divergence_limit)) break;
    if (k == K) {
      if (series) series->push_back(Sample{t, x.position, ref.position, TensionVector(), false});
      break;
    }
    const Vec3 tau = control(controller, cs, ref, x.position, x.velocity);
    Vec3 force = tau;
    if (cables) {
      cable_geometry(frame, x.position, geometry);
      tension_distribution(geometry.structure, tau, frame.tension_min, frame.tension_max, tension, method, &start);
      force = tension.force;
      min_t = std::min(min_t, tension.tensions.minCoeff());
      max_t = std::max(max_t, tension.tensions.maxCoeff());
      if (!tension.feasible) ++infeasible;
    }
    if (series)
      series->push_back(Sample{t, x.position, ref.position, cables ? tension.tensions : TensionVector(),
                               cables && !tension.feasible});
    // The applied tensions (ideal: the force), for max_tension_rate.
    const Eigen::VectorXd applied = cables ? Eigen::VectorXd(tension.tensions) : Eigen::VectorXd(force);
    if (k > 0) max_change = std::max(max_change, (applied - applied_prev).cwiseAbs().maxCoeff());
    applied_prev = applied;
    integrate_held_force(plant, force, t, Ts, sim.substeps, x);  // F_k held over [t_k, t_{k+1})
    ++steps_done;
  }
  metrics.finish(cables);
  return m;
}

}  // namespace cdpr::oracle
