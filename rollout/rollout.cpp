#include "rollout/rollout.hpp"

#include <cmath>
#include <cstdio>

namespace cdpr {

int SimulationOptions::steps() const { return static_cast<int>(std::llround(duration / control_period)); }

std::optional<FieldError> SimulationOptions::validate() const {
  if (!(duration > 0)) return FieldError{"duration", "a number > 0", {duration}, ""};
  if (!(control_period > 0)) return FieldError{"control_period", "a number > 0", {control_period}, ""};
  if (substeps < 1 || substeps > 1000)
    return FieldError{"substeps", "an integer from 1 to 1000", {static_cast<double>(substeps)}, ""};
  if (!(divergence_limit > 0)) return FieldError{"divergence_limit", "a number > 0", {divergence_limit}, ""};
  if (delay_steps < 0 || delay_steps > kMaxDelaySteps)
    return FieldError{"delay_steps", "an integer from 0 to " + std::to_string(kMaxDelaySteps), {static_cast<double>(delay_steps)}, ""};
  const double K = std::round(duration / control_period);  // as a double: the ratio may exceed int
  if (K > static_cast<double>(kMaxSteps)) {
    // (duration 1e308 makes K infinite, which JSON would print as null: say the ratio instead)
    char text[96] = "";
    if (!std::isfinite(K)) std::snprintf(text, sizeof text, "%.17g / %.17g, more than 1.8e308", duration, control_period);
    return FieldError{"", "at most " + std::to_string(kMaxSteps) + " control steps (duration / control_period)", {K}, text};
  }
  if (K < 1)
    return FieldError{"", "at least one control step (duration >= control_period / 2)", {duration / control_period}, ""};
  return std::nullopt;
}

void bind_controller(const RolloutModel& model, ControllerModel& controller) {
  controller.nominal_mass = model.frame.mass;
  controller.gravity = model.frame.gravity;
  controller.control_period = model.simulation.control_period;
}

ScenarioTables make_tables(const RolloutModel& model, const Scenario& scenario) {
  ScenarioTables t;
  const SimulationOptions& sim = model.simulation;
  t.steps = sim.steps();
  t.mass = scenario.mass_scale * model.frame.mass;
  t.reference.resize(static_cast<std::size_t>(t.steps + 1) * 9);
  for (int k = 0; k <= t.steps; ++k) {
    const Reference r = model.trajectory.at(k * sim.control_period);
    double* out = &t.reference[static_cast<std::size_t>(k) * 9];
    for (int i = 0; i < 3; ++i) out[i] = r.position(i), out[3 + i] = r.velocity(i), out[6 + i] = r.acceleration(i);
  }
  // §8.4–§8.5: the hover command, the tension distribution of m̂ g e_z at P(0) (ideal: τ_h itself).
  const Vec3 hover_force(0.0, 0.0, model.frame.mass * model.frame.gravity);
  if (model.frame.actuation == Actuation::cables) {
    CableGeometry g;
    TensionDistribution d;
    cable_geometry(model.frame, model.initial_state.position, g);
    tension_distribution(g.structure, hover_force, model.frame.tension_min, model.frame.tension_max, d);
    t.hover.assign(d.tensions.data(), d.tensions.data() + d.tensions.size());
  } else {
    t.hover = {hover_force.x(), hover_force.y(), hover_force.z()};
  }
  // §8: one noise realisation per scenario, shared by every candidate (common random numbers).
  const SensingOptions& sense = model.sensing;
  if (sense.noisy()) {
    t.noise.resize(static_cast<std::size_t>(t.steps) * 6);
    const double sv = sense.velocity == VelocityEstimate::exact ? sense.velocity_noise : 0.0;
    for (int k = 0; k < t.steps; ++k) {
      double z[6];
      sensor_noise(scenario.noise_seed, k, z);
      double* out = &t.noise[static_cast<std::size_t>(k) * 6];
      for (int i = 0; i < 3; ++i) out[i] = sense.position_noise * z[i], out[3 + i] = sv * z[3 + i];
    }
  }
  if (!scenario.disturbed) return t;
  const int S = sim.substeps;
  t.disturbance.resize(static_cast<std::size_t>(t.steps) * S * 9);
  const double h = sim.control_period / S;
  for (int k = 0; k < t.steps; ++k) {
    const double tk = k * sim.control_period;  // the same stage times integrate_held_force uses
    for (int s = 0; s < S; ++s) {
      const double t0 = tk + s * h;
      const Vec3 d[3] = {scenario.disturbance.at(t0), scenario.disturbance.at(t0 + 0.5 * h),
                         scenario.disturbance.at(t0 + h)};
      double* out = &t.disturbance[(static_cast<std::size_t>(k) * S + s) * 9];
      for (int st = 0; st < 3; ++st)
        for (int i = 0; i < 3; ++i) out[3 * st + i] = d[st](i);
    }
  }
  return t;
}

}  // namespace cdpr
