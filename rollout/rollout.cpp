#include "rollout/rollout.hpp"

#include <cmath>
#include <limits>

namespace cdpr {
namespace {

bool finite(const PlantState& s) { return s.position.allFinite() && s.velocity.allFinite(); }

}  // namespace

int SimulationOptions::steps() const { return static_cast<int>(std::llround(duration / control_period)); }

void bind_controller(const RolloutModel& model, ControllerModel& controller) {
  controller.nominal_mass = model.frame.mass;
  controller.gravity = model.frame.gravity;
  controller.control_period = model.simulation.control_period;
}

Metrics rollout(const RolloutModel& model, const ControllerModel& controller, const Scenario& scenario,
                RolloutWorkspace& ws, std::vector<Sample>* series) {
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

  reset(controller, ws.controller);
  PlantState x = model.initial_state;
  Metrics m;
  double min_t = std::numeric_limits<double>::infinity(), max_t = -min_t;
  int infeasible = 0, steps_done = 0;
  double sum_sq = 0.0;
  double prev_eps = 0.0, prev_t = 0.0;

  for (int k = 0; k <= K; ++k) {
    const double t = k * Ts;
    const Reference ref = model.trajectory.at(t);
    const double eps = (ref.position - x.position).norm();  // ε_k
    if (!finite(x) || !(eps <= sim.divergence_limit)) {
      m.diverged = true;
      m.diverged_at = t;
      break;
    }
    // model.md §6: trapezoid rule between samples k−1 and k.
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

    if (k == K) {
      if (series) series->push_back(Sample{t, x.position, ref.position, TensionVector(), false});
      break;
    }
    const Vec3 tau = control(controller, ws.controller, ref, x.position, x.velocity);
    Vec3 force = tau;
    if (cables) {
      cable_geometry(frame, x.position, ws.geometry);
      tension_distribution(ws.geometry.structure, tau, frame.tension_min, frame.tension_max, ws.tension);
      force = ws.tension.force;
      min_t = std::min(min_t, ws.tension.tensions.minCoeff());
      max_t = std::max(max_t, ws.tension.tensions.maxCoeff());
      if (!ws.tension.feasible) ++infeasible;
    }
    if (series)
      series->push_back(Sample{t, x.position, ref.position, cables ? ws.tension.tensions : TensionVector(),
                               cables && !ws.tension.feasible});
    integrate_held_force(plant, force, t, Ts, sim.substeps, x);  // F_k held over [t_k, t_{k+1})
    ++steps_done;
  }
  m.rmse = m.samples > 0 ? std::sqrt(sum_sq / m.samples) : 0.0;
  if (cables && steps_done > 0) {
    m.min_tension = min_t;
    m.max_tension = max_t;
    m.infeasible_fraction = static_cast<double>(infeasible) / steps_done;
  }
  return m;
}

}  // namespace cdpr
