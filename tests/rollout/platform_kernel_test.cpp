// model.md §9's batched closed loop (rollout/platform_rollout.cpp) against the independent one-lane
// reference path (tests/oracle/platform_reference.hpp), to the bit: every lane of a batch, the
// half-width kernel with padding lanes, and the one-lane rollout with its series.
#include "rollout/platform_rollout.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "oracle/platform_reference.hpp"
#include "platform_support.hpp"

namespace cdpr {
namespace {

using test::loop_model;

// Every field, exactly (a NaN would fail, as it should: none is expected).
void expect_same(const PlatformMetrics& a, const PlatformMetrics& b, const std::string& what) {
  const Metrics &x = a.position, &y = b.position;
  EXPECT_EQ(x.itae, y.itae) << what;
  EXPECT_EQ(x.iae, y.iae) << what;
  EXPECT_EQ(x.ise, y.ise) << what;
  EXPECT_EQ(x.rmse, y.rmse) << what;
  EXPECT_EQ(x.mae, y.mae) << what;
  EXPECT_EQ(x.samples, y.samples) << what;
  EXPECT_EQ(x.diverged, y.diverged) << what;
  EXPECT_EQ(x.diverged_at, y.diverged_at) << what;
  EXPECT_EQ(x.infeasible_fraction, y.infeasible_fraction) << what;
  EXPECT_EQ(x.max_tension_rate, y.max_tension_rate) << what;
  EXPECT_EQ(x.min_tension, y.min_tension) << what;
  EXPECT_EQ(x.max_tension, y.max_tension) << what;
  EXPECT_EQ(a.itae_orientation, b.itae_orientation) << what;
  EXPECT_EQ(a.iae_orientation, b.iae_orientation) << what;
  EXPECT_EQ(a.rmse_orientation, b.rmse_orientation) << what;
  EXPECT_EQ(a.mae_orientation, b.mae_orientation) << what;
}

// Lane l's gains: the law's defaults times a random factor per slot and axis, from 0.3× to 3×; every
// third lane 5–40× on translation, so that its commands leave the wrench-feasible set (the nearest-wrench
// path) or it diverges.
PlatformGains random_gains(const ControllerModel& c, std::mt19937_64& rng, int lane) {
  PlatformGains g = PlatformGains::repeated(c);
  std::uniform_real_distribution<double> factor(0.3, 3.0), wild(5.0, 40.0);
  for (int slot = 0; slot < 3; ++slot)
    for (int a = 0; a < 6; ++a) g.slots[slot][a] *= (lane % 3 == 2 && a < 3) ? wild(rng) : factor(rng);
  return g;
}

struct Tally {
  int lanes = 0, diverged = 0, infeasible = 0;
};

void check_batch(const PlatformModel& m, const ControllerModel& c, const Scenario& scenario, int n,
                 std::mt19937_64& rng, const std::string& what, Tally& tally) {
  std::vector<ControllerModel> controllers(static_cast<std::size_t>(n), c);
  std::vector<PlatformGains> gains;
  for (int l = 0; l < n; ++l) {
    gains.push_back(random_gains(c, rng, l));
    controllers[static_cast<std::size_t>(l)].fuzzy.adaptation_rate *= 0.5 + 0.25 * l;  // Γ may differ per lane
  }
  std::vector<PlatformMetrics> batch(static_cast<std::size_t>(n));
  platform_rollout_batch(m, controllers, gains, scenario, batch);
  for (int l = 0; l < n; ++l) {
    const std::size_t i = static_cast<std::size_t>(l);
    const PlatformMetrics ref = oracle::platform_reference_rollout(m, controllers[i], gains[i], scenario);
    expect_same(batch[i], ref, what + " lane " + std::to_string(l) + " of " + std::to_string(n));
    ++tally.lanes;
    tally.diverged += ref.position.diverged;
    tally.infeasible += ref.position.infeasible_fraction > 0;
  }
}

// Every preset, every law, a nominal and a disturbed scenario with a mass error (and a divergence limit
// some lanes reach): every lane of batches of 8, 6 (2 padding lanes), 3 (the half-width kernel, 1
// padding lane) and 1 gives the reference path's metrics to the bit.
TEST(PlatformKernel, EveryLaneEqualsTheReferencePathToTheBit) {
  std::mt19937_64 rng(25);
  Tally tally;
  Scenario disturbed;
  disturbed.name = "disturbed", disturbed.mass_scale = 1.15, disturbed.disturbed = true;
  disturbed.disturbance.amplitude = Vec3(20, -10, 15);
  disturbed.disturbance.moment_amplitude = Vec3(2, 1, -1.5);
  for (const PlatformPreset& p : platform_presets()) {
    const PlatformModel m = loop_model(p, 0.15, 0.08, 1.0);
    ASSERT_FALSE(m.validate()) << p.name;
    PlatformModel tight = m;  // ε above 1 cm diverges: some lanes stop early, the others go on
    tight.simulation.divergence_limit = 0.01;
    for (ControllerType type :
         {ControllerType::synergetic, ControllerType::afsc, ControllerType::afsmc, ControllerType::pd}) {
      ControllerModel c;
      c.type = type, c.nominal_mass = p.frame.mass;
      for (const Scenario& s : {Scenario{}, disturbed}) {
        const std::string what = p.name + " " + controller_info(type).name + " " + s.name;
        const PlatformModel& model = s.disturbed ? tight : m;
        for (int n : {kLanes, 6, 3, 1}) check_batch(model, c, s, n, rng, what, tally);  // padding in both widths
      }
    }
  }
  std::printf("%d lanes compared, %d diverged, %d with infeasible steps\n", tally.lanes, tally.diverged,
              tally.infeasible);
  EXPECT_GT(tally.infeasible, 10);  // the nearest-wrench path was held to the oracle too
  EXPECT_GT(tally.diverged, 0);     // and divergence
}

// The one-lane rollout with a series is the reference path's sample for sample: pose, reference, θ,
// the tensions held over each period and their infeasibility, with substeps and a rotation.
TEST(PlatformKernel, TheOneLaneSeriesEqualsTheReferencePathsToTheBit) {
  for (const PlatformPreset& p : platform_presets()) {
    PlatformModel m = loop_model(p, 0.2, 0.1, 1.0);
    m.simulation.substeps = 3;
    ControllerModel c;
    c.nominal_mass = p.frame.mass;
    std::vector<PlatformSample> fast, ref;
    expect_same(platform_rollout(m, c, PlatformGains::repeated(c), Scenario{}, &fast),
                oracle::platform_reference_rollout(m, c, PlatformGains::repeated(c), Scenario{}, &ref), p.name);
    ASSERT_EQ(fast.size(), ref.size()) << p.name;
    for (std::size_t k = 0; k < ref.size(); ++k) {
      const PlatformSample &a = fast[k], &b = ref[k];
      ASSERT_TRUE(a.t == b.t && a.position == b.position && a.reference_position == b.reference_position &&
                  a.orientation == b.orientation && a.reference_orientation == b.reference_orientation &&
                  a.theta == b.theta && a.tensions.size() == b.tensions.size() && a.tensions == b.tensions &&
                  a.infeasible == b.infeasible)
          << p.name << " k = " << k;
    }
  }
}

// model.md §8.4–§8.5 on a platform: a delay and a motor lag, each lane and the one-lane series held to
// the reference path to the bit; the first d steps apply the hover command T_h and step d the first
// command; the lag's first step is T_h + β (T^c_0 − T_h), β = 1 − exp(−Ts/τ_m).
TEST(PlatformKernel, DelayAndMotorLagActOnTheTensionsAsOnAPointMass) {
  std::mt19937_64 rng(84);
  Tally tally;
  for (const PlatformPreset& p : platform_presets()) {
    PlatformModel m = loop_model(p, 0.15, 0.08, 1.0);
    ControllerModel c;
    c.nominal_mass = p.frame.mass;
    const PlatformGains g = PlatformGains::repeated(c);
    m.simulation.delay_steps = 3;
    m.frame.motor.time_constant = 0.01;
    ASSERT_FALSE(m.validate()) << p.name;
    check_batch(m, c, Scenario{}, kLanes, rng, p.name + " delayed and lagged", tally);
    std::vector<PlatformSample> fast, ref;
    expect_same(platform_rollout(m, c, g, Scenario{}, &fast),
                oracle::platform_reference_rollout(m, c, g, Scenario{}, &ref), p.name);
    ASSERT_EQ(fast.size(), ref.size());
    for (std::size_t k = 0; k < ref.size(); ++k)
      ASSERT_TRUE(fast[k].tensions == ref[k].tensions && fast[k].position == ref[k].position) << p.name << " k = " << k;

    PlatformModel delayed = m, lagged = m, plain = m;
    delayed.frame.motor.time_constant = 0.0;
    lagged.simulation.delay_steps = 0;
    plain.simulation.delay_steps = 0, plain.frame.motor.time_constant = 0.0;
    std::vector<PlatformSample> d, l, none;
    platform_rollout(delayed, c, g, Scenario{}, &d);
    platform_rollout(lagged, c, g, Scenario{}, &l);
    platform_rollout(plain, c, g, Scenario{}, &none);
    const TensionVector& hover = d[0].tensions;
    EXPECT_EQ(d[1].tensions, hover) << p.name;
    EXPECT_EQ(d[2].tensions, hover) << p.name;
    EXPECT_EQ(d[3].tensions, none[0].tensions) << p.name;  // T^c_0, on the same pose
    EXPECT_NE(none[0].tensions, hover) << p.name;          // (so that the checks above tell them apart)
    const double beta = 1.0 - std::exp(-m.simulation.control_period / 0.01);
    for (int i = 0; i < p.frame.cables(); ++i)
      EXPECT_EQ(l[0].tensions(i), hover(i) + beta * (none[0].tensions(i) - hover(i))) << p.name << " cable " << i;
  }
}

// model.md §8.1–§8.2 with §9's sensing: noise on the position, the orientation (R̃ = Exp(n) R) and the
// velocity, quantisation, ω differenced from the measured quaternions, the low-pass on six axes — every
// lane of a batch and the one-lane series equal the reference path to the bit, on every preset.
TEST(PlatformKernel, SensingEveryLaneAndTheSeriesEqualTheReferencePathToTheBit) {
  std::mt19937_64 rng(88);
  Tally tally;
  SensingOptions exact, differenced, turned;
  exact.position_noise = 2e-4, exact.velocity_noise = 2e-3, exact.orientation_noise = 1e-3;
  exact.position_resolution = 1e-5, exact.velocity_cutoff = 60.0;  // (ω̂ low-passed too, as §8.2's V̂)
  differenced.position_noise = 1e-4, differenced.orientation_noise = 5e-4, differenced.velocity_cutoff = 40.0;
  differenced.velocity = VelocityEstimate::difference;
  turned.orientation_noise = 2e-3, turned.velocity = VelocityEstimate::difference;  // the orientation alone
  Scenario seeded;
  seeded.noise_seed = 12345;
  for (const PlatformPreset& p : platform_presets()) {
    for (const SensingOptions* sense_of : {&exact, &differenced, &turned}) {
      const SensingOptions& sense = *sense_of;
      PlatformModel m = loop_model(p, 0.15, 0.08, 1.0);
      m.sensing = sense;
      if (&sense == &exact) m.simulation.delay_steps = 2, m.frame.motor.time_constant = 0.005;  // with §8.4–5
      ASSERT_FALSE(m.validate()) << p.name;
      for (ControllerType type : {ControllerType::afsc, ControllerType::pd}) {
        ControllerModel c;
        c.type = type, c.nominal_mass = p.frame.mass;
        const std::string what = p.name + " " + controller_info(type).name + " sensing";
        for (int n : {kLanes, 3}) check_batch(m, c, seeded, n, rng, what, tally);
        std::vector<PlatformSample> fast, ref;
        const PlatformGains g = PlatformGains::repeated(c);
        expect_same(platform_rollout(m, c, g, seeded, &fast), oracle::platform_reference_rollout(m, c, g, seeded, &ref), what);
        ASSERT_EQ(fast.size(), ref.size()) << what;
        for (std::size_t k = 0; k < ref.size(); ++k)
          ASSERT_TRUE(fast[k].tensions == ref[k].tensions && fast[k].position == ref[k].position &&
                      fast[k].orientation == ref[k].orientation && fast[k].theta == ref[k].theta)
              << what << " k = " << k;
      }
    }
  }
  EXPECT_EQ(tally.lanes, 3 * 3 * 2 * (kLanes + 3));
}

// §8's noise streams on a platform: a cost is a function of the gains and the scenario's noise_seed only
// (the same in every lane of a batch, alone or not), another seed is another realisation, the noise
// reaches the loop (the orientation's errors grow with σ_θ) and the metrics stay on the true pose.
TEST(PlatformKernel, SensingNoiseIsTheScenariosAndTheMetricsStayOnTheTruePose) {
  const PlatformPreset& p = platform_presets().front();
  PlatformModel m = loop_model(p, 0.1, 0.05, 1.0);
  ControllerModel c;
  c.nominal_mass = p.frame.mass;
  const PlatformGains g = PlatformGains::repeated(c);
  double previous = 0.0;
  for (double sigma : {0.0, 1e-3, 1e-2}) {
    m.sensing.orientation_noise = sigma;
    const PlatformMetrics alone = platform_rollout(m, c, g, Scenario{});
    EXPECT_GT(alone.rmse_orientation, previous) << "σ_θ = " << sigma;
    previous = alone.rmse_orientation;
  }
  m.sensing.position_noise = 1e-3;
  Scenario one, two;
  two.noise_seed = 2;
  const std::vector<ControllerModel> cs(kLanes, c);
  const std::vector<PlatformGains> gs(kLanes, g);
  std::vector<PlatformMetrics> batch(kLanes);
  platform_rollout_batch(m, cs, gs, one, batch);
  const PlatformMetrics alone = platform_rollout(m, c, g, one), other = platform_rollout(m, c, g, two);
  for (const PlatformMetrics& lane : batch) expect_same(lane, alone, "every lane sees the same noise");
  EXPECT_NE(alone.position.itae, other.position.itae) << "another noise_seed, another realisation";
  // The truth the metrics read: a measurement that only quantises the position to 1 m is far from the
  // pose, yet θ and ε are those of the true pose the loop reaches (here it falls far from the reference,
  // so ε is large), and the series' pose is the true one.
  PlatformModel coarse = loop_model(p, 0.1, 0.0, 0.05);
  coarse.sensing.position_resolution = 1.0;
  std::vector<PlatformSample> series;
  const PlatformMetrics q = platform_rollout(coarse, c, g, Scenario{}, &series);
  EXPECT_EQ(q.position.mae, [&] {
    double worst = 0;
    for (const PlatformSample& s : series) worst = std::max(worst, norm3(Vec3(s.reference_position - s.position)));
    return worst;
  }()) << "MAE over the true pose";
}

// Ideal actuation on a platform (§9: the wrench command acts itself, held over the period): every lane
// and the series equal the reference path to the bit, plain, delayed and lagged, and measured.
TEST(PlatformKernel, IdealActuationEveryLaneAndTheSeriesEqualTheReferencePathToTheBit) {
  std::mt19937_64 rng(89);
  Tally tally;
  for (const PlatformPreset& p : platform_presets()) {
    PlatformModel plain = loop_model(p, 0.15, 0.08, 1.0);
    plain.frame.actuation = Actuation::ideal;
    PlatformModel effects = plain;
    effects.simulation.delay_steps = 2, effects.frame.motor.time_constant = 0.005;
    effects.sensing.position_noise = 1e-4, effects.sensing.orientation_noise = 1e-3;
    effects.sensing.velocity = VelocityEstimate::difference, effects.sensing.velocity_cutoff = 40.0;
    for (const PlatformModel* m : {&plain, &effects}) {
      ASSERT_FALSE(m->validate()) << p.name;
      for (ControllerType type : {ControllerType::afsmc, ControllerType::pd}) {
        ControllerModel c;
        c.type = type, c.nominal_mass = p.frame.mass;
        const std::string what = p.name + " " + controller_info(type).name + " ideal";
        for (int n : {kLanes, 3}) check_batch(*m, c, Scenario{}, n, rng, what, tally);
        std::vector<PlatformSample> fast, ref;
        const PlatformGains g = PlatformGains::repeated(c);
        const PlatformMetrics a = platform_rollout(*m, c, g, Scenario{}, &fast);
        expect_same(a, oracle::platform_reference_rollout(*m, c, g, Scenario{}, &ref), what);
        EXPECT_EQ(a.position.infeasible_fraction, 0.0) << what;
        EXPECT_GT(a.position.max_tension_rate, 0.0) << what << ": on the wrench's components";
        ASSERT_EQ(fast.size(), ref.size()) << what;
        ASSERT_EQ(fast[0].tensions.size(), 0) << "no cables, no tensions (as a point mass's series)";
        for (std::size_t k = 0; k < ref.size(); ++k)
          ASSERT_TRUE(fast[k].tensions == ref[k].tensions && fast[k].position == ref[k].position &&
                      fast[k].orientation == ref[k].orientation)
              << what << " k = " << k;
      }
    }
  }
  EXPECT_EQ(tally.lanes, 3 * 2 * 2 * (kLanes + 3));
}

// With ideal actuation the translation decouples from the rotation (m P̈ = f − m g e_z, f the law's
// force): a platform's position follows §3's ideal point mass on the same reference with the same
// law and gains, whatever its orientation does — an independent truth from the point-mass kernel. And
// the first d steps of a delay apply τ_h = [m̂ g e_z ; 0]: the body, at rest on its start, stays there
// (gravity held, no moment) until the first command arrives.
TEST(PlatformKernel, IdealActuationMovesThePositionAsTheIdealPointMass) {
  for (const PlatformPreset& p : platform_presets()) {
    PlatformModel m = loop_model(p, 0.15, 0.08, 2.0);
    m.frame.actuation = Actuation::ideal;
    for (ControllerType type : {ControllerType::synergetic, ControllerType::afsc, ControllerType::pd}) {
      ControllerModel c;
      c.type = type;
      RolloutModel point;
      point.frame = m.frame, point.trajectory = m.trajectory, point.simulation = m.simulation;
      point.initial_state.position = m.initial_state.position;
      bind_controller(point, c);
      std::vector<Sample> expected;
      rollout(point, make_tables(point, Scenario{}), c, &expected);
      std::vector<PlatformSample> got;
      platform_rollout(m, c, PlatformGains::repeated(c), Scenario{}, &got);
      ASSERT_EQ(got.size(), expected.size());
      double worst = 0.0, reach = 0.0;
      for (std::size_t k = 0; k < got.size(); ++k) {
        worst = std::max(worst, (got[k].position - expected[k].position).norm());
        reach = std::max(reach, (got[k].position - m.initial_state.position).norm());
      }
      EXPECT_LT(worst, 1e-12) << p.name << " " << controller_info(type).name;
      EXPECT_GT(reach, 0.05) << "the body moved along the circle";
    }
    m.simulation.delay_steps = 2;
    ControllerModel c;
    c.nominal_mass = p.frame.mass;
    std::vector<PlatformSample> delayed;
    platform_rollout(m, c, PlatformGains::repeated(c), Scenario{}, &delayed);
    for (int k : {1, 2}) {
      EXPECT_LT((delayed[k].position - m.initial_state.position).norm(), 1e-12) << p.name << " k = " << k;
      EXPECT_LT((delayed[k].orientation - Quat(1, 0, 0, 0)).norm(), 1e-15) << p.name << " k = " << k;
    }
    EXPECT_GT((delayed[3].position - m.initial_state.position).norm(), 1e-9) << p.name << ": the first command acts";
  }
}

TEST(PlatformKernel, RefusesLanesThatDifferInMoreThanGains) {
  const PlatformPreset& p = platform_presets().front();
  const PlatformModel m = loop_model(p, 0.1, 0.0, 0.01);
  ControllerModel a, b;
  b.nominal_mass = 2 * a.nominal_mass;
  const std::vector<ControllerModel> controllers{a, b};
  const std::vector<PlatformGains> gains{PlatformGains::repeated(a), PlatformGains::repeated(b)};
  std::vector<PlatformMetrics> out(2);
  EXPECT_THROW(platform_rollout_batch(m, controllers, gains, Scenario{}, out), std::invalid_argument);
}

}  // namespace
}  // namespace cdpr
