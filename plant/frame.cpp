#include "plant/frame.hpp"

#include <cmath>

namespace cdpr {

void cable_geometry(const Frame& frame, const Vec3& position, CableGeometry& out) {
  const int n = frame.cables();
  out.lengths.resize(n);
  out.jacobian.resize(n, 3);
  out.structure.resize(3, n);
  for (int i = 0; i < n; ++i) {
    const Vec3 r = position - frame.anchors[i];  // r_i = P − A_i
    const double l = std::sqrt(r.x() * r.x() + r.y() * r.y() + r.z() * r.z());
    const double inv = 1.0 / l;
    out.lengths(i) = l;
    out.jacobian.row(i) = (r * inv).transpose();  // u_iᵀ: l̇_i = u_iᵀ Ṗ (as the batched rollout computes it)
  }
  out.structure = -out.jacobian.transpose();  // W = −Jᵀ: a tension pulls toward its anchor
}

}  // namespace cdpr
