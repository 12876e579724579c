#include "plant/workspace.hpp"

#include <Eigen/Geometry>  // cross products
#include <Eigen/LU>
#include <Eigen/QR>

#include <bit>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cdpr {
CapacityMargin capacity_margin(const StructureMatrix& W, double lo, double hi, const ForceBox& box) {
  const int n = static_cast<int>(W.cols());
  // W's rows as plain arrays: the inner loop over cables below is the whole cost (N² / 2 facet pairs
  // × N cables), and on fixed arrays the compiler vectorises it.
  // Padded with zero columns to a multiple of 4 (a zero column adds max(0, 0) = 0), so the sum runs
  // in four independent accumulators instead of one chain of dependent additions.
  static_assert(kMaxCables % 4 == 0);
  const int padded = (n + 3) / 4 * 4;
  double wx[kMaxCables] = {}, wy[kMaxCables] = {}, wz[kMaxCables] = {};
  for (int k = 0; k < n; ++k) wx[k] = W(0, k), wy[k] = W(1, k), wz[k] = W(2, k);
  CapacityMargin best;
  best.margin = std::numeric_limits<double>::infinity();
  int best_i = -1, best_j = -1;
  // The facet pair (i, j) with unit normal `normal`, both orientations at once: with a_k = n·w_k,
  // h(n) = Σ max(lo a_k, hi a_k) = lo n·s + (hi − lo) Σ max(a_k, 0) and
  // h(−n) = −Σ min(lo a_k, hi a_k) = −lo n·s − (hi − lo) (n·s − Σ max(a_k, 0)), s = Σ_k w_k
  // (the support function of Z). The box's furthest vertex along ±n lies Σ_a |n_a| b_a beyond ±n·c,
  // so the margins are h(±n) ∓ n·c − Σ_a |n_a| b_a.
  Vec3 sum = Vec3::Zero();
  for (int k = 0; k < n; ++k) sum += Vec3(wx[k], wy[k], wz[k]);
  auto consider = [&](const Vec3& normal, int i, int j) {
    double part[4] = {0, 0, 0, 0};
    for (int k = 0; k < padded; k += 4)
      for (int l = 0; l < 4; ++l)
        part[l] += std::max(normal.x() * wx[k + l] + normal.y() * wy[k + l] + normal.z() * wz[k + l], 0.0);
    const double positive = (part[0] + part[1]) + (part[2] + part[3]);
    const double ns = normal.dot(sum);
    const double up = lo * ns + (hi - lo) * positive, down = lo * ns + (hi - lo) * (ns - positive);
    const double spread = std::abs(normal.x()) * box.half_widths.x() + std::abs(normal.y()) * box.half_widths.y() +
                          std::abs(normal.z()) * box.half_widths.z();
    const double nc = normal.dot(box.center);
    const double m_up = up - nc - spread, m_down = -down + nc - spread;
    if (m_up < best.margin) best.margin = m_up, best.normal = normal, best_i = i, best_j = j;
    if (m_down < best.margin) best.margin = m_down, best.normal = -normal, best_i = i, best_j = j;
  };
  Vec3 first = Vec3::Zero();  // the first facet normal; all others parallel to it: W has rank 2
  bool flat = true;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const Vec3 cross(wy[i] * wz[j] - wz[i] * wy[j], wz[i] * wx[j] - wx[i] * wz[j], wx[i] * wy[j] - wy[i] * wx[j]);
      const double norm = cross.norm();
      // Parallel generators span no facet. (Columns of W are unit vectors: the threshold is absolute.)
      if (!(norm > 1e-12)) continue;
      const Vec3 normal = cross / norm;
      if (first.isZero()) first = normal;
      else if (flat && first.cross(normal).norm() > 1e-9) flat = false;
      consider(normal, i, j);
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
      if (edge.norm() > 1e-12) consider(edge.normalized(), k, k);
    }
  // The binding facet: its vertex of the box and which cables are at which limit on it.
  best.force = box.center;
  for (int a = 0; a < 3; ++a) best.force(a) += best.normal(a) >= 0 ? box.half_widths(a) : -box.half_widths(a);
  for (int k = 0; k < n; ++k) {
    if (k == best_i || k == best_j) continue;
    const double a = best.normal.x() * wx[k] + best.normal.y() * wy[k] + best.normal.z() * wz[k];
    if (a > 1e-12) best.at_max |= 1u << k;
    else if (a < -1e-12) best.at_min |= 1u << k;
  }
  return best;
}

