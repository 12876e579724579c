// The closed loop (rollout/closed_loop.cpp) against the independent reference path
// (tests/oracle/reference_rollout.hpp), and its lanes against each other.
#include "rollout/rollout.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <utility>

#include "job/job_document.hpp"
#include "oracle/reference_rollout.hpp"
#include "optimizer/random.hpp"
#include "test_support.hpp"

namespace cdpr {
namespace {

double relative(double fast, double scalar) {
  if (fast == scalar) return 0.0;
  return std::abs(fast - scalar) / std::max(std::abs(scalar), 1e-300);
}

// Issue 6: every metric of the closed loop within 1e-9 relative of the reference path.
void expect_agreement(const Metrics& fast, const Metrics& scalar, const std::string& what) {
  EXPECT_LE(relative(fast.itae, scalar.itae), 1e-9) << what;
  EXPECT_LE(relative(fast.iae, scalar.iae), 1e-9) << what;
  EXPECT_LE(relative(fast.ise, scalar.ise), 1e-9) << what;
  EXPECT_LE(relative(fast.rmse, scalar.rmse), 1e-9) << what;
  EXPECT_LE(relative(fast.mae, scalar.mae), 1e-9) << what;
  EXPECT_EQ(fast.diverged, scalar.diverged) << what;
  EXPECT_EQ(fast.diverged_at, scalar.diverged_at) << what;
  EXPECT_EQ(fast.samples, scalar.samples) << what;
  EXPECT_EQ(fast.infeasible_fraction, scalar.infeasible_fraction) << what;
  ASSERT_EQ(fast.min_tension.has_value(), scalar.min_tension.has_value()) << what;
  if (scalar.min_tension) {
    EXPECT_LE(relative(*fast.min_tension + 1.0, *scalar.min_tension + 1.0), 1e-9) << what;
    EXPECT_LE(relative(*fast.max_tension, *scalar.max_tension), 1e-9) << what;
  }
}

// A random document: frame (4 cables, a random 6, or the 6- and 8-cable presets), trajectory, controller type and convention, actuation,
// substeps, disturbance and mass error; then kLanes random gain sets for it, every tunable parameter
// varied. Each lane is held to the reference path, and the one-lane rollout() with a series (the
// observed kernel) to the batch.
TEST(ClosedLoop, AgreesWithTheReferencePathOnRandomDocuments) {
  opt::Random rng(2024);
  std::mt19937_64 frames(99);
  const char* types[] = {"synergetic", "afsc", "afsmc", "pd"};
  int compared = 0, identical = 0;
  double worst = 0;
  constexpr int kDocuments = 100;
  for (int doc = 0; doc < kDocuments; ++doc) {
    nlohmann::json d;
    const bool six = rng.uniform() < 0.3;
    if (six && doc % 3 != 2) {  // the presets: a tension floor, and a fully constrained cube (the dual Newton method's cold starts fail there)
      d["plant"]["preset"] = doc % 3 == 0 ? "rectangle-6" : "cube-8";
    } else if (six) {
      const Frame f = test::random_frame(6, frames);
      for (const Vec3& a : f.anchors) d["plant"]["anchors"].push_back({a.x(), a.y(), a.z()});
      d["initial_state"]["position"] = {2.0, 2.0, 1.2};
      d["trajectory"] = {{"type", "line"}, {"start", {2.0, 2.0, 1.2}}, {"end", {2.4, 1.7, 1.5}}, {"duration", 1.0}};
    } else if (rng.uniform() < 0.5) {
      d["trajectory"] = {{"type", "circle"}, {"radius", rng.uniform(0.2, 0.9)}, {"angular_rate", rng.uniform(0.1, 1.0)}};
    }
    d["plant"]["actuation"] = rng.uniform() < 0.3 ? "ideal" : "cables";
    d["controller"]["type"] = types[doc % 4];
    d["controller"]["gain_convention"] = rng.uniform() < 0.2 ? "time_constant" : "rate";
    if (rng.uniform() < 0.3) d["controller"]["fuzzy"]["centers"] = {-0.7, -0.25, 0.0, 0.3, 0.5};  // uneven: direct form
    d["simulation"] = {{"duration", 1.5}, {"substeps", 1 + doc % 3}};
    d["scenarios"] = {{{"name", "s"}, {"mass_scale", rng.uniform(0.8, 1.3)}}};
    if (rng.uniform() < 0.6) d["scenarios"][0]["disturbance"] = {{"type", "sinusoid"}, {"frequency", rng.uniform(1, 20)}};
    const JobDocument job = parse_job_document(d);
    const ScenarioTables tables = make_tables(job.model, job.scenarios[0]);
    std::vector<ControllerModel> lanes(kLanes, job.controller);
    for (ControllerModel& c : lanes) {
      for (int a = 0; a < 3; ++a) {
        c.v(a) = rng.uniform(0.1, 100), c.w(a) = rng.uniform(0.1, 200);
        c.pd.kp(a) = rng.uniform(0, 5000), c.pd.kd(a) = rng.uniform(0, 500);
        c.sliding.lambda(a) = rng.uniform(0.1, 50), c.sliding.reaching_gain(a) = rng.uniform(0, 50);
        c.sliding.switching_gain(a) = rng.uniform(0, 10);
      }
      // Φ varied too: the kernel once divided by 1/(1/Φ), which differs from Φ in its last bit for
      // about 1 Φ in 40 (issue 11).
      c.sliding.boundary_layer = rng.uniform(0.001, 1);
      c.fuzzy.adaptation_rate = rng.uniform(0, 1e5);
    }
    std::vector<Metrics> fast(kLanes);
    rollout_batch(job.model, tables, lanes, fast);
    for (int l = 0; l < kLanes; ++l) {
      const Metrics scalar = oracle::reference_rollout(job.model, lanes[l], job.scenarios[0]);
      if (l == doc % kLanes) {  // the observed one-lane kernel: same bits, and the oracle's series
        std::vector<Sample> series, expected;
        const Metrics one = rollout(job.model, tables, lanes[l], &series);
        oracle::reference_rollout(job.model, lanes[l], job.scenarios[0], TensionMethod::automatic, &expected);
        EXPECT_EQ(one.itae, fast[l].itae);
        EXPECT_EQ(one.max_tension, fast[l].max_tension);
        ASSERT_EQ(series.size(), expected.size()) << doc;
        for (std::size_t k = 0; k < series.size(); ++k) {
          ASSERT_EQ(series[k].position, expected[k].position) << doc << " k=" << k;
          ASSERT_EQ(series[k].tensions, expected[k].tensions) << doc << " k=" << k;
          ASSERT_EQ(series[k].infeasible, expected[k].infeasible) << doc << " k=" << k;
        }
      }
      expect_agreement(fast[l], scalar, "document " + std::to_string(doc) + " lane " + std::to_string(l) + ": " + d.dump());
      ++compared;
      identical += fast[l].itae == scalar.itae && fast[l].rmse == scalar.rmse;
      for (auto [a, b] : {std::pair{fast[l].itae, scalar.itae}, {fast[l].iae, scalar.iae}, {fast[l].ise, scalar.ise},
                          {fast[l].rmse, scalar.rmse}, {fast[l].mae, scalar.mae}})
        worst = std::max(worst, relative(a, b));
    }
  }
  // The reference path writes the control laws, RK4 and the metrics again in Eigen vector
  // operations, in the same IEEE order as the closed loop's plain-double functions; the tension
  // closed form and the fuzzy axis are shared headers (tested on their own). The only fused
  // multiply-adds are explicit std::fma, so the two agree to the bit; the 1e-9 above is the issue's
  // requirement, this is what we get. (With the compiler fusing in the kernel alone, 1 lane in 3 200
  // of a 400-document run of this test drifted to 5e-7: rounding differences grow on chaotic documents.)
  RecordProperty("identical_lanes", identical);
  RecordProperty("worst_relative_difference", std::to_string(worst));
  EXPECT_EQ(compared, kDocuments * kLanes);
  EXPECT_EQ(identical, compared);
  std::printf("closed loop vs reference path: %d of %d lanes bit-identical, worst relative difference %.3g\n", identical,
              compared, worst);
}

// The paper frame, and the N ≥ 5 path (the dual Newton lanes with their warm starts and padding
// lanes): the cube preset, whose first step falls back, and the 6-cable preset on a circle so fast
// that half its steps are infeasible (a fallback and a cold restart on every one of them).
TEST(ClosedLoop, LanesAreIndependentOfTheirNeighboursAndOfTheBatchSize) {
  for (const char* text : {R"({"simulation": {"duration": 2},
      "scenarios": [{"name": "two", "mass_scale": 1.1, "disturbance": {"type": "sinusoid"}}]})",
                           R"({"plant": {"preset": "cube-8"}, "simulation": {"duration": 2}})",
                           R"({"plant": {"preset": "rectangle-6"}, "trajectory": {"angular_rate": 4.0},
      "simulation": {"duration": 2}, "checks": {"workspace": "off"}})"}) {
    const JobDocument job = parse_job_text(text);
    const ScenarioTables tables = make_tables(job.model, job.scenarios[0]);
    std::vector<ControllerModel> lanes(kLanes, job.controller);
    for (int l = 0; l < kLanes; ++l) lanes[l].w(1) = 10.0 + 20.0 * l;
    std::vector<Metrics> all(kLanes);
    rollout_batch(job.model, tables, lanes, all);
    for (int n = 1; n <= kLanes; ++n) {
      std::vector<ControllerModel> some(lanes.end() - n, lanes.end());
      std::vector<Metrics> part(n);
      rollout_batch(job.model, tables, some, part);
      for (int i = 0; i < n; ++i) {
        EXPECT_EQ(part[i].itae, all[kLanes - n + i].itae) << text << " n=" << n << " i=" << i;
        EXPECT_EQ(part[i].infeasible_fraction, all[kLanes - n + i].infeasible_fraction) << text << " n=" << n;
        EXPECT_EQ(part[i].max_tension, all[kLanes - n + i].max_tension) << text << " n=" << n;
      }
    }
  }
}

