#pragma once
// The job document (shared/spec/job-document.md): parsed and validated in one place for the CLI and
// the HTTP service. Every field is optional and defaults to the paper's setup (scenario one).
#include <nlohmann/json.hpp>
#include <span>
#include <string_view>
#include <vector>

#include "job/json_reader.hpp"
#include "optimizer/dragonfly.hpp"
#include "optimizer/test_functions.hpp"
#include "rollout/rollout.hpp"

namespace cdpr {

struct CostOptions {
  Metric metric = Metric::itae;
  Aggregate aggregate = Aggregate::mean;
  Constraints constraints;  // none by default
};

/// One controller parameter the optimizer searches, with its bounds (optimizer.parameters/bounds).
struct TunedParameter {
  std::string name;  // "v2", "adaptation_rate", "kp1", …
  double lower = 0.1, upper = 100.0;
  const GainGroup* group = nullptr;  // in the controller registry (controller/controller.hpp)
  int axis = -1;                     // 0..2 for per-axis groups
};

struct OptimizerSpec {
  std::string algorithm = "da";
  opt::DragonflyOptions dragonfly;       // population, iterations, seed, variant and stop conditions
  std::vector<TunedParameter> parameters;  // resolved against the controller type, bounds applied
  int threads = 0;                       // 0 = all cores
  std::vector<Objective> objectives;     // multi-objective algorithms (nsga2) only; empty: the cost
};

/// `problem`: the tuning problem (default) or a standard test function.
struct ProblemSpec {
  bool function = false;
  opt::TestFunction name = opt::TestFunction::sphere;
  int dim = 10;
  std::vector<double> shift;  // dim values
  double lower = -100, upper = 100;
};

/// checks.workspace: what a trajectory that leaves the wrench-feasible workspace does (issue 14,
/// job/workspace_check.hpp): "error" (default) refuses the job, "warn" runs it and says so in the
/// result, "off" skips the check.
enum class WorkspaceCheck { error, warn, off };

struct ChecksSpec {
  WorkspaceCheck workspace = WorkspaceCheck::error;
  std::optional<Vec3> force_box;  // checks.force_box: the required forces' half-widths [N]; none: derived
};

struct JobDocument {
  RolloutModel model;             // plant, trajectory, initial state, simulation
  ControllerModel controller;     // bound to the model (nominal mass, gravity, Ts)
  std::vector<Scenario> scenarios = {Scenario{}};
  CostOptions cost;
  OptimizerSpec optimizer;
  ProblemSpec problem;
  ChecksSpec checks;
  nlohmann::json source;          // the document as submitted
};

/// Sets the named parameters of `controller` to x (same order as `parameters`).
void apply_parameters(const std::vector<TunedParameter>& parameters, std::span<const double> x,
                      ControllerModel& controller);

/// Parses and validates a job document. Throws JobError naming the JSON path of the first problem.
JobDocument parse_job_text(std::string_view text);
JobDocument parse_job_document(const nlohmann::json& document);

}  // namespace cdpr