CapacityMargin capacity_margin(const Frame& frame, const Vec3& position, const ForceBox& box) {
  CableGeometry g;
  cable_geometry(frame, position, g);
  return capacity_margin(g.structure, frame.tension_min, frame.tension_max, box);
}

namespace {

// The unit vector y ∈ R^{d+1} orthogonal to the d columns of Zc ((d+1) × d), or false where they
// are dependent (no unique direction). d ≤ 2 in closed form (up to 8 cables), larger d by Householder
// QR: the last column of Q.
using NullBasis = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxCables, kMaxCables - 6>;
using NullVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxCables - 5, 1>;
bool orthogonal_direction(const NullBasis& Zc, NullVector& y) {
  const int d = static_cast<int>(Zc.cols());
  y.resize(d + 1);
  if (d == 0) {
    y(0) = 1.0;
  } else if (d == 1) {
    y << -Zc(1, 0), Zc(0, 0);
  } else if (d == 2) {
    y << Zc(1, 0) * Zc(2, 1) - Zc(2, 0) * Zc(1, 1), Zc(2, 0) * Zc(0, 1) - Zc(0, 0) * Zc(2, 1),
        Zc(0, 0) * Zc(1, 1) - Zc(1, 0) * Zc(0, 1);
  } else {
    const Eigen::HouseholderQR<NullBasis> qr(Zc);
    const auto diagonal = qr.matrixQR().diagonal().cwiseAbs();
    if (!(diagonal.minCoeff() > 1e-12)) return false;
    y = qr.householderQ() * NullVector::Unit(d + 1, d);
    return true;
  }
  // Zc's columns are orthonormal rows of an orthonormal basis: |y| ≤ 1, and |y| → 0 as they become
  // dependent (the five generators then span no facet).
  const double norm = y.norm();
  if (!(norm > 1e-12)) return false;
  y /= norm;
  return true;
}

}  // namespace