// The N = 4 closed form runs its second stage (λ, null vector) for every lane of a chunk as soon as one
// lane's least-norm tensions leave the box; the lanes that did not need it must not notice.
TEST(ClosedLoop, ALaneThatSlacksItsCablesLeavesItsNeighboursBitsAlone) {
  const JobDocument job = parse_job_text(R"({"simulation": {"duration": 3}})");
  const ScenarioTables tables = make_tables(job.model, job.scenarios[0]);
  std::vector<ControllerModel> lanes(kLanes, job.controller);
  for (int l = 0; l < kLanes; ++l) lanes[l].w(0) = 5.0 + 3.0 * l;
  lanes[3].v = Vec3(100, 100, 100), lanes[3].w = Vec3(100, 100, 100);  // asks for sideways forces cables cannot give
  std::vector<Metrics> all(kLanes);
  rollout_batch(job.model, tables, lanes, all);
  ASSERT_TRUE(all[3].min_tension.has_value());
  EXPECT_EQ(*all[3].min_tension, job.model.frame.tension_min) << "lane 3 must reach the lower bound";
  for (int l = 0; l < kLanes; ++l) {
    std::vector<Metrics> one(1);
    rollout_batch(job.model, tables, std::span(lanes).subspan(l, 1), one);
    EXPECT_EQ(one[0].itae, all[l].itae) << l;
    EXPECT_EQ(one[0].rmse, all[l].rmse) << l;
    EXPECT_EQ(*one[0].min_tension, *all[l].min_tension) << l;
    EXPECT_EQ(*one[0].max_tension, *all[l].max_tension) << l;
    EXPECT_EQ(one[0].infeasible_fraction, all[l].infeasible_fraction) << l;
  }
}

