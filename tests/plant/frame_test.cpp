#include "plant/frame.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"

namespace cdpr {
namespace {

// l̇ = J Ṗ (eq. 5): each row of J must be the gradient of that cable's length, which central
// differences of l_i(P) = ‖P − A_i‖ approximate to O(h²).
TEST(CableGeometry, JacobianMatchesFiniteDifferencesOfCableLengths) {
  std::mt19937_64 rng(7);
  for (int n : {3, 4, 6, 8}) {
    for (int trial = 0; trial < 20; ++trial) {
      const Frame f = test::random_frame(n, rng);
      const Vec3 p = test::random_pose(rng);
      CableGeometry g, plus, minus;
      cable_geometry(f, p, g);
      const double h = 1e-6;
      for (int d = 0; d < 3; ++d) {
        cable_geometry(f, p + h * Vec3::Unit(d), plus);
        cable_geometry(f, p - h * Vec3::Unit(d), minus);
        for (int i = 0; i < n; ++i)
          EXPECT_NEAR(g.jacobian(i, d), (plus.lengths(i) - minus.lengths(i)) / (2 * h), 1e-8)
              << "N=" << n << " cable " << i << " axis " << d;
      }
    }
  }
}

TEST(CableGeometry, StructureMatrixIsMinusJacobianTransposeOfUnitVectors) {
  const Frame f;  // the paper's frame
  CableGeometry g;
  cable_geometry(f, Vec3(2.6, 2.0, 1.5), g);
  ASSERT_EQ(g.structure.cols(), 4);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(g.jacobian.row(i).norm(), 1.0, 1e-15);
    EXPECT_NEAR(g.lengths(i), (Vec3(2.6, 2.0, 1.5) - f.anchors[i]).norm(), 1e-15);
    for (int d = 0; d < 3; ++d) EXPECT_EQ(g.structure(d, i), -g.jacobian(i, d));
  }
  // Every cable pulls the EE up toward the frame top: the z-row of W is positive.
  EXPECT_TRUE((g.structure.row(2).array() > 0).all());
}

}  // namespace
}  // namespace cdpr
