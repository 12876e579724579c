#include "plant/workspace.hpp"

#include <Eigen/Geometry>  // cross products

#include <cmath>
#include <limits>
#include <stdexcept>

namespace cdpr {
namespace {

// h(n) = max over T ∈ [lo, hi]^N of n·(W T) = Σ_k max(lo a_k, hi a_k), a_k = n·w_k: the support
// function of Z. Also the facet's cables at a limit: a_k > 0 at T_max, a_k < 0 at T_min.
double support(const StructureMatrix& W, const Vec3& n, double lo, double hi) {
  double h = 0;
  for (int k = 0; k < W.cols(); ++k) {
    const double a = n.dot(W.col(k));
    h += a > 0 ? hi * a : lo * a;
  }
  return h;
}

}  // namespace

CapacityMargin capacity_margin(const StructureMatrix& W, double lo, double hi, const ForceBox& box) {
  const int n = static_cast<int>(W.cols());
  CapacityMargin best;
  best.margin = std::numeric_limits<double>::infinity();
  // One facet direction: the box's furthest vertex along it, c + Σ_a sign(n_a) b_a e_a, against h(n).
  // Cables skip_i, skip_j span the facet; every other cable is at a limit on it.
  auto consider = [&](const Vec3& normal, int skip_i, int skip_j) {
    Vec3 vertex = box.center;
    for (int a = 0; a < 3; ++a) vertex(a) += normal(a) >= 0 ? box.half_widths(a) : -box.half_widths(a);
    const double m = support(W, normal, lo, hi) - normal.dot(vertex);
    if (!(m < best.margin)) return;
    best.margin = m;
    best.force = vertex;
    best.normal = normal;
    best.at_max = best.at_min = 0;
    for (int k = 0; k < n; ++k) {
      if (k == skip_i || k == skip_j) continue;
      const double a = normal.dot(W.col(k));
      if (a > 1e-12) best.at_max |= 1u << k;
      else if (a < -1e-12) best.at_min |= 1u << k;
    }
  };
  Vec3 first = Vec3::Zero();  // the first facet normal; all others parallel to it: W has rank 2
  bool flat = true;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const Vec3 cross = W.col(i).cross(W.col(j));
      const double norm = cross.norm();
      // Parallel generators span no facet. (Columns of W are unit vectors: the threshold is absolute.)
      if (!(norm > 1e-12)) continue;
      const Vec3 normal = cross / norm;
      if (first.isZero()) first = normal;
      else if (first.cross(normal).norm() > 1e-9) flat = false;
      consider(normal, i, j);
      consider(-normal, i, j);
    }
  if (first.isZero() || !std::isfinite(best.margin)) {  // every generator parallel, or NaN (the EE at an anchor)
    best = CapacityMargin{};
    best.margin = -std::numeric_limits<double>::infinity();
    best.force = box.center;
    return best;
  }
  // Coplanar generators (W of rank 2): Z is a flat zonotope. The facets above are the plane's two
  // sides (h(±n0) = n0·(W T) = 0), which refuse a box that leaves the plane; within the plane its
  // edges are normal to n0 × w_k, so those directions are added. A box in the plane and inside Z then
  // has margin 0: feasible, with nothing to spare.
  if (flat)
    for (int k = 0; k < n; ++k) {
      const Vec3 edge = first.cross(W.col(k));
      if (!(edge.norm() > 1e-12)) continue;
      consider(edge.normalized(), k, k);
      consider(-edge.normalized(), k, k);
    }
  return best;
}

CapacityMargin capacity_margin(const Frame& frame, const Vec3& position, const ForceBox& box) {
  CableGeometry g;
  cable_geometry(frame, position, g);
  return capacity_margin(g.structure, frame.tension_min, frame.tension_max, box);
}

double WorkspaceGrid::feasible_fraction() const {
  if (margin.empty()) return 0;
  std::size_t feasible = 0;
  for (double m : margin) feasible += m >= 0;
  return static_cast<double>(feasible) / static_cast<double>(margin.size());
}

namespace {
int grid_count(double lower, double upper, double step) {
  // Points lower + i·step ≤ upper (a point within 1e-9 steps of upper counts: rounding of the division).
  return static_cast<int>(std::floor((upper - lower) / step + 1e-9)) + 1;
}
}  // namespace

long long workspace_points(const Vec3& lower, const Vec3& upper, double step) {
  if (!(step > 0) || !std::isfinite(step) || !lower.allFinite() || !upper.allFinite()) return 0;
  long long total = 1;
  for (int a = 0; a < 3; ++a) {
    if (!(upper(a) >= lower(a))) return 0;
    const double count = std::floor((upper(a) - lower(a)) / step + 1e-9) + 1;
    if (count > static_cast<double>(kMaxWorkspacePoints)) return kMaxWorkspacePoints + 1;
    total *= static_cast<long long>(count);
    if (total > kMaxWorkspacePoints) return kMaxWorkspacePoints + 1;
  }
  return total;
}

WorkspaceGrid workspace_grid(const Frame& frame, const ForceBox& box, const Vec3& lower, const Vec3& upper,
                             double step) {
  const long long points = workspace_points(lower, upper, step);
  if (points == 0) throw std::invalid_argument("workspace grid: empty box or step not > 0");
  if (points > kMaxWorkspacePoints)
    throw std::invalid_argument("workspace grid: more than " + std::to_string(kMaxWorkspacePoints) + " points");
  WorkspaceGrid grid;
  grid.lower = lower;
  grid.step = step;
  grid.nx = grid_count(lower.x(), upper.x(), step);
  grid.ny = grid_count(lower.y(), upper.y(), step);
  grid.nz = grid_count(lower.z(), upper.z(), step);
  grid.margin.resize(static_cast<std::size_t>(points));
  CableGeometry g;
  for (int k = 0; k < grid.nz; ++k)
    for (int j = 0; j < grid.ny; ++j)
      for (int i = 0; i < grid.nx; ++i) {
        cable_geometry(frame, grid.point(i, j, k), g);
        grid.margin[i + grid.nx * (j + static_cast<std::size_t>(grid.ny) * k)] =
            capacity_margin(g.structure, frame.tension_min, frame.tension_max, box).margin;
      }
  return grid;
}

}  // namespace cdpr
