#include "job/job_document.hpp"

#include <gtest/gtest.h>

#include <cctype>

#include "job/optimize.hpp"

namespace cdpr {
namespace {

TEST(JobDocument, EmptyDocumentIsThePapersScenarioOne) {
  const JobDocument j = parse_job_text("{}");
  EXPECT_EQ(j.model.frame.cables(), 4);
  EXPECT_EQ(j.model.frame.anchors[3], Vec3(4, 4, 3));
  EXPECT_EQ(j.model.frame.mass, 5.0);
  EXPECT_EQ(j.model.frame.actuation, Actuation::cables);
  EXPECT_EQ(j.model.frame.tension_max, 10000.0);
  EXPECT_EQ(j.controller.type, ControllerType::afsc);
  EXPECT_EQ(j.controller.gain_convention, GainConvention::rate);
  EXPECT_EQ(j.controller.w, Vec3(14.6230, 149.4794, 200.0));
  EXPECT_EQ(j.model.initial_state.position, Vec3(2.6, 2.0, 1.5));
  EXPECT_EQ(j.model.simulation.steps(), 20000);
  ASSERT_EQ(j.scenarios.size(), 1u);
  EXPECT_EQ(j.scenarios[0].name, "nominal");
  EXPECT_FALSE(j.scenarios[0].disturbed);
  EXPECT_EQ(j.cost.metric, Metric::itae);
}

TEST(JobDocument, FullSpecExampleParses) {
  const JobDocument j = parse_job_text(R"({
    "plant": {"anchors": [[0,0,3],[0,4,3],[4,0,3],[4,4,3]], "mass": 5.0, "gravity": 9.81,
              "actuation": "ideal", "tension_limits": [0.0, 10000.0]},
    "trajectory": {"type": "circle", "center": [1.8, 2.0, 1.5], "radius": 0.8,
                   "angular_rate": 0.3141592653589793, "phase": 0.0},
    "initial_state": {"position": [2.6, 2.0, 1.5], "velocity": [0, 0, 0]},
    "simulation": {"duration": 20.0, "control_period": 0.001, "substeps": 2},
    "controller": {"type": "afsc", "gain_convention": "time_constant",
                   "v": [12.4861, 5.8431, 11.6797], "w": [14.6230, 149.4794, 200.0],
                   "fuzzy": {"centers": [-0.6, -0.3, 0, 0.3, 0.6], "width": 0.1,
                             "output_centers": [-0.6, -0.3, 0, 0.3, 0.6], "input_scale": 1.0,
                             "adaptation_rate": 50}},
    "scenarios": [{"name": "nominal", "mass_scale": 1.0, "disturbance": null},
                  {"name": "two", "mass_scale": 1.1,
                   "disturbance": {"type": "sinusoid", "amplitude": [4,2,4], "frequency": 10, "phase": 0}}],
    "cost": {"metric": "rmse", "aggregate": "max"}})");
  EXPECT_EQ(j.model.frame.actuation, Actuation::ideal);
  EXPECT_EQ(j.model.simulation.substeps, 2);
  EXPECT_EQ(j.controller.gain_convention, GainConvention::time_constant);
  EXPECT_EQ(j.controller.fuzzy.adaptation_rate, 50.0);
  ASSERT_EQ(j.scenarios.size(), 2u);
  EXPECT_TRUE(j.scenarios[1].disturbed);
  EXPECT_EQ(j.scenarios[1].mass_scale, 1.1);
  EXPECT_EQ(j.cost.aggregate, Aggregate::max);
}

// null means "none" only where the document says so (disturbance, the optional stop limits);
// anywhere else it is an error naming the field, not a silent default (issue 11).
TEST(JobDocument, NullIsRefusedExceptWhereItMeansNone) {
  for (const char* text : {R"({"optimizer": null})", R"({"plant": {"mass": null}})", R"({"controller": {"fuzzy": null}})",
                           R"({"scenarios": [{"name": null}]})"}) {
    EXPECT_THROW(parse_job_text(text), JobError) << text;
  }
  try {
    parse_job_text(R"({"plant": {"mass": null}})");
  } catch (const JobError& e) {
    EXPECT_EQ(e.path(), "plant.mass");
  }
  const JobDocument job = parse_job_text(R"({"scenarios": [{"name": "a", "disturbance": null}],
      "optimizer": {"max_evaluations": null, "target_cost": null, "max_seconds": null}})");
  EXPECT_FALSE(job.scenarios[0].disturbed);
  EXPECT_FALSE(job.optimizer.run.stop.max_evaluations.has_value());
}

