#pragma once
// model.md §2 (true plant) and §4 (integration): m P̈ = F + D(t) − m g e_z, integrated by classical
// RK4 with the cable force F held over the control period (zero-order hold).
#include <cmath>

#include "plant/frame.hpp"

namespace cdpr {

/// D(t) = amplitude ∘ sin(frequency · t + phase); frequency in rad/s (the paper's sin(10 t)).
struct SinusoidDisturbance {
  Vec3 amplitude = Vec3(4, 2, 4);  // [N]
  double frequency = 10.0;         // [rad/s]
  double phase = 0.0;              // [rad]

  Vec3 at(double t) const { return amplitude * std::sin(frequency * t + phase); }
};

/// The plant as it really is: true mass m = mass_scale · m̂, gravity, and the external disturbance.
struct TruePlant {
  double mass = 5.0;     // m [kg]
  double gravity = 9.81;  // g [m/s²]
  bool disturbed = false;
  SinusoidDisturbance disturbance;

  /// P̈ = (F + D(t)) / m − g e_z.
  Vec3 acceleration(const Vec3& force, double t) const {
    Vec3 total = force;
    if (disturbed) total += disturbance.at(t);
    Vec3 a = total / mass;
    a.z() -= gravity;
    return a;
  }
};

struct PlantState {
  Vec3 position = Vec3::Zero();  // P [m]
  Vec3 velocity = Vec3::Zero();  // Ṗ [m/s]
};

/// Advances `state` from t to t + period with `force` held, in `substeps` RK4 steps of period/substeps;
/// D(t) is evaluated at every stage time (model.md §4).
void integrate_held_force(const TruePlant& plant, const Vec3& force, double t, double period, int substeps,
                          PlantState& state);

}  // namespace cdpr
