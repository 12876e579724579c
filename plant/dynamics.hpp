#pragma once
// model.md §2 (true plant) and §4 (integration): m P̈ = F + D(t) − m g e_z, integrated by classical
// RK4 with the cable force F held over the control period (zero-order hold). On plain doubles, one
// axis at a time: the closed loop (rollout/closed_loop.cpp) calls these in every lane.
#include <cmath>

#include "plant/frame.hpp"

namespace cdpr {

/// D(t) = amplitude ∘ sin(frequency · t + phase); frequency in rad/s (the paper's sin(10 t)).
/// A platform (model.md §9) also takes the moment D_n(t) = moment_amplitude ∘ sin(frequency · t + phase).
struct SinusoidDisturbance {
  Vec3 amplitude = Vec3(4, 2, 4);             // [N]
  double frequency = 10.0;                    // [rad/s]
  double phase = 0.0;                         // [rad]
  Vec3 moment_amplitude = Vec3::Zero();       // [N·m], a platform's only (§9)

  Vec3 at(double t) const { return amplitude * std::sin(frequency * t + phase); }
  Vec3 moment_at(double t) const { return moment_amplitude * std::sin(frequency * t + phase); }
};

struct PlantState {
  Vec3 position = Vec3::Zero();  // P [m]
  Vec3 velocity = Vec3::Zero();  // Ṗ [m/s]
};

/// §2 on one axis: P̈ = (F + D) / m − g_axis, g_axis = g on z and 0 on x, y. Undisturbed, F alone
/// (F + 0 would turn a −0 into +0).
[[gnu::always_inline]] inline double plant_acceleration(double force, bool disturbed, double disturbance, double mass,
                                                        double g_axis) {
  return (disturbed ? force + disturbance : force) / mass - g_axis;
}

/// §4: one classical RK4 step of length h of (P, Ṗ)' = (Ṗ, a(t)) on one axis. With F held, a depends
/// only on t, so the stages need a(t0) = a0, a(t0 + h/2) = a_mid (stages 2 and 3) and a(t0 + h) = a1.
[[gnu::always_inline]] inline void rk4_held_force_step(double& p, double& v, double a0, double a_mid, double a1,
                                                       double h) {
  const double k2p = v + 0.5 * h * a0, k3p = v + 0.5 * h * a_mid, k4p = v + h * a_mid;
  p = p + (h / 6.0) * (((v + 2.0 * k2p) + 2.0 * k3p) + k4p);
  v = v + (h / 6.0) * (((a0 + 2.0 * a_mid) + 2.0 * a_mid) + a1);
}

}  // namespace cdpr
