#pragma once
// model.md §5: the reference trajectory P_d(t) with analytic Ṗ_d, P̈_d; §9: a platform's R_d(t), ω_d, ω̇_d.
#include <variant>
#include <vector>

#include "controller/controller.hpp"
#include "plant/platform.hpp"

namespace cdpr {

/// P_d(t) = c + ρ [cos(ωt + φ0), sin(ωt + φ0), 0] (the paper's circle).
struct CircleTrajectory {
  Vec3 center = Vec3(1.8, 2.0, 1.5);  // c [m]
  double radius = 0.8;                // ρ [m]
  double angular_rate = 0.1 * 3.14159265358979323846;  // ω [rad/s]
  double phase = 0.0;                 // φ0 [rad]
};

/// Rest-to-rest minimum-jerk segments through waypoints: on segment i, with τ = (t − t_i)/Δ_i,
/// P_d = p_i + (p_{i+1} − p_i)(10τ³ − 15τ⁴ + 6τ⁵); the reference holds the last point afterwards.
/// A straight line is the two-point case.
struct MinimumJerkPath {
  std::vector<Vec3> points;    // p_0 … p_M [m]
  std::vector<double> times;   // t_0 = 0 < t_1 < … < t_M [s], cumulative segment ends
};

struct Trajectory {
  std::variant<CircleTrajectory, MinimumJerkPath> shape = CircleTrajectory{};

  /// P_d, Ṗ_d, P̈_d at time t. Allocates nothing.
  Reference at(double t) const;
};

/// A rigid platform's reference orientation (model.md §9, Reference): R_d(t) = Exp(a α sin(2π f t)) R_0, ω_d = a α 2π f cos(2π f t), ω̇_d its derivative.
struct OrientationReference {
  Quat orientation = Quat(1, 0, 0, 0);  // R_0 as [w, x, y, z]
  Vec3 axis = Vec3::UnitZ();            // a, unit, world frame
  double amplitude = 0.0;               // α [rad] (0: a constant orientation)
  double frequency = 0.0;               // f_r [Hz]

  void at(double t, Mat3& R, Vec3& omega, Vec3& omega_dot) const;
};

}  // namespace cdpr
