#pragma once
// `cdpr-tune workspace` and POST /v1/workspace (issue 14): the wrench-feasible workspace of a job's
// frame for its required forces (job/workspace_check.hpp), as a grid of capacity margins over the
// frame's bounding box (JSON, CSV) and horizontal slices a person can look at (SVG), with the
// anchors and the job's trajectory drawn in.
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "job/job_document.hpp"
#include "plant/workspace.hpp"

namespace cdpr {

struct WorkspaceMapOptions {
  /// Grid spacing [m] (--grid, "grid"), > 0; none: 0.1 m for a point mass, 0.5 m for a platform
  /// (model.md §9: each of its points costs about 100 times a point mass's).
  std::optional<double> step;
  std::vector<double> slices;   // heights of the SVG's slices [m] (--slices); empty: the trajectory's mean height and 3 more
  long long max_points = kMaxWorkspacePoints;  // the 3-D grid's and the slices' points together (the service sets its own)

  /// Throws JobError naming `step_field` / `slices_field` (the flag or the JSON field).
  void validate(const std::string& step_field, const std::string& slices_field) const;
};

struct WorkspaceMap {
  ForceBox box;            // the required forces (a platform's: its wrench box's first three entries)
  std::optional<WrenchBox> wrench_box;  // §9: a platform's, mapped at the reference orientation R_d(0)
  Quat orientation = Quat(1, 0, 0, 0);
  Vec3 lower, upper;       // the box mapped: the anchors' bounding box, down to the floor z = 0 if above it
  WorkspaceGrid grid;      // margins on it
  double feasible_fraction = 0;       // of the box's volume (feasible_volume_fraction at the grid's step)
  std::vector<WorkspaceGrid> slices;  // one 2-D grid (nz = 1) per slice height
  std::vector<double> slice_fractions;  // of each slice's area, the same way
  nlohmann::json checks;   // the trajectory's check, as run_checks reports it under "warn"
  std::vector<Vec3> path;  // the reference sampled for drawing (≤ 401 points)
};

/// The region a map covers: x, y over the anchors; z from min(0, lowest anchor) to the highest
/// (a suspended frame's room goes down to the floor).
void workspace_bounds(const Frame& frame, Vec3& lower, Vec3& upper);

/// Throws JobError at `step_field` when the grid would exceed options.max_points (a platform's points
/// count kPlatformPointCost each).
inline constexpr long long kPlatformPointCost = 100;
WorkspaceMap workspace_map(const JobDocument& job, const WorkspaceMapOptions& options, const std::string& step_field);

/// {"frame", "force_box", "grid": {lower, upper, step, nx, ny, nz}, "feasible_fraction",
///  "margin_min", "margin_max", "checks", "margins": [...] (x fastest; null: not a pose)}.
nlohmann::json workspace_json(const JobDocument& job, const WorkspaceMap& map);

/// x,y,z,margin per grid point (margin empty where the pose is not one: at an anchor).
void write_workspace_csv(std::ostream& out, const WorkspaceMap& map);

/// The slices side by side: margin as colour (bands in fractions of the weight), infeasible grey,
/// anchors (filled: above the slice), the trajectory's projection, its first violation if any.
std::string workspace_svg(const JobDocument& job, const WorkspaceMap& map);

}  // namespace cdpr