// The controller registry drives the document: for every type and every parameter it lists, the
// parameter is accepted by optimizer.parameters, x lands in that gain, the value's document key
// refuses a value that breaks the group's rule (naming the path), and so do its bounds.
TEST(JobDocument, EveryRegisteredParameterIsTunableAndValidated) {
  for (const ControllerInfo& info : controller_registry()) {
    for (const std::string& name : info.parameter_names()) {
      const ParameterRef ref = find_parameter(info, name);
      ASSERT_NE(ref.group, nullptr) << name;
      nlohmann::json d = {{"controller", {{"type", info.name}}}, {"optimizer", {{"parameters", {name}}}}};
      const JobDocument job = parse_job_document(d);
      ASSERT_EQ(job.optimizer.parameters.size(), 1u);
      EXPECT_EQ(job.optimizer.parameters[0].lower, ref.group->lower) << name;
      ControllerModel c = job.controller;
      const double x = 0.5 * (ref.group->lower + ref.group->upper);
      apply_parameters(job.optimizer.parameters, std::span(&x, 1), c);
      EXPECT_EQ(*ref.group->slot(c, ref.axis), x) << name;

      const std::string section = ref.group->section;
      nlohmann::json bad = {{"controller", {{"type", info.name}}}};
      nlohmann::json& holder = section.empty() ? bad["controller"] : bad["controller"][section];
      holder[ref.group->name] = ref.group->per_axis ? nlohmann::json{1.0, -1.0, 1.0} : nlohmann::json(-1.0);
      const std::string path = "controller." + (section.empty() ? "" : section + ".") + ref.group->name +
                               (ref.group->per_axis ? "[1]" : "");
      try {
        parse_job_document(bad);
        ADD_FAILURE() << path << " accepted -1";
      } catch (const JobError& e) {
        EXPECT_EQ(e.path(), path);
      }
      d["optimizer"]["bounds"][ref.group->name] = {-1.0, 1.0};
      try {
        parse_job_document(d);
        ADD_FAILURE() << name << " accepted bounds [-1, 1]";
      } catch (const JobError& e) {
        EXPECT_EQ(e.path(), std::string("optimizer.bounds.") + ref.group->name);
      }
    }
  }
}

// optimize reports the controller's own gain matrices: AFSMC's λ, k, η, not the synergetic v, w it
// does not use (issue 11).
TEST(JobDocument, OptimizeReportsTheGainsOfTheControllerType) {
  const JobDocument job = parse_job_text(R"({"controller": {"type": "afsmc"}, "simulation": {"duration": 0.2},
      "optimizer": {"population": 4, "iterations": 2, "parameters": ["lambda1", "boundary_layer"]}})");
  const nlohmann::json out = run_optimize(job);
  EXPECT_FALSE(out["gains"].contains("v"));
  EXPECT_FALSE(out["gains"].contains("w"));
  for (const char* g : {"lambda", "reaching_gain", "switching_gain"}) EXPECT_EQ(out["gains"][g].size(), 3u) << g;
  EXPECT_TRUE(out["gains"]["boundary_layer"].is_number());
  EXPECT_FALSE(out["gains"].contains("adaptation_rate"));  // a scalar, not tuned here
}

struct Rejected {
  const char* what;
  const char* document;
  const char* path;
  const char* message;  // a part of the message
};

class RejectedDocument : public ::testing::TestWithParam<Rejected> {};

TEST_P(RejectedDocument, NamesThePathAndWhatWasExpected) {
  const Rejected& r = GetParam();
  try {
    parse_job_text(r.document);
    FAIL() << r.what << ": accepted";
  } catch (const JobError& e) {
    EXPECT_EQ(e.path(), r.path) << r.what << ": " << e.what();
    EXPECT_NE(std::string(e.what()).find(r.message), std::string::npos) << r.what << ": " << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "one line";
  }
}

