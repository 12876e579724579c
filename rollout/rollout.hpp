#pragma once
// model.md §3–§6: the closed loop — digital controller at t_k = k·Ts, tension distribution,
// zero-order hold, RK4 plant — and its metrics, written once (rollout/closed_loop.cpp): up to kLanes
// candidates of one scenario in lockstep, structure-of-arrays, so the compiler vectorises across
// candidates. A single rollout is the one-lane case, with an observer that records the time series.
// Each formula is one inline function on plain doubles (controller/controller.hpp,
// controller/fuzzy_axis.hpp, plant/dynamics.hpp, plant/sensing.hpp, plant/closed_form_four.hpp) that
// every lane calls; the real-robot effects of model.md §8 too. The kernel is a short loop of named
// stages over the lanes — score (§6), measure (§8.1–2), control (the law's policy, controller/laws.hpp),
// command (tension distribution), delay and motor_lag (§8.4–5, only with effects), apply, record_tensions,
// integrate (§2, §4) — so a stage is read next to its equation and an effect is one more stage.
// The independent slow path that tests compare against is tests/oracle/reference_rollout.hpp.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "controller/controller.hpp"
#include "plant/dynamics.hpp"
#include "plant/sensing.hpp"
#include "plant/tension_distribution.hpp"
#include "rollout/metrics.hpp"
#include "rollout/trajectory.hpp"

namespace cdpr {

/// Largest number of control steps K one rollout may have.
inline constexpr long long kMaxSteps = 10'000'000;
/// Largest actuation delay in control periods (each lane keeps d + 1 commands).
inline constexpr int kMaxDelaySteps = 1000;

struct SimulationOptions {
  double duration = 20.0;          // D [s]: one lap of the paper's circle
  double control_period = 0.001;   // Ts [s]
  int substeps = 1;                // S RK4 steps of Ts/S per control period
  double divergence_limit = 10.0;  // ε above this [m] stops the rollout as diverged
  int delay_steps = 0;             // d (model.md §8.4): control periods between measurement and actuation

  /// K = round(D / Ts) control steps; samples k = 0..K.
  int steps() const;

  /// The first broken rule: D > 0, Ts > 0, 1 ≤ S ≤ 1000, limit > 0, 0 ≤ d ≤ kMaxDelaySteps, and 1 ≤ K ≤ kMaxSteps
  /// (field "" for K: it is duration and control_period together).
  std::optional<FieldError> validate() const;
};

/// One rollout's conditions beyond the model: true mass and external disturbance (model.md §2).
struct Scenario {
  std::string name = "nominal";
  double mass_scale = 1.0;  // m / m̂
  bool disturbed = false;
  SinusoidDisturbance disturbance;
  std::uint64_t noise_seed = 1;  // model.md §8: this scenario's sensor noise realisation (plant/sensing.hpp)
};

/// Everything a rollout needs that does not change from one candidate or scenario to the next.
struct RolloutModel {
  Frame frame;
  Trajectory trajectory;
  PlantState initial_state;  // P(0), Ṗ(0)
  SimulationOptions simulation;
  SensingOptions sensing;  // model.md §8.1–§8.2; off by default

  /// Whether any real-robot effect of model.md §8 is on (else the loop is exactly §3–§6).
  bool effects() const {
    return sensing.active() || simulation.delay_steps > 0 || frame.motor.time_constant > 0;
  }
};

/// One sample of the time series: t_k, P_k, P_d(t_k), and the tensions applied over [t_k, t_{k+1})
/// (empty at k = K and under ideal actuation).
struct Sample {
  double t = 0;
  Vec3 position, reference;
  TensionVector tensions;
  bool infeasible = false;
};

inline constexpr int kLanes = 8;

/// Immutable per (model, scenario): P_d, Ṗ_d, P̈_d at t_k and D(t) at every RK4 stage time, exactly
/// as Trajectory::at and SinusoidDisturbance::at give them, so no sin/cos is left in the hot loop.
struct ScenarioTables {
  int steps = 0;                   // K
  std::vector<double> reference;   // (K+1) × 9: P_d, Ṗ_d, P̈_d
  std::vector<double> disturbance; // K × S × 9: D at t0, t0 + h/2, t0 + h of each substep (empty: none)
  double mass = 0;                 // true mass m
  std::vector<double> noise;       // K × 6: σ_p n_k and σ_v n'_k (model.md §8; empty: no noise)
  std::vector<double> hover;       // T_h (N tensions; ideal: τ_h, 3 forces): the command before the first arrives
};

ScenarioTables make_tables(const RolloutModel& model, const Scenario& scenario);

/// Bytes of lane state one batch keeps on its thread's stack, beyond the shared tables.
std::size_t batch_state_bytes();

/// The first field other than the gains (and Γ) in which two lanes' controllers differ, or null: a
/// batch reads these from lane 0 for every lane.
const char* lane_mismatch(const ControllerModel& a, const ControllerModel& b);

/// Rollouts of controllers[0..n) (n ≤ kLanes, bound to the model; only gains may differ between
/// them, else std::invalid_argument) under `tables`, metrics into out[0..n). Allocates nothing.
/// Lanes are independent: a lane's result does not depend on the other lanes or on n. Never throws
/// for a diverging plant: that is reported in Metrics. With stop.bounds, a lane stops early
/// (EarlyStop, Metrics::stopped); the batch ends once every lane has stopped or diverged.
void rollout_batch(const RolloutModel& model, const ScenarioTables& tables, std::span<const ControllerModel> controllers,
                   std::span<Metrics> out, const EarlyStop& stop = {});

/// One rollout: the one-lane case of rollout_batch, the same bits. With `series` non-null, appends
/// one Sample per k (this allocates; without a series nothing does).
Metrics rollout(const RolloutModel& model, const ScenarioTables& tables, const ControllerModel& controller,
                std::vector<Sample>* series = nullptr);

/// Copies the model's nominal mass, gravity and control period into the controller.
void bind_controller(const RolloutModel& model, ControllerModel& controller);

}  // namespace cdpr
