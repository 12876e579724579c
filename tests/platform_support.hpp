#pragma once
// Shared helpers for the platform tests (model.md §9).
#include "plant/platform_presets.hpp"
#include "rollout/platform_rollout.hpp"

namespace cdpr::test {

/// `p` on a circle of `radius` from its start (P_d(0) = start), the orientation turning by up to
/// `rotation` rad about a fixed tilted axis at 0.1 Hz (R_d(0) = I), for `duration` s.
inline PlatformModel loop_model(const PlatformPreset& p, double radius, double rotation, double duration) {
  PlatformModel m;
  m.frame = p.frame;
  m.platform = p.platform;
  CircleTrajectory circle;
  circle.center = p.start - Vec3(radius, 0, 0);
  circle.radius = radius;
  m.trajectory.shape = circle;
  m.orientation.axis = Vec3(0.3, -0.2, 1.0).normalized();
  m.orientation.amplitude = rotation;
  m.orientation.frequency = 0.1;
  m.initial_state.position = p.start;
  m.simulation.duration = duration;
  return m;
}

}  // namespace cdpr::test
