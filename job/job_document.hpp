#pragma once
// The job document (shared/spec/job-document.md): parsed and validated in one place for the CLI and
// the HTTP service. Every field is optional and defaults to the paper's setup (scenario one).
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "job/json_reader.hpp"
#include "optimizer/algorithms.hpp"
#include "optimizer/dragonfly.hpp"
#include "optimizer/bbob.hpp"
#include "optimizer/test_functions.hpp"
#include "rollout/platform_rollout.hpp"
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
  int axis = -1;                     // 0..2 for per-axis groups (0..5 on a platform, model.md §9)
};

struct OptimizerSpec {
  std::string algorithm = "da";
  opt::RunOptions run;                   // population, iterations, seed and stop conditions: every algorithm's
  opt::DragonflyOwnOptions dragonfly;    // DA's own (variant)
  std::vector<TunedParameter> parameters;  // resolved against the controller type, bounds applied
  int threads = 0;                       // 0 = all cores
  std::vector<Objective> objectives;     // multi-objective algorithms (nsga2) only; empty: the cost

  /// The algorithm's options for a run of `algorithm` (opt::make_algorithm).
  opt::AlgorithmOptions algorithm_options() const { return {algorithm, run, dragonfly}; }
};

/// `{"type": "bbob", "function": 1..24, "instance": i, "dim": d}`: an instance of COCO's bbob suite
/// (optimizer/bbob.hpp), on [−5, 5]^d.
struct BbobSpec {
  int function = 1, instance = 1;
};

/// `problem`: the tuning problem (default), a test function of the DA paper or a bbob function.
struct ProblemSpec {
  bool function = false;  // a benchmark function (TF1–TF13 or bbob) instead of the tuning problem
  opt::TestFunction name = opt::TestFunction::sphere;
  int dim = 10;
  std::vector<double> shift;  // dim values (TF1–TF13)
  double lower = -100, upper = 100;
  std::optional<BbobSpec> bbob;  // set: the bbob function (dim is its dimension, the bounds ±5)
};

/// checks.workspace: what a trajectory that leaves the wrench-feasible workspace does (issue 14,
/// job/workspace_check.hpp): "error" (default) refuses the job, "warn" runs it and says so in the
/// result, "off" skips the check.
enum class WorkspaceCheck { error, warn, off };

struct ChecksSpec {
  WorkspaceCheck workspace = WorkspaceCheck::error;
  std::optional<Vec3> force_box;  // checks.force_box: the required forces' half-widths [N]; none: derived
};

/// model.md §9: a rigid platform (plant.platform, or a platform preset). Everything else of the
/// document keeps its meaning: model.frame holds the anchors, m̂ and the limits, model.trajectory the
/// CoM's P_d, model.initial_state its P(0) and Ṗ(0), `controller` the translational axes' gains.
struct PlatformSpec {
  Platform platform;                  // plant.platform: attachments b_i (relative to the CoM), Î_b
  OrientationReference orientation;   // trajectory.orientation, trajectory.rotation
  Quat initial_orientation = Quat(1, 0, 0, 0);  // initial_state.orientation (default R_d(0))
  Vec3 initial_angular_velocity = Vec3::Zero();  // initial_state.angular_velocity
  /// The per-axis gains' entries 4..6 (rotation about x, y, z) in the per-axis slots of a model
  /// otherwise equal to the job's controller; parameters v4..v6, w4..w6, … write here.
  ControllerModel rotation;
  double orientation_weight = 0;      // cost.orientation_weight λ [m/rad]; default ℓ = max ‖b_i‖
};

struct JobDocument {
  RolloutModel model;             // plant, trajectory, initial state, simulation
  ControllerModel controller;     // bound to the model (nominal mass, gravity, Ts)
  std::optional<PlatformSpec> platform;  // model.md §9; none: the point mass of §1–§8
  std::vector<Scenario> scenarios = {Scenario{}};
  CostOptions cost;
  OptimizerSpec optimizer;
  ProblemSpec problem;
  ChecksSpec checks;
  nlohmann::json source;          // the document as submitted
};

/// Sets the named parameters of `controller` to x (same order as `parameters`); a platform's axes
/// 4..6 (TunedParameter::axis 3..5) in `rotation`.
void apply_parameters(const std::vector<TunedParameter>& parameters, std::span<const double> x,
                      ControllerModel& controller, ControllerModel* rotation = nullptr);

/// The ε bound of the cost's divergence penalty (rollout_cost, metric_bound): simulation.divergence_limit,
/// + λπ on a platform (§9: θ ≤ π), so that no finite rollout's metric exceeds the penalty's.
double penalty_limit(const JobDocument& job);

/// §9: the platform loop's model of a platform document (job.platform set).
PlatformModel platform_model(const JobDocument& job);
/// §9: six entries per gain slot, the translational axes from `controller`, the rotational from
/// `rotation`'s per-axis slots.
PlatformGains platform_gains(const ControllerModel& controller, const ControllerModel& rotation);

/// An options struct's own validate() result (Ceres' IsValid: each rule written once, in the struct it
/// belongs to) as a JobError at `base` + its field; nothing if there is none.
void check_field(const std::optional<FieldError>& error, const std::string& base = "");

/// Parses and validates a job document. Throws JobError naming the JSON path of the first problem.
JobDocument parse_job_text(std::string_view text);
JobDocument parse_job_document(const nlohmann::json& document);

}  // namespace cdpr