WrenchMargin wrench_capacity_margin(const WrenchMatrix& W, double lo, double hi, double radius, const WrenchBox& box) {
  const int n = static_cast<int>(W.cols());
  Vec6 s = Vec6::Ones();
  s.tail<3>().setConstant(1.0 / radius);
  const WrenchMatrix A = s.asDiagonal() * W;  // the scaled generators S w_k
  const Vec6 c = s.cwiseProduct(box.center), b = s.cwiseProduct(box.half_widths);
  const Vec6 sum = A.rowwise().sum();
  WrenchMargin best;
  best.margin = std::numeric_limits<double>::infinity();
  // The facet with unit normal `normal`, both orientations: h(±n) from a_k = n·(S w_k) as in R³
  // (capacity_margin above), less the box's reach along ±n.
  auto consider = [&](const Vec6& normal) {
    double positive = 0.0;
    for (int k = 0; k < n; ++k) positive += std::max(normal.dot(A.col(k)), 0.0);
    const double ns = normal.dot(sum), nc = normal.dot(c), spread = normal.cwiseAbs().dot(b);
    const double up = lo * ns + (hi - lo) * positive, down = lo * ns + (hi - lo) * (ns - positive);
    const double m_up = up - nc - spread, m_down = -down + nc - spread;
    if (m_up < best.margin) best.margin = m_up, best.normal = normal;
    if (m_down < best.margin) best.margin = m_down, best.normal = -normal;
  };
  // Each facet of S Z is normal to five generators {a_k : k ∈ F}. One factorisation per pose gives
  // every facet's normal (instead of one per five-subset): with Aᵀ Π = Q R (column-pivoted QR), the
  // last d = N − 6 columns Z of Q span the kernel of A, and a normal ν has ν = Π R₁⁻¹ Q₁ᵀ y where
  // y = Aᵀ ν is 0 on F, so y ⊥ Z leaves y's other d + 1 entries (the complement C) orthogonal to the
  // d columns of Z's rows C: one direction, a cross product for 8 cables.
  using Transposed = Eigen::Matrix<double, Eigen::Dynamic, 6, 0, kMaxCables, 6>;
  // No wrench closure (rank W < 6, or NaN): −∞, at the box's centre.
  const auto no_closure = [&box] {
    WrenchMargin none;
    none.margin = -std::numeric_limits<double>::infinity();
    none.wrench = box.center;
    return none;
  };
  const Eigen::ColPivHouseholderQR<Transposed> qr(A.transpose());
  if (qr.rank() < 6 || !std::isfinite(qr.maxPivot())) return no_closure();
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxCables, kMaxCables> Q = qr.householderQ();
  const Eigen::Matrix<double, 6, 6> R1 = qr.matrixR().topLeftCorner<6, 6>().triangularView<Eigen::Upper>();
  // P = Π R₁⁻¹ Q₁ᵀ (6 × N): ν = P y.
  const WrenchMatrix P = qr.colsPermutation() * R1.triangularView<Eigen::Upper>().solve(Q.leftCols<6>().transpose());
  const int d = n - 6;
  NullBasis Zc(d + 1, d);
  NullVector y;
  std::array<int, kMaxCables> complement{};
  for (unsigned subset = 0; subset < (1u << n); ++subset) {
    if (std::popcount(subset) != 5) continue;
    for (int k = 0, r = 0; k < n; ++k)
      if (!((subset >> k) & 1u)) complement[r] = k, Zc.row(r++) = Q.block(k, 6, 1, d);
    if (!orthogonal_direction(Zc, y)) continue;  // generators that span no facet
    Vec6 normal = Vec6::Zero();
    for (int r = 0; r <= d; ++r) normal += y(r) * P.col(complement[r]);
    const double norm = normal.norm();
    if (!(norm > 0)) continue;
    consider(normal / norm);
  }
  if (!std::isfinite(best.margin)) return no_closure();
  best.wrench = box.center;
  for (int a = 0; a < 6; ++a) best.wrench(a) += best.normal(a) >= 0 ? box.half_widths(a) : -box.half_widths(a);
  return best;
}

double WorkspaceGrid::feasible_fraction() const {
  if (margin.empty()) return 0;
  std::size_t feasible = 0;
  for (double m : margin) feasible += m >= 0;
  return static_cast<double>(feasible) / static_cast<double>(margin.size());
}

namespace {
// Along one axis: the grid's nodes lower + i·step ≤ upper (a node within 1e-9 steps of upper counts:
// rounding of the division), or the cells of side `step` that cover [lower, upper] (at least one).
double along(double lower, double upper, double step, bool cells) {
  return cells ? std::max(1.0, std::ceil((upper - lower) / step - 1e-9)) : std::floor((upper - lower) / step + 1e-9) + 1;
}
int grid_count(double lower, double upper, double step) { return static_cast<int>(along(lower, upper, step, false)); }

// Nodes or cells of the box; kMaxWorkspacePoints + 1 for any count above the cap, 0 for none.
long long count_in(const Vec3& lower, const Vec3& upper, double step, bool cells) {
  if (!(step > 0) || !std::isfinite(step) || !lower.allFinite() || !upper.allFinite()) return 0;
  long long total = 1;
  for (int a = 0; a < 3; ++a) {
    if (!(upper(a) >= lower(a))) return 0;
    const double count = along(lower(a), upper(a), step, cells);
    if (count > static_cast<double>(kMaxWorkspacePoints)) return kMaxWorkspacePoints + 1;
    total *= static_cast<long long>(count);
    if (total > kMaxWorkspacePoints) return kMaxWorkspacePoints + 1;
  }
  return total;
}

void check_count(long long points, const char* what) {
  if (points == 0) throw std::invalid_argument(std::string(what) + ": empty box or step not > 0");
  if (points > kMaxWorkspacePoints)
    throw std::invalid_argument(std::string(what) + ": more than " + std::to_string(kMaxWorkspacePoints) + " points");
}
}  // namespace

long long workspace_points(const Vec3& lower, const Vec3& upper, double step) { return count_in(lower, upper, step, false); }
long long cells_of(const Vec3& lower, const Vec3& upper, double step) { return count_in(lower, upper, step, true); }

