#pragma once
// Issue 14: is a job's reference trajectory inside the frame's wrench-feasible workspace, checked
// before any budget is spent (simulate, optimize, compare, POST /v1/jobs). The document's
// "checks": {"workspace": "error" | "warn" | "off", "force_box": [bx, by, bz]} says what to do.
#include <nlohmann/json.hpp>
#include <optional>

#include "job/job_document.hpp"
#include "plant/workspace.hpp"

namespace cdpr {

/// The forces the cables must be able to apply at every point of the trajectory: centre m̂ g e_z
/// (the weight the controller compensates, model.md §3), half-widths per axis a
///     b_a = max over scenarios of  s m̂ max_k |P̈_d,a(t_k)| + |D_a| + [a = z] |s − 1| m̂ g,
/// s the scenario's mass_scale and D_a its disturbance amplitude: the box holds m P̈_d + m g e_z − D(t)
/// (model.md §2) of every scenario at every sample. checks.force_box replaces b when given.
ForceBox required_forces(const JobDocument& job);

/// The smallest capacity margin along the trajectory, sampled at t_k = k Ts, k = 0..K, and the first
/// sample where it is negative: of the force box (a point mass) or of the wrench box (a platform).
template <class Box, class Margin>
struct MarginReport {
  Box box;
  double min_margin = 0;        // [N] (a platform's in the scaled wrench space)
  double min_margin_t = 0;      // where it occurs
  Vec3 min_margin_position = Vec3::Zero();
  struct Violation {
    double t = 0;
    Vec3 position = Vec3::Zero();
    Margin margin;
  };
  std::optional<Violation> first_violation;
};
using WorkspaceReport = MarginReport<ForceBox, CapacityMargin>;
using PlatformWorkspaceReport = MarginReport<WrenchBox, WrenchMargin>;

/// Samples the reference of `job` (cables only: call it when the frame has them).
WorkspaceReport check_trajectory(const JobDocument& job);

/// model.md §9, Workspace: the wrenches a platform's cables must be able to apply: the force box of
/// required_forces (the CoM's reference) and, about the CoM, half-widths per axis a
///     n_a = max over scenarios and k of  s |Î_w ω̇_d + ω_d × (Î_w ω_d)|_a + |D_n,a|,   Î_w = R_d Î_b R_dᵀ.
WrenchBox required_wrenches(const JobDocument& job);

/// A platform's check: the capacity margin (scaled wrench space, plant/workspace.hpp) at (P_d, R_d).
PlatformWorkspaceReport check_platform_trajectory(const JobDocument& job);

/// The one-line description of a violation: time, point, the force that fails and how far, the
/// cables at which limit on the facet it crosses.
std::string describe_violation(const JobDocument& job, const WorkspaceReport& report);

/// The same for a platform: the wrench, its distance outside in the scaled space.
std::string describe_violation(const JobDocument& job, const PlatformWorkspaceReport& report);

/// What each command calls before it runs: under checks.workspace = "error" a trajectory that leaves
/// the workspace throws JobError at "trajectory"; otherwise the result's "checks" object:
/// {"workspace": {"status": "passed" | "failed" | "off" | "not_applicable", …}} ("failed" only under
/// "warn", with the message; not_applicable: ideal actuation or a test-function problem).
nlohmann::json run_checks(const JobDocument& job);

}  // namespace cdpr
