#pragma once
// Wrench-feasible workspace (issue 14): can the cables supply every force of a required set at a
// pose, with T_min ≤ T ≤ T_max, and by how much. No I/O.
//
// At a pose the available forces are the zonotope Z = {W T : T ∈ [T_min, T_max]^N} (model.md §1, §3:
// F = W T). The required set is a box of forces. Z is convex, so the box lies in Z iff its eight
// vertices do. The margin is the capacity margin of Guay, Cardou, Cruz-Ruiz and Caro ("Measuring how
// well a structure supports varying external wrenches", New Advances in Mechanisms, Transmissions
// and Applications, 2014): the smallest signed distance from a vertex of the required set to a facet
// plane of Z, found by the hyperplane-shifting method (Bouchard, Gosselin and Moore, J. Mechanisms
// Robotics 2(1), 2010; Gouttefarde and Krut, ARK 2010). In R³ every facet of Z is normal to the
// cross product of two of its generators w_i, w_j (columns of W), so with h(n) = Σ_k max(T_min n·w_k,
// T_max n·w_k) the support function of Z,
//     margin = min over pairs (i, j) and both signs of n = ±(w_i × w_j)/‖…‖ of h(n) − n·c − Σ_a |n_a| b_a.
// margin ≥ 0 iff every required force is feasible, and then it is the radius of the largest ball
// around each of them that stays in Z, in newtons. margin < 0 is the violation of the worst facet
// inequality, a lower bound on how far the worst required force lies outside Z.
#include <optional>
#include <vector>

#include "plant/frame.hpp"
#include "plant/platform.hpp"

namespace cdpr {

/// The forces the cables must be able to apply: f = center + diag(half_widths) s, s ∈ [−1, 1]³.
struct ForceBox {
  Vec3 center = Vec3::Zero();       // c [N], e.g. the weight m̂ g e_z the cables hold
  Vec3 half_widths = Vec3::Zero();  // b ≥ 0 [N], per axis: accelerations, disturbances
};

/// The capacity margin at one pose and the facet of Z that sets it.
struct CapacityMargin {
  double margin = 0;            // [N]; −∞ where Z is not 3-D or the pose is at an anchor
  Vec3 force = Vec3::Zero();    // the vertex of the box nearest to (or furthest outside) that facet
  Vec3 normal = Vec3::Zero();   // the facet's outward unit normal
  unsigned at_max = 0;          // bit k: on that facet cable k is at T_max
  unsigned at_min = 0;          // bit k: on that facet cable k is at T_min (the facet's two generators: neither)
  bool feasible() const { return margin >= 0; }
};

/// The capacity margin of structure matrix W (3 × N) with tension limits [t_min, t_max] for `box`.
/// Allocates nothing.
CapacityMargin capacity_margin(const StructureMatrix& W, double t_min, double t_max, const ForceBox& box);

/// The same at EE position `position` of `frame` (its tension limits; W from cable_geometry).
CapacityMargin capacity_margin(const Frame& frame, const Vec3& position, const ForceBox& box);

/// model.md §9, Workspace: the wrenches a platform's cables must be able to apply,
/// w = center + diag(half_widths) s, s ∈ [−1, 1]⁶ (force [N], then moment about the CoM [N·m]).
struct WrenchBox {
  Vec6 center = Vec6::Zero();
  Vec6 half_widths = Vec6::Zero();
};

struct WrenchMargin {
  double margin = 0;             // in the scaled wrench space [N]; −∞ where rank W < 6
  Vec6 wrench = Vec6::Zero();    // the box's vertex nearest to (or furthest outside) the binding facet
  Vec6 normal = Vec6::Zero();    // that facet's outward unit normal, in the scaled space
  bool feasible() const { return margin >= 0; }
};

/// The capacity margin of a platform (W 6 × N, ℓ = `radius`) for `box`, in the scaled space S w with
/// S = diag(1, 1, 1, 1/ℓ, 1/ℓ, 1/ℓ) (a moment counts as the force that gives it at the attachments'
/// radius): hyperplane shifting as in R³, each facet of S Z normal to five of its generators S w_i.
/// margin ≥ 0 iff every wrench of the box is feasible. Allocates nothing.
WrenchMargin wrench_capacity_margin(const WrenchMatrix& W, double t_min, double t_max, double radius,
                                    const WrenchBox& box);

/// Margins on a regular grid: points lower + (i, j, k)·step up to `upper` (inclusive where it falls
/// on the grid), x fastest.
struct WorkspaceGrid {
  Vec3 lower = Vec3::Zero();
  double step = 0;
  int nx = 0, ny = 0, nz = 0;
  std::vector<double> margin;  // nx·ny·nz, index i + nx (j + ny k)

  Vec3 point(int i, int j, int k) const { return lower + step * Vec3(i, j, k); }
  double at(int i, int j, int k) const { return margin[i + nx * (j + static_cast<std::size_t>(ny) * k)]; }
  /// The fraction of grid points whose margin is ≥ 0.
  double feasible_fraction() const;
};

/// The fraction of the box [lower, upper]'s volume that is feasible for `box` (margin ≥ 0),
/// estimated at cells_of(lower, upper, step) Halton points (one per cell of side `step`:
/// quasi-random, so the error falls faster than random sampling's 1/√points; within 0.5 % of a
/// 20 000-point Monte Carlo estimate on the presets, tests/job/workspace_map_test.cpp). Unlike the share of grid nodes (feasible_fraction), it does not
/// count the box's faces, which are infeasible for a frame whose anchors span the box, so it does
/// not fall as the grid coarsens (issue 24: paper-4 71.9 % of nodes at 0.25 m, 87.6 % at 0.1 m,
/// 98.7 % of the volume). A flat box (lower.z = upper.z) gives the fraction of its area.
double feasible_volume_fraction(const Frame& frame, const ForceBox& box, const Vec3& lower, const Vec3& upper,
                                double step);
/// The points feasible_volume_fraction evaluates: the box's cells of side `step` (0 when the box is
/// empty or the step not > 0; kMaxWorkspacePoints + 1 for any count above the cap).
long long cells_of(const Vec3& lower, const Vec3& upper, double step);

/// Largest number of points workspace_grid computes.
inline constexpr long long kMaxWorkspacePoints = 4'000'000;

/// The number of grid points from `lower` to `upper` at `step` (0 when the box is empty or the step
/// is not > 0); compare with kMaxWorkspacePoints before asking for the grid.
long long workspace_points(const Vec3& lower, const Vec3& upper, double step);

/// The margins of `frame` for `box` on the grid from `lower` to `upper` at `step`. Throws
/// std::invalid_argument if the grid is empty or has more than kMaxWorkspacePoints points.
WorkspaceGrid workspace_grid(const Frame& frame, const ForceBox& box, const Vec3& lower, const Vec3& upper,
                             double step);

/// model.md §9: a platform's constant-orientation workspace, the CoM at each point with orientation R,
/// margins in the scaled wrench space (wrench_capacity_margin). Same grid, points and caps as above;
/// each point costs about 100 times the point mass's (the 5-subsets' facets of a 6-D zonotope).
WorkspaceGrid workspace_grid(const Frame& frame, const Platform& platform, const Mat3& R, const WrenchBox& box,
                             const Vec3& lower, const Vec3& upper, double step);
double feasible_volume_fraction(const Frame& frame, const Platform& platform, const Mat3& R, const WrenchBox& box,
                                const Vec3& lower, const Vec3& upper, double step);

}  // namespace cdpr