TEST(ClosedLoop, ADivergingLaneIsReportedAndLeavesTheOthersAlone) {
  const JobDocument job = parse_job_text(R"({"plant": {"actuation": "ideal"}, "controller": {"type": "synergetic"}})");
  const ScenarioTables tables = make_tables(job.model, job.scenarios[0]);
  std::vector<ControllerModel> lanes(3, job.controller);
  lanes[1].v = Vec3(1, 1, 1);
  lanes[1].w = Vec3(5000, 5000, 5000);  // Ts·w = 5: unstable
  std::vector<Metrics> out(3);
  rollout_batch(job.model, tables, lanes, out);
  EXPECT_TRUE(out[1].diverged);
  EXPECT_FALSE(out[0].diverged);
  for (int l = 0; l < 3; ++l)
    expect_agreement(out[l], oracle::reference_rollout(job.model, lanes[l], job.scenarios[0]), "lane");
  EXPECT_EQ(out[0].itae, out[2].itae);
}

}  // namespace
}  // namespace cdpr

namespace cdpr {
namespace {

// The closed form's tensions against the general active-set method, run by the reference path: an
// independent tension solver, not the same operations, so a tolerance rather than bits. Scenario one
// at the paper's gains, 4 cables, disturbed and with a mass error; and a six-cable frame.
TEST(ClosedLoop, AgreesWithTheGeneralTensionMethod) {
  for (const char* text :
       {R"({"scenarios": [{"name": "two", "mass_scale": 1.1, "disturbance": {"type": "sinusoid"}}]})",
        R"({"simulation": {"duration": 5}})",
        R"({"plant": {"anchors": [[0,0,3],[2,-0.5,3.2],[4,0,3],[4,4,3],[2,4.5,3.2],[0,4,3]]},
            "trajectory": {"type": "line", "start": [1.5, 1.5, 1.0], "end": [2.5, 2.5, 1.8], "duration": 3.0},
            "simulation": {"duration": 4.0}})"}) {
    const JobDocument job = parse_job_text(text);
    const Metrics fast = rollout(job.model, make_tables(job.model, job.scenarios[0]), job.controller);
    const Metrics general = oracle::reference_rollout(job.model, job.controller, job.scenarios[0], TensionMethod::general);
    EXPECT_LE(relative(fast.itae, general.itae), 1e-9) << text;
    EXPECT_LE(relative(fast.rmse, general.rmse), 1e-9) << text;
    EXPECT_LE(relative(fast.mae, general.mae), 1e-9) << text;
    EXPECT_LE(std::abs(*fast.max_tension - *general.max_tension), 1e-9 * *general.max_tension) << text;
    EXPECT_LE(std::abs(*fast.min_tension - *general.min_tension), 1e-9 * *general.max_tension) << text;
    EXPECT_EQ(fast.infeasible_fraction, general.infeasible_fraction) << text;
  }
}

// Gains from ranges where the loop mostly stays stable, every law's gains varied.
void random_moderate_gains(std::vector<ControllerModel>& lanes, opt::Random& rng) {
  for (ControllerModel& c : lanes)
    for (int a = 0; a < 3; ++a) {
      c.v(a) = rng.uniform(1, 30), c.w(a) = rng.uniform(1, 60);
      c.pd.kp(a) = rng.uniform(100, 3000), c.pd.kd(a) = rng.uniform(10, 300);
      c.sliding.lambda(a) = rng.uniform(1, 20), c.sliding.reaching_gain(a) = rng.uniform(0, 20);
    }
}

// Issue 26: documents whose commands the cables mostly cannot meet (circles run too fast for the
// frame, 4 to 8 cables, a tension floor, with and without §8's effects), where the lockstep nearest
// force (plant/nearest_force.hpp) answers: every lane bit-identical to the reference path, the
// observed one-lane rollout's series to the reference series, and the one-lane method rarely needed.
TEST(ClosedLoop, AgreesWithTheReferencePathWhereMostCommandsAreInfeasible) {
  opt::Random rng(26);
  const char* types[] = {"synergetic", "afsc", "afsmc", "pd"};
  const char* frames[] = {"paper-4", "rectangle-6", "cube-8"};
  double infeasible = 0, scalar[3] = {0, 0, 0}, steps = 0, frame_steps[3] = {0, 0, 0};
  constexpr int kDocuments = 24;
  for (int doc = 0; doc < kDocuments; ++doc) {
    nlohmann::json d;
    d["plant"]["preset"] = frames[doc % 3];
    d["plant"]["tension_limits"] = {rng.uniform(0.0, 10.0), rng.uniform(150.0, 400.0)};
    d["trajectory"] = {{"type", "circle"}, {"radius", rng.uniform(0.3, 0.8)}, {"angular_rate", rng.uniform(4.0, 8.0)}};
    d["controller"]["type"] = types[doc % 4];
    if (doc % 2 == 1) {
      d["sensing"] = {{"position_noise", 1e-4}, {"velocity", "difference"}, {"velocity_cutoff", 50.0}};
      d["plant"]["motor"]["time_constant"] = 0.01;
      d["simulation"]["delay_steps"] = 1 + doc % 3;
    }
    d["simulation"]["duration"] = 1.0;
    d["scenarios"] = {{{"name", "s"}, {"mass_scale", rng.uniform(0.9, 1.2)}, {"noise_seed", doc}}};
    const JobDocument job = parse_job_document(d);
    const ScenarioTables tables = make_tables(job.model, job.scenarios[0]);
    std::vector<ControllerModel> lanes(kLanes, job.controller);
    random_moderate_gains(lanes, rng);
    std::vector<Metrics> fast(kLanes);
    rollout_batch(job.model, tables, lanes, fast);
    for (int l = 0; l < kLanes; ++l) {
      const Metrics ref = oracle::reference_rollout(job.model, lanes[l], job.scenarios[0]);
      const std::string what = "document " + std::to_string(doc) + " lane " + std::to_string(l) + ": " + d.dump();
      expect_agreement(fast[l], ref, what);
      EXPECT_EQ(fast[l].itae, ref.itae) << what;
      EXPECT_EQ(fast[l].rmse, ref.rmse) << what;
      EXPECT_EQ(fast[l].min_tension, ref.min_tension) << what;
      EXPECT_EQ(fast[l].max_tension, ref.max_tension) << what;
      EXPECT_EQ(fast[l].max_tension_rate, ref.max_tension_rate) << what;
      const double k = fast[l].samples - 1;
      infeasible += fast[l].infeasible_fraction * k, steps += k;
      scalar[doc % 3] += fast[l].scalar_tension_steps, frame_steps[doc % 3] += k;
    }
    const int l = doc % kLanes;
    std::vector<Sample> series, expected;
    const Metrics one = rollout(job.model, tables, lanes[l], &series);
    oracle::reference_rollout(job.model, lanes[l], job.scenarios[0], TensionMethod::automatic, &expected);
    EXPECT_EQ(one.itae, fast[l].itae) << doc;
    EXPECT_EQ(one.scalar_tension_steps, fast[l].scalar_tension_steps) << doc;
    ASSERT_EQ(series.size(), expected.size()) << doc;
    for (std::size_t k = 0; k < series.size(); ++k) {
      ASSERT_EQ(series[k].position, expected[k].position) << doc << " k=" << k;
      ASSERT_EQ(series[k].tensions, expected[k].tensions) << doc << " k=" << k;
      ASSERT_EQ(series[k].infeasible, expected[k].infeasible) << doc << " k=" << k;
    }
  }
  std::printf("infeasible steps %.1f %%; steps left to the one-lane method: paper-4 %.3f %%, rectangle-6 %.3f %%, "
              "cube-8 %.3f %%\n", 100 * infeasible / steps, 100 * scalar[0] / frame_steps[0],
              100 * scalar[1] / frame_steps[1], 100 * scalar[2] / frame_steps[2]);
  EXPECT_GT(infeasible, 0.5 * steps) << "most commands are infeasible";
  EXPECT_LT(scalar[0], 0.001 * frame_steps[0]) << "the lanes answer almost all of paper-4's";
  EXPECT_LT(scalar[2], 0.01 * frame_steps[2]) << "and of cube-8's";
  // rectangle-6's anchors lie three in a line on each long side: its facets there are hexagons, where
  // T is not unique (plant/nearest_force.hpp answers them on the lanes too).
  EXPECT_LT(scalar[1], 0.001 * frame_steps[1]) << "and of rectangle-6's";
}

// model.md §8 in the closed loop: random documents with random effects (noise, quantisation,
// differencing, low-pass, delay, motor lag; 4 or 6 cables or ideal), every lane held to the reference
// path to the bit, and the observed one-lane rollout's series to the reference series.
TEST(ClosedLoop, AgreesWithTheReferencePathWithRealRobotEffects) {
  opt::Random rng(77);
  std::mt19937_64 frames(5);
  const char* types[] = {"synergetic", "afsc", "afsmc", "pd"};
  int compared = 0, identical = 0, diverged = 0;
  constexpr int kDocuments = 48;
  for (int doc = 0; doc < kDocuments; ++doc) {
    nlohmann::json d;
    if (rng.uniform() < 0.3) {
      if (doc % 3 == 2) {
        const Frame f = test::random_frame(6, frames);
        for (const Vec3& a : f.anchors) d["plant"]["anchors"].push_back({a.x(), a.y(), a.z()});
        d["initial_state"]["position"] = {2.0, 2.0, 1.2};
        d["trajectory"] = {{"type", "line"}, {"start", {2.0, 2.0, 1.2}}, {"end", {2.4, 1.7, 1.5}}, {"duration", 1.0}};
      } else {
        d["plant"]["preset"] = doc % 3 == 0 ? "rectangle-6" : "cube-8";
      }
    }
    d["plant"]["actuation"] = rng.uniform() < 0.25 ? "ideal" : "cables";
    if (rng.uniform() < 0.5) d["plant"]["motor"]["time_constant"] = rng.uniform(0.002, 0.05);
    d["controller"]["type"] = types[doc % 4];
    nlohmann::json& sense = d["sensing"];
    sense = nlohmann::json::object();
    if (rng.uniform() < 0.6) sense["position_noise"] = rng.uniform(0, 2e-4);
    if (rng.uniform() < 0.4) sense["position_resolution"] = rng.uniform(1e-6, 5e-5);
    if (rng.uniform() < 0.4) sense["velocity"] = "difference";
    else if (rng.uniform() < 0.5) sense["velocity_noise"] = rng.uniform(0, 2e-3);
    if (rng.uniform() < 0.5) sense["velocity_cutoff"] = rng.uniform(5, 200);
    d["simulation"] = {{"duration", 1.0}, {"substeps", 1 + doc % 2}, {"delay_steps", doc % 4}};
    d["scenarios"] = {{{"name", "s"}, {"mass_scale", rng.uniform(0.9, 1.2)}, {"noise_seed", doc}}};
    if (rng.uniform() < 0.5) d["scenarios"][0]["disturbance"] = {{"type", "sinusoid"}};
    const JobDocument job = parse_job_document(d);
    const ScenarioTables tables = make_tables(job.model, job.scenarios[0]);
    std::vector<ControllerModel> lanes(kLanes, job.controller);
    random_moderate_gains(lanes, rng);
    // The last lane is driven to diverge (Ts·w ≫ 2, or a huge PD or sliding gain): its metrics stop
    // at divergence in both paths, and its neighbours do not notice.
    ControllerModel& wild = lanes[kLanes - 1];
    wild.w = Vec3(5000, 5000, 5000), wild.pd.kp = Vec3(5e6, 5e6, 5e6), wild.sliding.reaching_gain = Vec3(5000, 5000, 5000);
    std::vector<Metrics> fast(kLanes);
    rollout_batch(job.model, tables, lanes, fast);
    // A part-full batch (n < kLanes: padding lanes, the 4-lane kernel) gives the same bits.
    const int n = 1 + doc % kLanes;
    std::vector<Metrics> part(static_cast<std::size_t>(n));
    rollout_batch(job.model, tables, std::span(lanes).first(static_cast<std::size_t>(n)), part);
    for (int l = 0; l < n; ++l) {
      EXPECT_EQ(part[l].itae, fast[l].itae) << doc << " n=" << n << " lane " << l;
      EXPECT_EQ(part[l].max_tension_rate, fast[l].max_tension_rate) << doc << " n=" << n << " lane " << l;
      EXPECT_EQ(part[l].min_tension, fast[l].min_tension) << doc << " n=" << n << " lane " << l;
    }
    for (int l = 0; l < kLanes; ++l) {
      const Metrics ref = oracle::reference_rollout(job.model, lanes[l], job.scenarios[0]);
      expect_agreement(fast[l], ref, "document " + std::to_string(doc) + " lane " + std::to_string(l) + ": " + d.dump());
      EXPECT_EQ(fast[l].max_tension_rate, ref.max_tension_rate) << doc << " " << l;
      ++compared;
      diverged += fast[l].diverged;
      identical += fast[l].itae == ref.itae && fast[l].rmse == ref.rmse && fast[l].max_tension_rate == ref.max_tension_rate;
    }
    const int l = doc % kLanes;
    std::vector<Sample> series, expected;
    const Metrics one = rollout(job.model, tables, lanes[l], &series);
    oracle::reference_rollout(job.model, lanes[l], job.scenarios[0], TensionMethod::automatic, &expected);
    EXPECT_EQ(one.itae, fast[l].itae) << doc;
    ASSERT_EQ(series.size(), expected.size()) << doc;
    for (std::size_t k = 0; k < series.size(); ++k) {
      ASSERT_EQ(series[k].position, expected[k].position) << doc << " k=" << k;
      ASSERT_EQ(series[k].tensions, expected[k].tensions) << doc << " k=" << k;
      ASSERT_EQ(series[k].infeasible, expected[k].infeasible) << doc << " k=" << k;
    }
  }
  EXPECT_EQ(identical, compared);
  EXPECT_GE(diverged, 8) << "the wild lane must diverge in some documents (cables bound the force, so not in all)";
  std::printf("closed loop vs reference path, with effects: %d of %d lanes bit-identical, %d diverged lanes\n",
              identical, compared, diverged);
}

// Every effect written out as off is the loop without effects, to the bit.
TEST(ClosedLoop, EffectsWrittenOutAsOffChangeNoBit) {
  for (const char* frame : {"", R"("anchors": [[0,0,3],[2,-0.5,3.2],[4,0,3],[4,4,3],[2,4.5,3.2],[0,4,3]],)"}) {
    const std::string plain = std::string(R"({"plant": {)") + frame + R"("actuation": "cables"}, "simulation": {"duration": 3},
        "scenarios": [{"name": "two", "mass_scale": 1.1, "disturbance": {"type": "sinusoid"}}]})";
    const std::string off = std::string(R"({"plant": {)") + frame + R"("actuation": "cables", "motor": {"time_constant": 0}},
        "sensing": {"position_noise": 0, "position_resolution": 0, "velocity": "exact", "velocity_noise": 0,
                    "velocity_cutoff": null},
        "simulation": {"duration": 3, "delay_steps": 0},
        "scenarios": [{"name": "two", "mass_scale": 1.1, "disturbance": {"type": "sinusoid"}, "noise_seed": 9}]})";
    const JobDocument a = parse_job_text(plain), b = parse_job_text(off);
    EXPECT_FALSE(b.model.effects());
    const Metrics ma = rollout(a.model, make_tables(a.model, a.scenarios[0]), a.controller);
    const Metrics mb = rollout(b.model, make_tables(b.model, b.scenarios[0]), b.controller);
    EXPECT_EQ(ma.itae, mb.itae);
    EXPECT_EQ(ma.rmse, mb.rmse);
    EXPECT_EQ(ma.max_tension, mb.max_tension);
    EXPECT_EQ(ma.max_tension_rate, mb.max_tension_rate);
  }
}