INSTANTIATE_TEST_SUITE_P(
    JobDocument, RejectedDocument,
    ::testing::Values(
        Rejected{"two anchors", R"({"plant": {"anchors": [[0,0,3],[4,4,3]]}})", "plant.anchors", "3 to 16"},
        Rejected{"collinear anchors", R"({"plant": {"anchors": [[0,0,3],[2,2,3],[4,4,3]]}})", "plant.anchors",
                 "collinear"},
        Rejected{"start above the anchors", R"({"initial_state": {"position": [2, 2, 3.5]}})",
                 "initial_state.position", "hold the end-effector at rest"},
        Rejected{"start outside the hull", R"({"initial_state": {"position": [5, 2, 1]}})", "initial_state.position",
                 "hold the end-effector at rest"},
        Rejected{"tension floor a suspended frame cannot hold", R"({"plant": {"tension_limits": [200, 1000]}})",
                 "initial_state.position", "T in [200, 1000] N"},
        Rejected{"zero mass", R"({"plant": {"mass": 0}})", "plant.mass", "> 0"},
        Rejected{"negative mass", R"({"plant": {"mass": -5}})", "plant.mass", "found -5"},
        Rejected{"mass not a number", R"({"plant": {"mass": "five"}})", "plant.mass", "a number"},
        Rejected{"zero control period", R"({"simulation": {"control_period": 0}})", "simulation.control_period",
                 "> 0"},
        Rejected{"too many steps", R"({"simulation": {"duration": 20000, "control_period": 0.001}})", "simulation",
                 "at most 10000000"},
        Rejected{"T_min > T_max", R"({"plant": {"tension_limits": [100, 10]}})", "plant.tension_limits",
                 "T_min <= T_max"},
        Rejected{"unknown actuation", R"({"plant": {"actuation": "cable"}})", "plant.actuation",
                 R"(one of "cables", "ideal", found "cable")"},
        Rejected{"unknown controller", R"({"controller": {"type": "pid"}})", "controller.type", "\"afsmc\""},
        Rejected{"unknown field", R"({"plant": {"mas": 5}})", "plant.mas", "unknown field"},
        Rejected{"unknown top-level field", R"({"planet": {}})", "planet", "unknown field"},
        Rejected{"short gain vector", R"({"controller": {"v": [1, 2]}})", "controller.v", "3 numbers"},
        Rejected{"anchor of two numbers", R"({"plant": {"anchors": [[0,0,3],[0,4,3],[4,0],[4,4,3]]}})",
                 "plant.anchors[2]", "3 numbers"},
        Rejected{"non-finite number", R"({"plant": {"gravity": 1e999}})", "plant.gravity", "finite"},
        Rejected{"malformed JSON", R"({"plant": {"mass": 5,}})", "", "malformed JSON"},
        Rejected{"duplicate key", R"({"plant": {"mass": 5, "mass": 6}})", "plant.mass", "duplicate"},
        Rejected{"fractional substeps", R"({"simulation": {"substeps": 1.5}})", "simulation.substeps", "integer"},
        Rejected{"empty scenarios", R"({"scenarios": []})", "scenarios", "non-empty"},
        Rejected{"duplicate scenario name", R"({"scenarios": [{"name": "a"}, {"name": "a"}]})", "scenarios[1].name",
                 "no other scenario"},
        Rejected{"non-positive gain", R"({"controller": {"w": [1, 0, 1]}})", "controller.w[1]", "> 0"},
        Rejected{"unknown disturbance field", R"({"scenarios": [{"disturbance": {"amplitud": [1,1,1]}}]})",
                 "scenarios[0].disturbance.amplitud", "unknown field"},
        Rejected{"document not an object", R"([1, 2])", "", "an object"},
        // Tuned bounds obey the value's own rule (issue 11): Φ = 0 is refused as a value, so [0, 1]
        // must be refused as its bounds, or the optimizer reaches Φ = 0.
        Rejected{"boundary layer bounds reaching 0",
                 R"({"controller": {"type": "afsmc"}, "optimizer": {"parameters": ["boundary_layer"], "bounds": {"boundary_layer": [0, 1]}}})",
                 "optimizer.bounds.boundary_layer", "lower > 0"},
        Rejected{"v bounds reaching 0", R"({"optimizer": {"bounds": {"v": [0, 10]}}})", "optimizer.bounds.v", "lower > 0"},
        Rejected{"negative switching gain bounds",
                 R"({"controller": {"type": "afsmc"}, "optimizer": {"parameters": ["switching_gain1"], "bounds": {"switching_gain1": [-1, 1]}}})",
                 "optimizer.bounds.switching_gain1", "lower >= 0"},
        // model.md §8 fields (issue 12).
        Rejected{"negative position noise", R"({"sensing": {"position_noise": -1e-4}})", "sensing.position_noise", ">= 0"},
        Rejected{"negative resolution", R"({"sensing": {"position_resolution": -1}})", "sensing.position_resolution", ">= 0"},
        Rejected{"negative motor time constant", R"({"plant": {"motor": {"time_constant": -0.01}}})",
                 "plant.motor.time_constant", ">= 0"},
        Rejected{"cutoff zero", R"({"sensing": {"velocity_cutoff": 0}})", "sensing.velocity_cutoff", "Nyquist"},
        Rejected{"cutoff above Nyquist", R"({"sensing": {"velocity_cutoff": 600}})", "sensing.velocity_cutoff", "Nyquist"},
        Rejected{"fractional delay", R"({"simulation": {"delay_steps": 1.5}})", "simulation.delay_steps", "integer"},
        Rejected{"negative delay", R"({"simulation": {"delay_steps": -1}})", "simulation.delay_steps", "integer"},
        Rejected{"unknown velocity mode", R"({"sensing": {"velocity": "kalman"}})", "sensing.velocity", "difference"},
        Rejected{"velocity noise with differencing", R"({"sensing": {"velocity": "difference", "velocity_noise": 0.01}})",
                 "sensing.velocity_noise", "difference"},
        Rejected{"negative noise seed", R"({"scenarios": [{"noise_seed": -3}]})", "scenarios[0].noise_seed", "integer"},
        Rejected{"unknown sensing field", R"({"sensing": {"position_nois": 1}})", "sensing.position_nois", "unknown"},
        Rejected{"floor above ceiling", R"({"cost": {"constraints": {"min_tension": 50, "max_tension": 10}}})",
                 "cost.constraints.min_tension", "below max_tension"},
        Rejected{"tension constraint without cables",
                 R"({"plant": {"actuation": "ideal"}, "cost": {"constraints": {"min_tension": 1}}})",
                 "cost.constraints.min_tension", "ideal"},
        Rejected{"infeasible fraction above 1", R"({"cost": {"constraints": {"max_infeasible_fraction": 2}}})",
                 "cost.constraints.max_infeasible_fraction", "fraction"},
        Rejected{"objectives without a multi-objective algorithm", R"({"optimizer": {"objectives": ["itae", "max_tension_rate"]}})",
                 "optimizer.objectives", "nsga2"},
        Rejected{"nsga2 without objectives", R"({"optimizer": {"algorithm": "nsga2"}})", "optimizer.objectives", "2 or more"},
        Rejected{"nsga2 with an odd population", R"({"optimizer": {"algorithm": "nsga2", "objectives": ["itae", "ise"], "population": 10}})",
                 "optimizer.population", "multiple of 4"},
        Rejected{"unknown objective", R"({"optimizer": {"algorithm": "nsga2", "objectives": ["itae", "comfort"]}})",
                 "optimizer.objectives[1]", "max_tension_rate"},
        Rejected{"nsga2 with constraints",
                 R"({"cost": {"constraints": {"min_tension": 1}}, "optimizer": {"algorithm": "nsga2", "objectives": ["itae", "ise"]}})",
                 "cost.constraints", "objective"},
        Rejected{"waypoint durations of wrong length",
                 R"({"trajectory": {"type": "waypoints", "points": [[2,2,1],[2,2.5,1]], "durations": [1, 2]}})",
                 "trajectory.durations", "1 numbers"}),
    [](const ::testing::TestParamInfo<Rejected>& info) {
      std::string name;
      for (const char* c = info.param.what; *c; ++c) name += std::isalnum(static_cast<unsigned char>(*c)) ? *c : '_';
      return name;
    });

}  // namespace
}  // namespace cdpr
