#pragma once
// model.md §3–§6: one closed-loop rollout — digital controller at t_k = k·Ts, tension distribution,
// zero-order hold, RK4 plant — and its metrics.
#include <string>
#include <vector>

#include "controller/controller.hpp"
#include "plant/dynamics.hpp"
#include "plant/tension_distribution.hpp"
#include "rollout/metrics.hpp"
#include "rollout/trajectory.hpp"

namespace cdpr {

struct SimulationOptions {
  double duration = 20.0;          // D [s]: one lap of the paper's circle
  double control_period = 0.001;   // Ts [s]
  int substeps = 1;                // S RK4 steps of Ts/S per control period
  double divergence_limit = 10.0;  // ε above this [m] stops the rollout as diverged

  /// K = round(D / Ts) control steps; samples k = 0..K.
  int steps() const;
};

/// One rollout's conditions beyond the model: true mass and external disturbance (model.md §2).
struct Scenario {
  std::string name = "nominal";
  double mass_scale = 1.0;  // m / m̂
  bool disturbed = false;
  SinusoidDisturbance disturbance;
};

/// Everything a rollout needs that does not change from one candidate or scenario to the next.
struct RolloutModel {
  Frame frame;
  Trajectory trajectory;
  PlantState initial_state;  // P(0), Ṗ(0)
  SimulationOptions simulation;
};

/// One sample of the time series: t_k, P_k, P_d(t_k), and the tensions applied over [t_k, t_{k+1})
/// (empty at k = K and under ideal actuation).
struct Sample {
  double t = 0;
  Vec3 position, reference;
  TensionVector tensions;
  bool infeasible = false;
};

/// Per-rollout mutable state, allocated once and reused: fuzzy weights, cable geometry, tensions.
struct RolloutWorkspace {
  ControllerState controller;
  CableGeometry geometry;
  TensionDistribution tension;
};

/// Runs one rollout. `controller` must be bound to the model (nominal mass, gravity, Ts: see
/// bind_controller). With `series` non-null, appends one Sample per k (this allocates; the metric-only
/// path does not). Never throws for a diverging plant: that is reported in Metrics.
Metrics rollout(const RolloutModel& model, const ControllerModel& controller, const Scenario& scenario,
                RolloutWorkspace& workspace, std::vector<Sample>* series = nullptr);

/// Copies the model's nominal mass, gravity and control period into the controller.
void bind_controller(const RolloutModel& model, ControllerModel& controller);

}  // namespace cdpr