// A delayed double integrator: ideal actuation, no gravity, a constant reference, PD. With F held,
// RK4 is exact, so x_{k+1} = x_k + Ts v_k + Ts²/2 a_k, v_{k+1} = v_k + Ts a_k, a_k = τ_{k−d}/m
// (τ_j = kp e_j + kd ė_j, and the hover command 0 before the first arrives): the loop's positions
// follow this recurrence for d = 0..3.
TEST(ClosedLoop, ADelayedDoubleIntegratorFollowsItsRecurrence) {
  for (int d = 0; d <= 3; ++d) {
    const JobDocument job = parse_job_document({
        {"plant", {{"actuation", "ideal"}, {"gravity", 0.0}}},
        {"trajectory", {{"type", "line"}, {"start", {2.0, 2.0, 1.5}}, {"end", {2.0, 2.0, 1.5}}, {"duration", 1.0}}},
        {"initial_state", {{"position", {2.01, 2.0, 1.5}}}},
        {"controller", {{"type", "pd"}, {"pd", {{"kp", {400.0, 400.0, 400.0}}, {"kd", {40.0, 40.0, 40.0}}}}}},
        {"simulation", {{"duration", 0.5}, {"delay_steps", d}}}});
    std::vector<Sample> series;
    rollout(job.model, make_tables(job.model, job.scenarios[0]), job.controller, &series);
    const double Ts = 1e-3, m = 5.0, kp = 400, kd = 40;
    double x = 0.01, v = 0.0;
    std::vector<double> tau;
    for (std::size_t k = 0; k < series.size(); ++k) {
      EXPECT_NEAR(series[k].position.x() - 2.0, x, 1e-12) << "d=" << d << " k=" << k;
      tau.push_back(kp * (-x) + kd * (-v));
      const double a = k >= static_cast<std::size_t>(d) ? tau[k - d] / m : 0.0;
      x += Ts * v + 0.5 * Ts * Ts * a;
      v += Ts * a;
    }
  }
}

}  // namespace
}  // namespace cdpr
