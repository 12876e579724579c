#include "rollout/trajectory.hpp"

#include <gtest/gtest.h>

namespace cdpr {
namespace {

void expect_derivatives_match_finite_differences(const Trajectory& traj, double t0, double t1) {
  const double h = 1e-5;
  for (double t = t0; t <= t1; t += (t1 - t0) / 37) {
    const Reference r = traj.at(t), plus = traj.at(t + h), minus = traj.at(t - h);
    EXPECT_LT((r.velocity - (plus.position - minus.position) / (2 * h)).norm(), 1e-7) << "t=" << t;
    EXPECT_LT((r.acceleration - (plus.velocity - minus.velocity) / (2 * h)).norm(), 1e-6) << "t=" << t;
  }
}

TEST(Trajectory, PaperCircleStartsAtItsDefaultStartAndHasAnalyticDerivatives) {
  const Trajectory circle;
  const Reference r0 = circle.at(0.0);
  EXPECT_LT((r0.position - Vec3(2.6, 2.0, 1.5)).norm(), 1e-15);
  EXPECT_NEAR(r0.velocity.y(), 0.8 * 0.1 * 3.14159265358979323846, 1e-15);  // 0.2513 m/s
  EXPECT_LT((circle.at(20.0).position - Vec3(2.6, 2.0, 1.5)).norm(), 1e-12);  // one lap
  expect_derivatives_match_finite_differences(circle, 0.1, 19.9);
}

TEST(Trajectory, MinimumJerkWaypointsRestAtEveryWaypointAndHoldTheLast) {
  MinimumJerkPath p;
  p.points = {Vec3(1, 1, 1), Vec3(2, 3, 1.5), Vec3(2.5, 2, 1.0)};
  p.times = {0.0, 2.0, 5.0};
  const Trajectory traj{p};
  for (int i = 0; i < 3; ++i) {
    const Reference r = traj.at(p.times[i]);
    EXPECT_LT((r.position - p.points[i]).norm(), 1e-12);
    EXPECT_LT(r.velocity.norm(), 1e-12);
    EXPECT_LT(r.acceleration.norm(), 1e-12);
  }
  EXPECT_LT((traj.at(1.0).position - Vec3(1.5, 2.0, 1.25)).norm(), 1e-12);  // s(½) = ½
  EXPECT_LT((traj.at(9.0).position - p.points[2]).norm(), 1e-15);
  expect_derivatives_match_finite_differences(traj, 0.01, 1.99);
  expect_derivatives_match_finite_differences(traj, 2.01, 4.99);
}

}  // namespace
}  // namespace cdpr
