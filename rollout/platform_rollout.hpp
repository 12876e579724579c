#pragma once
// model.md §9: the closed loop of a rigid platform. The stages are §3's: the error on six axes
// (translation first), each law of controller.hpp per axis giving an acceleration command, the wrench
// command with gravity and gyroscopic compensation, the fuzzy compensator on every axis, the 6-D
// tension distribution, §8.4's delay and §8.5's motor lag, the tensions held over the period while the
// wrench follows the pose (plant/platform.hpp), and §6's metrics plus the orientation's.
//
// Written once, as the point mass's closed loop is (rollout/closed_loop.cpp): up to kLanes candidates in
// lockstep, structure of arrays, each stage a short loop over the lanes (score, measure, control, command,
// delay and motor lag from rollout/actuation.hpp, record_tensions, integrate), the law a policy
// (controller/laws.hpp), the 6-D tension method on the lanes (plant/wrench_newton.hpp). A single
// rollout is the one-lane case. The independent slow path that tests hold it to, to the bit, is
// tests/oracle/platform_reference.hpp. §8's sensing with §9's orientation noise is the `measure` stage;
// with ideal actuation the wrench command itself is delayed, lagged and held over the period.
#include <array>
#include <optional>
#include <span>
#include <vector>

#include "controller/controller.hpp"
#include "controller/laws.hpp"
#include "plant/platform.hpp"
#include "rollout/metrics.hpp"
#include "rollout/rollout.hpp"
#include "rollout/trajectory.hpp"

namespace cdpr {

/// A controller on six axes (§9, Controllers): the running law's gain slots (controller/laws.hpp),
/// six entries each, translation x, y, z first, then rotation about x, y, z.
struct PlatformGains {
  double slots[kLawGainSlots][6] = {};

  /// `c`'s per-axis gains (the paper's v, w by default) repeated for the rotational axes (§9's default).
  static PlatformGains repeated(const ControllerModel& c);
};

struct PlatformModel {
  Frame frame;          // anchors, m̂, g, tension limits
  Platform platform;    // b_i, Î_b
  Trajectory trajectory;                // P_d(t) of the CoM
  OrientationReference orientation;     // R_d(t)
  PlatformState initial_state;          // P(0), q(0), Ṗ(0), ω(0)
  SimulationOptions simulation;
  SensingOptions sensing;               // §8.1–§8.2 with §9's orientation noise and differenced ω; off by default

  /// The first broken rule, named by its job-document path: the frame's and the platform's
  /// ("plant.…"); N ≥ 6; rank W = 6 and a feasible hover at the initial pose ("plant.platform"); a non-zero initial and reference quaternion and rotation axis;
  /// the sensing options ("sensing.…"). With ideal actuation the frame's cables still define the robot
  /// (and these checks); the wrench command acts without them (§9). initial_state.orientation is the
  /// caller's to set (R_d(0) is §9's default).
  std::optional<FieldError> validate() const;
};

/// Position metrics (§6) and the orientation's on θ_k = ‖Log(R_d Rᵀ)‖ [rad·s, rad·s, rad, rad].
struct PlatformMetrics {
  Metrics position;
  double itae_orientation = 0, iae_orientation = 0, rmse_orientation = 0, mae_orientation = 0;
};

/// One sample: t_k, the true pose, the reference pose and the tensions applied over [t_k, t_{k+1}).
struct PlatformSample {
  double t = 0;
  Vec3 position, reference_position;
  Quat orientation, reference_orientation;
  double theta = 0;
  TensionVector tensions;
  bool infeasible = false;
};

/// One rollout of `gains` under `controller`'s type, convention and fuzzy options in `scenario`: the
/// true mass and inertia scaled by its mass_scale, its disturbance force and moment (§9) on the body.
/// Appends one sample per k to `series` when it is not null.
PlatformMetrics platform_rollout(const PlatformModel& model, const ControllerModel& controller,
                                 const PlatformGains& gains, const Scenario& scenario = Scenario{},
                                 std::vector<PlatformSample>* series = nullptr);

/// The rollouts of controllers[0..n) with gains[0..n) (n ≤ kLanes) in one scenario, in lockstep: each
/// lane's metrics are those platform_rollout() gives it alone, to the bit. Only gains (and Γ) may differ
/// between the controllers (std::invalid_argument naming the field otherwise). Allocates nothing but a
/// thread's delay line, once (rollout/actuation.hpp).
void platform_rollout_batch(const PlatformModel& model, std::span<const ControllerModel> controllers,
                            std::span<const PlatformGains> gains, const Scenario& scenario,
                            std::span<PlatformMetrics> out, const EarlyStop& stop = {});

}  // namespace cdpr
