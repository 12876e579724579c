#include "plant/dynamics.hpp"

namespace cdpr {

void integrate_held_force(const TruePlant& plant, const Vec3& force, double t, double period, int substeps,
                          PlantState& state) {
  const double h = period / substeps;
  for (int s = 0; s < substeps; ++s) {
    const double t0 = t + s * h;
    const Vec3 p = state.position;
    const Vec3 v = state.velocity;
    // Classical RK4 on (P, Ṗ)' = (Ṗ, a(t)); a depends only on t because F is held.
    const Vec3 k1p = v;
    const Vec3 k1v = plant.acceleration(force, t0);
    const Vec3 k2p = v + 0.5 * h * k1v;
    const Vec3 k2v = plant.acceleration(force, t0 + 0.5 * h);
    const Vec3 k3p = v + 0.5 * h * k2v;
    const Vec3 k3v = k2v;  // a(t0 + h/2) again: the stage state does not enter a
    const Vec3 k4p = v + h * k3v;
    const Vec3 k4v = plant.acceleration(force, t0 + h);
    state.position = p + (h / 6.0) * (k1p + 2.0 * k2p + 2.0 * k3p + k4p);
    state.velocity = v + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
  }
}

}  // namespace cdpr
