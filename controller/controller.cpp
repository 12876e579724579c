#include "controller/controller.hpp"

#include "controller/fuzzy_axis.hpp"
#include "plant/target_clones.hpp"

#include <algorithm>

namespace cdpr {
namespace {

// F̂_n = φ_nᵀ z_n for each axis, then φ_n ← φ_n + Ts·Γ·σ_n·z_n (model.md §3, eq. 21 and 26).
// `sigma` is the quantity the adaptation follows: σ for AFSC, s for AFSMC.
// Cloned so that the std::fma of fuzzy_axis.hpp is an instruction where the CPU has FMA (x86-64-v3)
// and glibc's fma elsewhere: the same bits either way, and the same as the batched kernel's.
CDPR_TARGET_CLONES("arch=x86-64-v3", "default") Vec3 fuzzy_compensation(const ControllerModel& m,
                                                                             ControllerState& state, const Vec3& e,
                                                                             const Vec3& e_dot, const Vec3& sigma) {
  const double gain = m.control_period * m.fuzzy.adaptation_rate;
  const double ea[3] = {e(0), e(1), e(2)}, eda[3] = {e_dot(0), e_dot(1), e_dot(2)};
  const double sa[3] = {sigma(0), sigma(1), sigma(2)};
  double* const phi[3] = {state.phi[0].data(), state.phi[1].data(), state.phi[2].data()};
  double f_hat[3];
  if (state.basis.recurrence)
    fuzzy_axes<1, true>(state.basis, ea, eda, sa, gain, phi, f_hat);
  else
    fuzzy_axes<1, false>(state.basis, ea, eda, sa, gain, phi, f_hat);
  return Vec3(f_hat[0], f_hat[1], f_hat[2]);
}

}  // namespace

void reset(const ControllerModel& model, ControllerState& state) {
  const RuleVector phi0 = initial_weights(model.fuzzy);
  state.phi.fill(phi0);
  state.basis = membership_constants(model.fuzzy);
}

Vec3 control(const ControllerModel& m, ControllerState& state, const Reference& ref, const Vec3& position,
             const Vec3& velocity) {
  const Vec3 e = ref.position - position;      // e = P_d − P
  const Vec3 e_dot = ref.velocity - velocity;  // ė = Ṗ_d − Ṗ
  const Vec3 gravity_compensation(0.0, 0.0, m.nominal_mass * m.gravity);  // m̂ g e_z
  switch (m.type) {
    case ControllerType::pd:
      return m.pd.kp.cwiseProduct(e) + m.pd.kd.cwiseProduct(e_dot) + gravity_compensation;
    case ControllerType::synergetic:
    case ControllerType::afsc: {
      const Vec3 sigma = e_dot + m.v.cwiseProduct(e);  // eq. 10
      const Vec3 reaching = m.gain_convention == GainConvention::rate ? Vec3(m.w.cwiseProduct(sigma))
                                                                      : Vec3(sigma.cwiseQuotient(m.w));
      // eq. 14: τ = m̂ (w∘σ + P̈_d + v∘ė) + m̂ g e_z
      Vec3 tau = m.nominal_mass * (reaching + ref.acceleration + m.v.cwiseProduct(e_dot)) + gravity_compensation;
      if (m.type == ControllerType::afsc) tau += fuzzy_compensation(m, state, e, e_dot, sigma);  // eq. 21
      return tau;
    }
    case ControllerType::afsmc: {
      const SlidingModeOptions& o = m.sliding;
      const Vec3 s = e_dot + o.lambda.cwiseProduct(e);
      const Vec3 sat = (s / o.boundary_layer).cwiseMax(-1.0).cwiseMin(1.0);
      Vec3 tau = m.nominal_mass * (ref.acceleration + o.lambda.cwiseProduct(e_dot) + o.reaching_gain.cwiseProduct(s) +
                                   o.switching_gain.cwiseProduct(sat)) +
                 gravity_compensation;
      return tau + fuzzy_compensation(m, state, e, e_dot, s);
    }
  }
  return gravity_compensation;
}

}  // namespace cdpr
