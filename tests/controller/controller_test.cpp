#include "controller/controller.hpp"

#include <gtest/gtest.h>

namespace cdpr {
namespace {

Reference some_reference() {
  Reference r;
  r.position = Vec3(2.0, 2.1, 1.5);
  r.velocity = Vec3(0.1, -0.2, 0.0);
  r.acceleration = Vec3(-0.05, 0.03, 0.0);
  return r;
}

TEST(Controller, SynergeticLawIsEquation14) {
  ControllerModel m;
  m.type = ControllerType::synergetic;
  ControllerState s;
  reset(m, s);
  const Reference r = some_reference();
  const Vec3 P(1.99, 2.12, 1.49), V(0.12, -0.15, 0.01);
  const Vec3 e = r.position - P, ed = r.velocity - V;
  const Vec3 sigma = ed + m.v.cwiseProduct(e);
  const Vec3 expected = 5.0 * (m.w.cwiseProduct(sigma) + r.acceleration + m.v.cwiseProduct(ed)) + Vec3(0, 0, 5.0 * 9.81);
  EXPECT_LT((control(m, s, r, P, V) - expected).norm(), 1e-12);

  m.gain_convention = GainConvention::time_constant;  // σ / w, as printed
  const Vec3 printed = 5.0 * (sigma.cwiseQuotient(m.w) + r.acceleration + m.v.cwiseProduct(ed)) + Vec3(0, 0, 5.0 * 9.81);
  EXPECT_LT((control(m, s, r, P, V) - printed).norm(), 1e-12);
}

TEST(Controller, AfscWithoutAdaptationOrOutputsIsTheSynergeticLawExactly) {
  ControllerModel afsc, syn;
  afsc.fuzzy.adaptation_rate = 0.0;
  afsc.fuzzy.output_centers = {0, 0, 0, 0, 0};
  syn.type = ControllerType::synergetic;
  ControllerState sa, ss;
  reset(afsc, sa);
  reset(syn, ss);
  const Reference r = some_reference();
  const Vec3 P(1.9, 2.3, 1.4), V(0.0, 0.1, -0.1);
  for (int k = 0; k < 5; ++k) EXPECT_EQ(control(afsc, sa, r, P, V), control(syn, ss, r, P, V));
}

TEST(Controller, AdaptationMovesWeightsAlongSigmaTimesBasis) {
  ControllerModel m;  // afsc
  m.fuzzy.adaptation_rate = 1000.0;
  ControllerState s;
  reset(m, s);
  const ControllerState before = s;
  const Reference r = some_reference();
  const Vec3 P(1.95, 2.1, 1.5), V = r.velocity;  // e_x = 0.05, σ_x = v1·0.05 > 0
  const Vec3 tau_first = control(m, s, r, P, V);
  RuleVector z;
  fuzzy_basis(m.fuzzy, 0.05, 0.0, z);
  const double sigma_x = m.v.x() * 0.05;
  for (int i = 0; i < kRules; ++i)
    EXPECT_NEAR(s.phi[0][i] - before.phi[0][i], m.control_period * 1000.0 * sigma_x * z[i], 1e-15);
  // τ used the old weights: the next call (same input) adds exactly ΔF̂ = Ts·Γ·σ·‖z‖² on x.
  double zz = 0;
  for (double x : z) zz += x * x;
  const Vec3 tau_second = control(m, s, r, P, V);
  EXPECT_NEAR(tau_second.x() - tau_first.x(), m.control_period * 1000.0 * sigma_x * zz, 1e-12);
}

TEST(Controller, PdWithGravityCompensation) {
  ControllerModel m;
  m.type = ControllerType::pd;
  ControllerState s;
  const Reference r = some_reference();
  const Vec3 P(2.0, 2.0, 1.5), V(0, 0, 0);
  const Vec3 expected = m.pd.kp.cwiseProduct(r.position - P) + m.pd.kd.cwiseProduct(r.velocity - V) + Vec3(0, 0, 49.05);
  EXPECT_LT((control(m, s, r, P, V) - expected).norm(), 1e-12);
}

TEST(Controller, AfsmcSaturatesItsSwitchingTermOutsideTheBoundaryLayer) {
  ControllerModel m;
  m.type = ControllerType::afsmc;
  m.fuzzy.adaptation_rate = 0.0;
  m.fuzzy.output_centers = {0, 0, 0, 0, 0};
  ControllerState s;
  reset(m, s);
  Reference r;
  // s = ė + λ e with e = (1, 0, 0) m: far outside Φ, so sat = +1 on x and 0 elsewhere.
  const Vec3 tau = control(m, s, r, Vec3(-1.0, 0, 0), Vec3::Zero());
  const double sx = m.sliding.lambda.x();
  EXPECT_NEAR(tau.x(), 5.0 * (m.sliding.reaching_gain.x() * sx + m.sliding.switching_gain.x()), 1e-12);
  EXPECT_NEAR(tau.y(), 0.0, 1e-12);
  EXPECT_NEAR(tau.z(), 49.05, 1e-12);
}

}  // namespace
}  // namespace cdpr