namespace {
// The radical inverse of i in base b: the Halton sequence's coordinate (van der Corput).
double radical_inverse(long long i, int b) {
  double inv = 1.0 / b, f = inv, x = 0;
  for (; i > 0; i /= b, f *= inv) x += f * static_cast<double>(i % b);
  return x;
}
}  // namespace

namespace {

// feasible_volume_fraction's estimate for any margin_at(point).
template <class MarginAt>
double volume_fraction(const Vec3& lower, const Vec3& upper, double step, MarginAt&& margin_at) {
  const long long points = cells_of(lower, upper, step);
  check_count(points, "workspace volume");
  // Halton points (bases 2, 3, 5) over the box: quasi-random, so thin infeasible bands along the
  // faces count by their volume whatever the step (a cell-centred grid misses a band thinner than
  // half a step). A flat axis (a slice) keeps its one coordinate.
  const int base[3] = {2, 3, 5};
  long long feasible = 0;
  for (long long i = 1; i <= points; ++i) {
    Vec3 p;
    for (int a = 0, used = 0; a < 3; ++a)
      p(a) = upper(a) > lower(a) ? lower(a) + (upper(a) - lower(a)) * radical_inverse(i, base[used++]) : lower(a);
    feasible += margin_at(p) >= 0;
  }
  return static_cast<double>(feasible) / static_cast<double>(points);
}

// workspace_grid's nodes for any margin_at(point).
template <class MarginAt>
WorkspaceGrid grid_of(const Vec3& lower, const Vec3& upper, double step, MarginAt&& margin_at) {
  const long long points = workspace_points(lower, upper, step);
  check_count(points, "workspace grid");
  WorkspaceGrid grid;
  grid.lower = lower;
  grid.step = step;
  grid.nx = grid_count(lower.x(), upper.x(), step);
  grid.ny = grid_count(lower.y(), upper.y(), step);
  grid.nz = grid_count(lower.z(), upper.z(), step);
  grid.margin.resize(static_cast<std::size_t>(points));
  for (int k = 0; k < grid.nz; ++k)
    for (int j = 0; j < grid.ny; ++j)
      for (int i = 0; i < grid.nx; ++i)
        grid.margin[i + grid.nx * (j + static_cast<std::size_t>(grid.ny) * k)] = margin_at(grid.point(i, j, k));
  return grid;
}

// The point mass's margin at p, and a platform's at (p, R) in the scaled wrench space (§9).
struct PointMargin {
  const Frame& frame;
  const ForceBox& box;
  CableGeometry g;
  double operator()(const Vec3& p) {
    cable_geometry(frame, p, g);
    return capacity_margin(g.structure, frame.tension_min, frame.tension_max, box).margin;
  }
};

struct PlatformMargin {
  const Frame& frame;
  const Platform& platform;
  const Mat3& R;
  const WrenchBox& box;
  WrenchMatrix W;
  double operator()(const Vec3& p) {
    wrench_matrix(frame, platform, p, R, W);
    return wrench_capacity_margin(W, frame.tension_min, frame.tension_max, platform.radius(), box).margin;
  }
};

}  // namespace

double feasible_volume_fraction(const Frame& frame, const ForceBox& box, const Vec3& lower, const Vec3& upper,
                                double step) {
  return volume_fraction(lower, upper, step, PointMargin{frame, box, {}});
}

WorkspaceGrid workspace_grid(const Frame& frame, const ForceBox& box, const Vec3& lower, const Vec3& upper,
                             double step) {
  return grid_of(lower, upper, step, PointMargin{frame, box, {}});
}

double feasible_volume_fraction(const Frame& frame, const Platform& platform, const Mat3& R, const WrenchBox& box,
                                const Vec3& lower, const Vec3& upper, double step) {
  return volume_fraction(lower, upper, step, PlatformMargin{frame, platform, R, box, {}});
}

WorkspaceGrid workspace_grid(const Frame& frame, const Platform& platform, const Mat3& R, const WrenchBox& box,
                             const Vec3& lower, const Vec3& upper, double step) {
  return grid_of(lower, upper, step, PlatformMargin{frame, platform, R, box, {}});
}

}  // namespace cdpr
