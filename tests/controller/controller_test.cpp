// The controller laws: the reference path's Eigen laws (tests/oracle/) against the equations written
// out by hand, and the closed loop's per-axis laws (controller/controller.hpp) against those, to the bit.
#include "controller/controller.hpp"
#include "controller/laws.hpp"

#include <gtest/gtest.h>

#include "optimizer/random.hpp"
#include "oracle/reference_rollout.hpp"

namespace cdpr {
namespace {

using oracle::ControllerState;
using oracle::control;
using oracle::reset;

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

// Every law of controller.hpp gives the oracle's τ on each axis to the bit (no fuzzy term: Γ = 0,
// zero output centres), for random gains, states and both gain conventions.
TEST(ControlLaw, PerAxisLawsMatchTheReferenceLawsBitForBit) {
  opt::Random rng(11);
  for (int trial = 0; trial < 300; ++trial) {
    ControllerModel m;
    m.type = static_cast<ControllerType>(trial % 4);
    m.gain_convention = rng.uniform() < 0.5 ? GainConvention::rate : GainConvention::time_constant;
    m.fuzzy.adaptation_rate = 0.0;
    m.fuzzy.output_centers = {0, 0, 0, 0, 0};
    for (int a = 0; a < 3; ++a) {
      m.v(a) = rng.uniform(0.1, 100), m.w(a) = rng.uniform(0.1, 200);
      m.sliding.lambda(a) = rng.uniform(0.1, 50), m.sliding.reaching_gain(a) = rng.uniform(0, 50);
      m.sliding.switching_gain(a) = rng.uniform(0, 10);
      m.pd.kp(a) = rng.uniform(0, 5000), m.pd.kd(a) = rng.uniform(0, 500);
    }
    m.sliding.boundary_layer = rng.uniform(0.001, 1);
    Reference r;
    Vec3 P, V;
    for (int a = 0; a < 3; ++a) {
      r.position(a) = rng.uniform(-2, 2), r.velocity(a) = rng.uniform(-1, 1), r.acceleration(a) = rng.uniform(-1, 1);
      P(a) = r.position(a) + rng.uniform(-0.1, 0.1), V(a) = rng.uniform(-1, 1);
    }
    ControllerState st;
    reset(m, st);
    const Vec3 expected = control(m, st, r, P, V);
    const bool rate = m.gain_convention == GainConvention::rate;
    for (int a = 0; a < 3; ++a) {
      const double e = r.position(a) - P(a), ed = r.velocity(a) - V(a), acc = r.acceleration(a);
      const double grav = a == 2 ? m.nominal_mass * m.gravity : 0.0;
      double sigma = 0, tau = 0;
      switch (m.type) {
        case ControllerType::pd: tau = pd_law(m.pd.kp(a), m.pd.kd(a), e, ed, grav); break;
        case ControllerType::afsmc:
          tau = sliding_mode_law(m.sliding.lambda(a), m.sliding.reaching_gain(a), m.sliding.switching_gain(a),
                                 m.sliding.boundary_layer, m.nominal_mass, e, ed, acc, grav, sigma);
          break;
        default:
          tau = synergetic_law(m.v(a), m.w(a), rate, m.nominal_mass, e, ed, acc, grav, sigma);
      }
      EXPECT_EQ(tau, expected(a)) << "trial " << trial << " axis " << a;
    }
  }
}

template <class... Laws>
int policies_of(ControllerType type, LawList<Laws...>) {
  return ((Laws::type == type ? 1 : 0) + ...);
}

// controller/laws.hpp: every registered type has exactly one policy, which agrees with the model on
// whether the fuzzy compensator follows it and keeps its gains where the registry says they are.
TEST(ControlLaws, EveryRegisteredTypeHasAPolicyThatLoadsItsGains) {
  for (const ControllerInfo& info : controller_registry()) {
    ControllerModel c;
    c.type = info.type;
    c.v = Vec3(1, 2, 3), c.w = Vec3(4, 5, 6), c.pd.kp = Vec3(7, 8, 9), c.pd.kd = Vec3(10, 11, 12);
    c.sliding.lambda = Vec3(13, 14, 15), c.sliding.boundary_layer = 0.25;
    int found = 0;
    with_control_law(info.type, [&]<class Law>() {
      ++found;
      EXPECT_EQ(Law::adaptive, c.adaptive()) << info.name;
      EXPECT_LE(Law::slots, kLawGainSlots) << info.name;
      // One axis through the policy and through the law it wraps: the same τ.
      double g[kLawGainSlots][3][1] = {};
      for (int slot = 0; slot < Law::slots; ++slot)
        for (int ax = 0; ax < 3; ++ax) g[slot][ax][0] = Law::gain(c, slot, ax);
      double s1 = 0, s2 = 0;
      const double tau = Law::template tau<1>(g, 1, 0, LawConstants{5.0, true}, 0.1, -0.2, 0.3, 0.0, s1);
      double expected = 0;
      switch (info.type) {
        case ControllerType::synergetic:
        case ControllerType::afsc: expected = synergetic_law(2, 5, true, 5.0, 0.1, -0.2, 0.3, 0.0, s2); break;
        case ControllerType::afsmc:
          expected = sliding_mode_law(14, c.sliding.reaching_gain(1), c.sliding.switching_gain(1), 0.25, 5.0, 0.1, -0.2, 0.3,
                                      0.0, s2);
          break;
        case ControllerType::pd: expected = pd_law(8, 11, 0.1, -0.2, 0.0); break;
      }
      EXPECT_EQ(tau, expected) << info.name;
      EXPECT_EQ(s1, s2) << info.name;
    });
    EXPECT_EQ(found, 1) << info.name;
    EXPECT_EQ(policies_of(info.type, ControlLaws{}), 1) << info.name;  // no second policy for the type
  }
}

}  // namespace
}  // namespace cdpr
