#include "plant/dynamics.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace cdpr {
namespace {

TEST(Dynamics, StaticHoldKeepsTheEndEffectorStill) {
  TruePlant plant;  // 5 kg
  PlantState s;
  s.position = Vec3(2.0, 2.0, 1.5);
  const Vec3 hold(0, 0, plant.mass * plant.gravity);  // τ = m g e_z
  for (int k = 0; k < 1000; ++k) integrate_held_force(plant, hold, k * 1e-3, 1e-3, 1, s);
  EXPECT_LT((s.position - Vec3(2.0, 2.0, 1.5)).norm(), 1e-9);
  EXPECT_LT(s.velocity.norm(), 1e-9);
}

// With F held and D(t) = A sin(ω t), P̈ = F/m − g e_z + A sin(ω t)/m integrates in closed form:
// Ṗ(t) = Ṗ0 + (F/m − g e_z) t + A (1 − cos ω t)/(m ω), P(t) = P0 + Ṗ0 t + ½(F/m − g e_z) t² + A (t − sin(ω t)/ω)/(m ω).
TEST(Dynamics, Rk4MatchesTheClosedFormUnderASinusoidalDisturbance) {
  TruePlant plant;
  plant.mass = 5.5;
  plant.disturbed = true;
  plant.disturbance.amplitude = Vec3(4, 2, 4);
  plant.disturbance.frequency = 10.0;
  const Vec3 F(1.0, -2.0, 50.0);
  PlantState s;
  s.position = Vec3(1, 2, 1.5);
  s.velocity = Vec3(0.1, 0.0, -0.2);
  const PlantState s0 = s;
  const double Ts = 1e-3;
  for (int k = 0; k < 2000; ++k) integrate_held_force(plant, F, k * Ts, Ts, 2, s);
  const double t = 2.0, w = 10.0, m = plant.mass;
  Vec3 a0 = F / m;
  a0.z() -= plant.gravity;
  const Vec3 A = plant.disturbance.amplitude;
  const Vec3 v = s0.velocity + a0 * t + A * (1 - std::cos(w * t)) / (m * w);
  const Vec3 p = s0.position + s0.velocity * t + 0.5 * a0 * t * t + A * (t - std::sin(w * t) / w) / (m * w);
  // RK4's local error is O((ωh)⁵); over 4000 substeps of h = 0.5 ms it stays far below 1e-10.
  EXPECT_LT((s.position - p).norm(), 1e-10);
  EXPECT_LT((s.velocity - v).norm(), 1e-10);
}

}  // namespace
}  // namespace cdpr
