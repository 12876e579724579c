#include "plant/frame.hpp"

namespace cdpr {

void cable_geometry(const Frame& frame, const Vec3& position, CableGeometry& out) {
  const int n = frame.cables();
  out.lengths.resize(n);
  out.jacobian.resize(n, 3);
  out.structure.resize(3, n);
  for (int i = 0; i < n; ++i) {
    const Vec3 r = position - frame.anchors[i];  // r_i = P − A_i
    const double l = r.norm();
    out.lengths(i) = l;
    out.jacobian.row(i) = (r / l).transpose();  // u_iᵀ: l̇_i = u_iᵀ Ṗ
  }
  out.structure = -out.jacobian.transpose();  // W = −Jᵀ: a tension pulls toward its anchor
}

}  // namespace cdpr
