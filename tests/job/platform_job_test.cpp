// Issue 25: a rigid platform (model.md §9) from the job document — plant.platform and the platform
// presets, six-entry gains and v1..v6, w1..w6, the reference's orientation, the cost's orientation
// weight, the moment disturbance — through simulate, the tuning problem and the workspace check.
#include <gtest/gtest.h>

#include <sstream>

#include "job/job_document.hpp"
#include "job/optimize.hpp"
#include "job/presets.hpp"
#include "job/report.hpp"
#include "job/tuning_problem.hpp"
#include "job/workspace_check.hpp"
#include "job/workspace_map.hpp"
#include "plant/platform_presets.hpp"

namespace cdpr {
namespace {

using nlohmann::json;

// The field a document is refused at and the message, or "(accepted)" for both.
std::pair<std::string, std::string> refusal(const json& document) {
  try {
    parse_job_document(document);
  } catch (const JobError& e) {
    return {e.path(), e.what()};
  }
  return {"(accepted)", "(accepted)"};
}
std::string path_of(const json& document) { return refusal(document).first; }
std::string message_of(const json& document) { return refusal(document).second; }

json preset(const std::string& name, double duration = 2.0) {
  return {{"plant", {{"preset", name}}}, {"simulation", {{"duration", duration}}}};
}

// A platform preset in a document is the platform loop on the preset's data, with §9's defaults: the
// preset's circle and rotation, the start on the reference at rest, the paper's gains repeated.
TEST(PlatformJob, APresetRunsTheOneLaneLoopOnItsOwnData) {
  for (const PlatformPreset& p : platform_presets()) {
    SCOPED_TRACE(p.name);
    const JobDocument job = parse_job_document(preset(p.name));
    ASSERT_TRUE(job.platform);
    EXPECT_EQ(job.platform->platform.attachments, p.platform.attachments);
    EXPECT_EQ(job.platform->platform.inertia, p.platform.inertia);
    EXPECT_EQ(job.model.initial_state.position, p.start) << "the default circle starts at the preset's hover pose";
    EXPECT_EQ(job.platform->initial_orientation, Quat(1, 0, 0, 0));
    EXPECT_EQ(job.platform->orientation_weight, p.platform.radius()) << "§9: λ = ℓ by default";
    EXPECT_GT(job.platform->orientation.amplitude, 0.0);
    const ControllerInfo& info = controller_info(job.controller.type);
    EXPECT_EQ(job.optimizer.parameters.size(), info.default_parameters(6).size());
    EXPECT_EQ(job.optimizer.parameters.size(), 12u) << "AFSC on a platform: v1..v6, w1..w6";

    ControllerModel c;
    c.nominal_mass = p.frame.mass;
    const PlatformMetrics direct = platform_rollout(platform_model(job), c, PlatformGains::repeated(c));
    const json out = simulate_json(job);
    const json& m = out["scenarios"][0]["metrics"];
    EXPECT_EQ(m["itae"].get<double>(), direct.position.itae);
    EXPECT_EQ(m["itae_orientation"].get<double>(), direct.itae_orientation);
    EXPECT_EQ(m["mae_orientation"].get<double>(), direct.mae_orientation);
    EXPECT_GT(direct.itae_orientation, 0.0);
    EXPECT_EQ(out["checks"]["workspace"]["status"], "passed");
  }
}

TEST(PlatformJob, PlantPlatformFieldsOverThePresetAndWrittenOutRunTheSame) {
  const FramePreset& p = *find_preset("ipanema-3");
  const json listed = preset_json(p);
  ASSERT_TRUE(listed["plant"].contains("platform"));
  EXPECT_EQ(listed["plant"]["platform"]["attachments"].size(), 8u);
  EXPECT_EQ(listed["plant"]["platform"]["inertia"].size(), 6u);
  // Without the preset, the listed fields are the same robot.
  const json by_fields = {{"plant", listed["plant"]}, {"trajectory", listed["trajectory"]},
                          {"simulation", {{"duration", 1.0}}}};
  EXPECT_EQ(simulate_json(parse_job_document(by_fields)).dump(), simulate_json(parse_job_document(preset("ipanema-3", 1.0))).dump());
  // plant.platform over a preset: a heavier body about the CoM changes the result.
  json heavier = preset("ipanema-3", 1.0);
  heavier["plant"]["platform"] = {{"inertia", {10, 2, 9}}};
  const JobDocument h = parse_job_document(heavier);
  EXPECT_EQ(h.platform->platform.inertia, inertia_tensor({10, 2, 9}));
  EXPECT_EQ(h.platform->platform.attachments, p.platform->attachments);
  EXPECT_NE(simulate_json(h)["scenarios"][0]["metrics"]["itae_orientation"],
            simulate_json(parse_job_document(preset("ipanema-3", 1.0)))["scenarios"][0]["metrics"]["itae_orientation"]);
}

// §9: a platform needs N ≥ 6, rank 6 and a feasible hover at the start; the field named is plant.platform.
TEST(PlatformJob, AFourCablePlatformAndAnUnholdableStartAreRefusedNamingPlantPlatform) {
  const json four = json::parse(R"({"plant": {"platform": {"attachments": [[0.1, 0.1, 0], [0.1, -0.1, 0], [-0.1, 0.1, 0], [-0.1, -0.1, 0]]}}})");
  EXPECT_EQ(path_of(four), "plant.platform");
  EXPECT_NE(message_of(four).find("at least 6 cables"), std::string::npos) << message_of(four);
  json missing = preset("cogiro");
  missing["plant"]["platform"] = {{"attachments", {{0, 0, 0}}}};
  EXPECT_EQ(path_of(missing), "plant.platform.attachments");
  json flat = preset("cogiro");
  flat["plant"]["platform"] = {{"inertia", {1, 2}}};
  EXPECT_EQ(path_of(flat), "plant.platform.inertia");
  json outside = preset("cogiro");
  outside["initial_state"] = {{"position", {0, 0, 7}}};  // above the anchors of a suspended frame
  EXPECT_EQ(path_of(outside), "plant.platform");
  json zero = preset("cogiro");
  zero["initial_state"] = {{"orientation", {0, 0, 0, 0}}};
  EXPECT_EQ(path_of(zero), "initial_state.orientation");
  json negative = preset("cogiro");
  negative["sensing"] = {{"orientation_noise", -1e-3}};
  EXPECT_EQ(path_of(negative), "sensing.orientation_noise");
  json point = json::parse(R"({"sensing": {"orientation_noise": 1e-3}})");
  EXPECT_EQ(path_of(point), "sensing.orientation_noise") << "a point mass has no orientation to measure";
  EXPECT_NE(message_of(point).find("plant.platform"), std::string::npos) << message_of(point);
  json zero_r0 = preset("ipanema-2");
  zero_r0["trajectory"] = {{"orientation", {0, 0, 0, 0}}};
  EXPECT_EQ(path_of(zero_r0), "trajectory.orientation") << "not initial_state.orientation, which defaults to R_d(0)";
  json zero_axis = preset("ipanema-2");
  zero_axis["trajectory"] = {{"rotation", {{"axis", {0, 0, 0}}, {"amplitude", 0.1}, {"frequency", 0.1}}}};
  EXPECT_EQ(path_of(zero_axis), "trajectory.rotation.axis");
  json ise = preset("cogiro");
  ise["cost"] = {{"metric", "ise"}};
  EXPECT_EQ(path_of(ise), "cost.metric");
  json nsga = preset("cogiro");
  nsga["optimizer"] = {{"algorithm", "nsga2"}, {"objectives", {"max_tension", "ise"}}, {"population", 8}};
  EXPECT_EQ(path_of(nsga), "optimizer.objectives[1]") << "a platform's orientation has no ISE, as for cost.metric";
}

// §8 with §9's sensing from the document: the platform loop measures what `sensing` says, the job's
// metrics are the kernel's on that model, the noise is the scenario's (noise_seed), and its cost is a
// deterministic function of the gains.
TEST(PlatformJob, SensingFromTheDocumentReachesThePlatformLoop) {
  json doc = preset("cogiro", 1.0);
  doc["sensing"] = {{"position_noise", 2e-4}, {"orientation_noise", 1e-3}, {"velocity", "difference"},
                    {"velocity_cutoff", 40}, {"position_resolution", 1e-5}};
  doc["scenarios"] = {{{"name", "a"}, {"noise_seed", 1}}, {{"name", "b"}, {"noise_seed", 2}}};
  const JobDocument job = parse_job_document(doc);
  const PlatformModel m = platform_model(job);
  EXPECT_EQ(m.sensing.orientation_noise, 1e-3);
  EXPECT_EQ(m.sensing.velocity, VelocityEstimate::difference);
  const json out = simulate_json(job);
  ControllerModel c = job.controller;
  const PlatformGains g = platform_gains(job.controller, job.platform->rotation);
  for (int i = 0; i < 2; ++i) {
    const PlatformMetrics direct = platform_rollout(m, c, g, job.scenarios[static_cast<std::size_t>(i)]);
    EXPECT_EQ(out["scenarios"][i]["metrics"]["itae"].get<double>(), direct.position.itae) << i;
    EXPECT_EQ(out["scenarios"][i]["metrics"]["itae_orientation"].get<double>(), direct.itae_orientation) << i;
  }
  EXPECT_NE(out["scenarios"][0]["metrics"]["itae"], out["scenarios"][1]["metrics"]["itae"]) << "two noise seeds";
  EXPECT_EQ(simulate_json(parse_job_document(doc)).dump(), out.dump()) << "common random numbers";
  json plain = doc;
  plain.erase("sensing");
  EXPECT_NE(simulate_json(parse_job_document(plain))["scenarios"][0]["metrics"]["itae"], out["scenarios"][0]["metrics"]["itae"]);
}

// Ideal actuation on a platform (§9: the wrench command itself): accepted, no workspace check applies
// (no cables), no tension range, no infeasible step; the loop is the kernel's on that model.
TEST(PlatformJob, IdealActuationRunsTheWrenchCommandWithoutCables) {
  json doc = preset("ipanema-2", 1.0);
  doc["plant"]["actuation"] = "ideal";
  const JobDocument job = parse_job_document(doc);
  const json out = simulate_json(job);
  EXPECT_EQ(out["checks"]["workspace"]["status"], "not_applicable");
  const json& m = out["scenarios"][0]["metrics"];
  EXPECT_TRUE(m["min_tension"].is_null());
  EXPECT_TRUE(m["max_tension"].is_null());
  EXPECT_EQ(m["infeasible_fraction"].get<double>(), 0.0);
  const PlatformMetrics direct = platform_rollout(platform_model(job), job.controller,
                                                  platform_gains(job.controller, job.platform->rotation));
  EXPECT_EQ(m["itae"].get<double>(), direct.position.itae);
  EXPECT_EQ(m["itae_orientation"].get<double>(), direct.itae_orientation);
  json cables = preset("ipanema-2", 1.0);
  EXPECT_NE(simulate_json(parse_job_document(cables))["scenarios"][0]["metrics"]["itae"], m["itae"]);
}

// nsga2 on a platform: each candidate's objectives are §9's loop on its gains, the tracking one with
// λ × the orientation's (as the cost), the tension one on the applied tensions; a short run gives a
// Pareto front whose every point is that candidate's values.
TEST(PlatformJob, MultiObjectiveRunsReadTheOrientationAsTheCostDoes) {
  json doc = preset("ipanema-3", 0.5);
  doc["cost"] = {{"orientation_weight", 0.5}};
  doc["optimizer"] = {{"algorithm", "nsga2"}, {"objectives", {"iae", "max_tension_rate"}}, {"population", 8},
                      {"iterations", 3}, {"threads", 1}};
  const JobDocument job = parse_job_document(doc);
  const TuningProblem p(job);
  ASSERT_EQ(p.objectives(), 2);
  std::vector<double> xs;
  for (int c = 0; c < 3; ++c)
    for (int i = 0; i < 12; ++i) xs.push_back((5.0 + i) * (1.0 + 0.2 * c));
  std::vector<double> out(6);
  p.evaluate_term_objectives_batch(xs, 3, 0, out);
  for (int c = 0; c < 3; ++c) {
    const PlatformMetrics m = p.platform_metrics(std::span(xs).subspan(12 * c, 12), 0);
    EXPECT_EQ(out[2 * c], m.position.iae + 0.5 * m.iae_orientation) << "candidate " << c;
    EXPECT_EQ(out[2 * c + 1], m.position.max_tension_rate) << "candidate " << c;
  }
  const json result = run_optimize(job);
  ASSERT_GT(result["pareto_front"].size(), 0u);
  for (const json& point : result["pareto_front"]) {
    std::vector<double> x;
    for (const TunedParameter& t : job.optimizer.parameters) x.push_back(point["parameters"][t.name].get<double>());
    const PlatformMetrics m = p.platform_metrics(x, 0);
    EXPECT_EQ(point["objectives"]["iae"].get<double>(), m.position.iae + 0.5 * m.iae_orientation);
    EXPECT_EQ(point["objectives"]["max_tension_rate"].get<double>(), m.position.max_tension_rate);
  }
}

TEST(PlatformJob, PerAxisGainsHaveSixEntriesOnAPlatformAndThreeOnAPointMass) {
  json three = preset("cogiro");
  three["controller"] = {{"v", {1, 2, 3}}};
  EXPECT_EQ(path_of(three), "controller.v");
  EXPECT_NE(message_of(three).find("6 entries for a platform"), std::string::npos) << message_of(three);
  json pd = preset("cogiro");
  pd["controller"] = {{"w", {1, 2, 3, 4, 5, -1}}};
  EXPECT_EQ(path_of(pd), "controller.w[5]");
  EXPECT_EQ(path_of(json::parse(R"({"controller": {"v": [1, 2, 3, 4, 5, 6]}})")), "controller.v");

  json six = preset("cogiro");
  six["controller"] = {{"v", {1, 2, 3, 4, 5, 6}}, {"sliding", {{"lambda", {7, 8, 9, 10, 11, 12}}}}};
  const JobDocument job = parse_job_document(six);
  EXPECT_EQ(job.controller.v, Vec3(1, 2, 3));
  EXPECT_EQ(job.platform->rotation.v, Vec3(4, 5, 6));
  EXPECT_EQ(job.platform->rotation.w, job.controller.w) << "w not given: the paper's repeated";
  const PlatformGains g = platform_gains(job.controller, job.platform->rotation);
  for (int a = 0; a < 6; ++a) EXPECT_EQ(g.slots[0][a], a + 1.0);

  // The parameters v4..v6 are the rotational axes; v7 does not exist.
  json names = preset("cogiro");
  names["optimizer"] = {{"parameters", {"v1", "v6", "w4"}}};
  const JobDocument n = parse_job_document(names);
  ASSERT_EQ(n.optimizer.parameters.size(), 3u);
  EXPECT_EQ(n.optimizer.parameters[1].axis, 5);
  names["optimizer"]["parameters"] = {"v7"};
  EXPECT_EQ(path_of(names), "optimizer.parameters[0]");
  EXPECT_EQ(path_of(json::parse(R"({"optimizer": {"parameters": ["v4"]}})")), "optimizer.parameters[0]")
      << "a point mass has v1..v3";
}

TEST(PlatformJob, OrientationFieldsOnAPointMassAreRefusedNamingTheField) {
  EXPECT_EQ(path_of(json::parse(R"({"trajectory": {"rotation": {"axis": [0, 0, 1], "amplitude": 0.1, "frequency": 0.1}}})")),
            "trajectory.rotation");
  EXPECT_EQ(path_of(json::parse(R"({"trajectory": {"orientation": [1, 0, 0, 0]}})")), "trajectory.orientation");
  EXPECT_EQ(path_of(json::parse(R"({"initial_state": {"angular_velocity": [0, 0, 1]}})")), "initial_state.angular_velocity");
  EXPECT_EQ(path_of(json::parse(R"({"cost": {"orientation_weight": 1.0}})")), "cost.orientation_weight");
  EXPECT_EQ(path_of(json::parse(R"({"scenarios": [{"name": "d", "disturbance": {"moment_amplitude": [1, 0, 0]}}]})")),
            "scenarios[0].disturbance.moment_amplitude");
}

TEST(PlatformJob, TheReferenceOrientationAndInitialStateComeFromTheDocument) {
  json doc = preset("ipanema-2");
  const double c = std::cos(0.1), s = std::sin(0.1);  // 0.2 rad about z
  doc["trajectory"] = {{"orientation", {2 * c, 0, 0, 2 * s}}, {"rotation", nullptr}};  // not unit: normalised
  const JobDocument job = parse_job_document(doc);
  EXPECT_EQ(job.platform->orientation.amplitude, 0.0) << "rotation: null turns the preset's off";
  EXPECT_NEAR((job.platform->initial_orientation - Quat(c, 0, 0, s)).norm(), 0.0, 1e-15) << "q(0) = R_d(0)";
  doc["initial_state"] = {{"orientation", {1, 0, 0, 0}}, {"angular_velocity", {0, 0, 0.01}}};
  const JobDocument turned = parse_job_document(doc);
  EXPECT_EQ(turned.platform->initial_orientation, Quat(1, 0, 0, 0));
  EXPECT_EQ(turned.platform->initial_angular_velocity, Vec3(0, 0, 0.01));
  // Starting 0.2 rad off the reference: the orientation error starts there and the loop brings it back.
  std::vector<PlatformSample> series;
  simulate_json(turned, nullptr, &series);
  ASSERT_FALSE(series.empty());
  EXPECT_NEAR(series.front().theta, 0.2, 1e-12);
  EXPECT_LT(series.back().theta, 1e-3);
}

// The tuning problem's cost is §9's metric + λ·metric_orientation of the loop simulate runs; the
// batch gives each candidate the cost it has alone; v4 moves only the rotational axis.
TEST(PlatformJob, TheTuningCostIsTheMetricPlusLambdaTimesTheOrientationsAndBatchesAgree) {
  json doc = preset("cogiro", 1.0);
  doc["scenarios"] = {{{"name", "nominal"}},
                      {{"name", "pushed"}, {"mass_scale", 1.2},
                       {"disturbance", {{"amplitude", {20, 0, 10}}, {"moment_amplitude", {0, 5, 0}}, {"frequency", 3}}}}};
  doc["cost"] = {{"metric", "iae"}, {"orientation_weight", 0.25}};
  const JobDocument job = parse_job_document(doc);
  const TuningProblem p(job);
  ASSERT_EQ(p.dimension(), 12);
  std::vector<double> x(12);
  for (int i = 0; i < 12; ++i) x[i] = 5.0 + i;
  for (int term = 0; term < 2; ++term) {
    const PlatformMetrics m = p.platform_metrics(x, term);
    EXPECT_EQ(p.evaluate_term(x, term), m.position.iae + 0.25 * m.iae_orientation);
  }
  EXPECT_NE(p.platform_metrics(x, 0).iae_orientation, p.platform_metrics(x, 1).iae_orientation)
      << "the second scenario's mass, force and moment act";
  std::vector<double> xs;
  for (int c = 0; c < 3; ++c)
    for (int i = 0; i < 12; ++i) xs.push_back(x[i] * (1.0 + 0.1 * c));
  std::vector<double> out(3);
  p.evaluate_term_batch(xs, 3, 1, out);
  for (int c = 0; c < 3; ++c) {  // each candidate's cost is §9's loop on its own gains, built here independently
    const std::span<const double> xc = std::span(xs).subspan(12 * c, 12);
    ControllerModel translation = job.controller, rotation = job.platform->rotation;
    for (int i = 0; i < 3; ++i)  // v1..v6, w1..w6: translation then rotation
      translation.v(i) = xc[i], rotation.v(i) = xc[3 + i], translation.w(i) = xc[6 + i], rotation.w(i) = xc[9 + i];
    const PlatformMetrics m = platform_rollout(platform_model(job), translation, platform_gains(translation, rotation),
                                               job.scenarios[1]);
    EXPECT_EQ(out[c], m.position.iae + 0.25 * m.iae_orientation) << "candidate " << c;
  }
  std::vector<double> rotated = x;
  rotated[3] *= 2;  // v4: rotation about x
  const PlatformMetrics a = p.platform_metrics(x, 0), b = p.platform_metrics(rotated, 0);
  EXPECT_NE(a.iae_orientation, b.iae_orientation);
  EXPECT_EQ(p.controller_at(rotated).v, p.controller_at(x).v) << "v4 is not a translational gain";
  EXPECT_EQ(p.rotation_at(rotated).v(0), 2 * x[3]);
}

// scenarios[].disturbance.moment_amplitude alone (same force, mass, frequency) turns the platform.
TEST(PlatformJob, TheMomentDisturbanceAloneActsOnTheOrientation) {
  json doc = preset("ipanema-3", 1.0);
  doc["scenarios"] = json::parse(R"([{"name": "force", "disturbance": {"amplitude": [5, 0, 0]}},
      {"name": "force and moment", "disturbance": {"amplitude": [5, 0, 0], "moment_amplitude": [0, 0, 3]}}])");
  const json out = simulate_json(parse_job_document(doc));
  const json &a = out["scenarios"][0]["metrics"], &b = out["scenarios"][1]["metrics"];
  EXPECT_GT(b["itae_orientation"].get<double>(), 2 * a["itae_orientation"].get<double>());
}

TEST(PlatformJob, TheSeriesCarriesTheOrientationsAndTheta) {
  const JobDocument job = parse_job_document(preset("ipanema-2", 0.01));
  const json answer = json::parse(simulate_text(job, true));
  const json& s = answer["series"];
  for (const char* key : {"orientation", "reference_orientation", "theta", "position", "tensions"})
    ASSERT_TRUE(s.contains(key)) << key;
  ASSERT_EQ(s["t"].size(), 11u);
  EXPECT_EQ(s["orientation"][0].size(), 4u);
  EXPECT_EQ(s["tensions"][0].size(), 8u);
  // The text written directly is the JSON tree's dump, byte for byte.
  EXPECT_EQ(answer.dump(), simulate_text(job, true));
  std::vector<PlatformSample> series;
  simulate_json(job, nullptr, &series);
  std::ostringstream csv;
  write_series_csv(csv, series, 8);
  const std::string header = csv.str().substr(0, csv.str().find('\n'));
  EXPECT_EQ(header, "t,x,y,z,qw,qx,qy,qz,xd,yd,zd,qdw,qdx,qdy,qdz,ex,ey,ez,error,theta,T1,T2,T3,T4,T5,T6,T7,T8,infeasible");
}

// §9's workspace check: the moments of the reference's rotation join the force box; a rotation the
// cables cannot follow is refused before any budget is spent, or reported under "warn".
TEST(PlatformJob, TheWorkspaceCheckAddsTheRotationsMomentsAndRefusesWhatTheCablesCannotHold) {
  const JobDocument calm = parse_job_document(preset("ipanema-2"));
  const WrenchBox box = required_wrenches(calm);
  EXPECT_EQ(box.center(2), calm.model.frame.mass * calm.model.frame.gravity);
  EXPECT_GT(box.half_widths.tail<3>().norm(), 0.0) << "the rotation's ω̇_d needs moments";
  json fast = preset("ipanema-2");
  fast["trajectory"] = {{"rotation", {{"axis", {0, 0, 1}}, {"amplitude", 0.8}, {"frequency", 2.0}}}};
  EXPECT_EQ(path_of(fast), "(accepted)") << "parsing accepts it; the check runs before a command";
  try {
    simulate_json(parse_job_document(fast));
    ADD_FAILURE() << "expected the workspace check to refuse it";
  } catch (const JobError& e) {
    EXPECT_EQ(e.path(), "trajectory");
    EXPECT_NE(std::string(e.what()).find("reference orientation"), std::string::npos) << e.what();
  }
  fast["checks"] = {{"workspace", "warn"}};
  const json warned = run_checks(parse_job_document(fast))["workspace"];
  EXPECT_EQ(warned["status"], "failed");
  EXPECT_LT(warned["min_margin"].get<double>(), 0.0);
  EXPECT_EQ(warned["violation"]["wrench"].size(), 6u);
}

// §9's constant-orientation workspace map: each node is the wrench margin of the document's wrench
// box with the CoM there at R_d(0); the trajectory's own start is inside it; a platform's points
// count kPlatformPointCost each against the cap.
TEST(PlatformJob, TheWorkspaceMapIsTheWrenchMarginAtTheReferenceOrientation) {
  const JobDocument job = parse_job_document(preset("ipanema-3", 1.0));
  WorkspaceMapOptions options;
  options.step = 1.0;
  options.slices = {1.3};
  const WorkspaceMap map = workspace_map(job, options, "grid");
  ASSERT_TRUE(map.wrench_box);
  EXPECT_EQ(map.orientation, Quat(1, 0, 0, 0));
  const WrenchBox box = required_wrenches(job);
  EXPECT_EQ(map.wrench_box->half_widths, box.half_widths);
  const Platform& body = job.platform->platform;
  WrenchMatrix W;
  int checked = 0, feasible = 0;
  for (int k = 0; k < map.grid.nz; ++k)
    for (int j = 0; j < map.grid.ny; ++j)
      for (int i = 0; i < map.grid.nx; i += 3) {
        wrench_matrix(job.model.frame, body, map.grid.point(i, j, k), Mat3::Identity(), W);
        const double m = wrench_capacity_margin(W, job.model.frame.tension_min, job.model.frame.tension_max, body.radius(), box).margin;
        EXPECT_EQ(map.grid.at(i, j, k), m);
        ++checked, feasible += m >= 0;
      }
  EXPECT_GT(checked, 100);
  EXPECT_GT(feasible, 0);
  EXPECT_GT(map.feasible_fraction, 0.0);
  EXPECT_LT(map.feasible_fraction, 1.0);
  ASSERT_EQ(map.slices.size(), 1u);
  const json out = workspace_json(job, map);
  EXPECT_EQ(out["wrench_box"]["half_widths"].size(), 6u);
  EXPECT_EQ(out["checks"]["workspace"]["status"], "passed");
  EXPECT_NE(workspace_svg(job, map).find("moments"), std::string::npos);
  // The cap counts a platform's points at their cost.
  options.step = 0.25;
  options.max_points = 1'000'000;
  try {
    workspace_map(job, options, "grid");
    ADD_FAILURE() << "expected the cap to refuse it";
  } catch (const JobError& e) {
    EXPECT_EQ(e.path(), "grid");
    EXPECT_NE(std::string(e.what()).find("a platform's points count"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cdpr
