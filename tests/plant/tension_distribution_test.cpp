#include "plant/tension_distribution.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "test_support.hpp"

namespace cdpr {
namespace {

constexpr double kLo = 0.0, kHi = 400.0;

StructureMatrix structure_at(const Frame& f, const Vec3& p) {
  CableGeometry g;
  cable_geometry(f, p, g);
  return g.structure;
}

// Independent slow truth: Dykstra's alternating projections onto {W T = τ} and the box converge to
// the projection of the origin onto their intersection, i.e. the minimum 2-norm feasible T.
TensionVector dykstra_min_norm(const StructureMatrix& W, const Vec3& tau, double lo, double hi) {
  const int n = static_cast<int>(W.cols());
  const Eigen::Matrix3d WWt_inv = (W * W.transpose()).inverse();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n), p = x, q = x;
  for (int it = 0; it < 200000; ++it) {
    const Eigen::VectorXd y0 = x + p;
    const Eigen::VectorXd y = y0 - W.transpose() * (WWt_inv * (W * y0 - tau));  // affine projection
    p = x + p - y;
    const Eigen::VectorXd z0 = y + q;
    const Eigen::VectorXd z = z0.cwiseMax(lo).cwiseMin(hi);  // box projection
    q = y + q - z;
    if ((z - x).norm() < 1e-13) {
      x = z;
      break;
    }
    x = z;
  }
  return x;
}

TEST(TensionDistribution, FeasibleCommandsAreMetExactlyWithinBounds) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> tension(20.0, 300.0);
  for (int n : {3, 4, 6}) {
    for (int trial = 0; trial < 200; ++trial) {
      const Frame f = test::random_frame(n, rng);
      const StructureMatrix W = structure_at(f, test::random_pose(rng));
      TensionVector truth(n);
      for (int i = 0; i < n; ++i) truth(i) = tension(rng);
      const Vec3 tau = W * truth;  // feasible by construction
      TensionDistribution out;
      tension_distribution(W, tau, kLo, kHi, out);
      ASSERT_TRUE(out.feasible) << "N=" << n;
      EXPECT_LT((W * out.tensions - tau).norm(), 1e-9 * tau.norm()) << "N=" << n;
      EXPECT_GE(out.tensions.minCoeff(), kLo);
      EXPECT_LE(out.tensions.maxCoeff(), kHi);
      EXPECT_LE(out.tensions.norm(), truth.norm() + 1e-9) << "not minimum-norm, N=" << n;
    }
  }
}

TEST(TensionDistribution, MinimumNormAgreesWithDykstraForFourAndSixCables) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> tension(0.0, 250.0);
  for (int n : {4, 6}) {
    for (int trial = 0; trial < 40; ++trial) {
      const Frame f = test::random_frame(n, rng);
      const StructureMatrix W = structure_at(f, test::random_pose(rng));
      TensionVector truth(n);
      for (int i = 0; i < n; ++i) truth(i) = tension(rng);
      const Vec3 tau = W * truth;
      const Eigen::VectorXd reference = dykstra_min_norm(W, tau, 0.0, 250.0);
      for (TensionMethod method : {TensionMethod::automatic, TensionMethod::general}) {
        TensionDistribution out;
        tension_distribution(W, tau, 0.0, 250.0, out, method);
        ASSERT_TRUE(out.feasible);
        EXPECT_LT((out.tensions - reference).norm(), 1e-6 * (1.0 + reference.norm()))
            << "N=" << n << " method " << static_cast<int>(method);
      }
    }
  }
}

TEST(TensionDistribution, ClosedFormForFourCablesEqualsGeneralMethod) {
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> force(-150.0, 150.0);
  for (int trial = 0; trial < 500; ++trial) {
    const Frame f = test::random_frame(4, rng);
    const StructureMatrix W = structure_at(f, test::random_pose(rng));
    const Vec3 tau(force(rng), force(rng), 49.05 + std::abs(force(rng)));  // feasible or not
    TensionDistribution closed, general;
    tension_distribution(W, tau, kLo, kHi, closed, TensionMethod::automatic);
    tension_distribution(W, tau, kLo, kHi, general, TensionMethod::general);
    ASSERT_EQ(closed.feasible, general.feasible) << "trial " << trial;
    EXPECT_LT((closed.force - general.force).norm(), 1e-8 * (1 + tau.norm()));
    EXPECT_LT((closed.tensions - general.tensions).norm(), 1e-6 * (1 + closed.tensions.norm()));
  }
}

// For infeasible commands the applied force F = W T is the Euclidean projection of τ onto the
// zonotope Z = {W T : T in the box}. Projection onto a convex set is characterised by
// (τ − F)·(F' − F) ≤ 0 for every F' ∈ Z; the maximum of the left side over Z is attained at a box
// vertex chosen by the sign of Wᵀ(τ − F), which makes "no feasible force is closer" exactly checkable.
TEST(TensionDistribution, InfeasibleCommandsGetTheNearestFeasibleForce) {
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> force(-600.0, 600.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int infeasible = 0;
  for (int n : {3, 4, 6}) {
    for (int trial = 0; trial < 300; ++trial) {
      const Frame f = test::random_frame(n, rng);
      const StructureMatrix W = structure_at(f, test::random_pose(rng));
      const Vec3 tau(force(rng), force(rng), force(rng));
      TensionDistribution out;
      tension_distribution(W, tau, kLo, kHi, out);
      EXPECT_GE(out.tensions.minCoeff(), kLo);
      EXPECT_LE(out.tensions.maxCoeff(), kHi);
      EXPECT_LT((W * out.tensions - out.force).norm(), 1e-9 * (1 + tau.norm()));
      if (out.feasible) continue;
      ++infeasible;
      const Vec3 r = tau - out.force;
      const TensionVector g = W.transpose() * r;
      TensionVector vertex(n);
      for (int i = 0; i < n; ++i) vertex(i) = g(i) > 0 ? kHi : kLo;
      EXPECT_LE(r.dot(W * vertex - out.force), 1e-9 * (1 + tau.squaredNorm())) << "N=" << n;
      // And no sampled feasible force is closer.
      for (int s = 0; s < 50; ++s) {
        TensionVector T(n);
        for (int i = 0; i < n; ++i) T(i) = kLo + (kHi - kLo) * unit(rng);
        EXPECT_GE((W * T - tau).norm(), r.norm() - 1e-9);
      }
    }
  }
  EXPECT_GT(infeasible, 300);  // the command range really exercises the infeasible branch
}

TEST(TensionDistribution, PaperStartAsksForMoreSidewaysForceThanCablesGive) {
  const Frame f;
  const StructureMatrix W = structure_at(f, Vec3(2.6, 2.0, 1.5));
  // model.md §7: the paper's gains ask for ≈195 N in y at t = 0 (m̂ w2 σ0 with σ0 = ρω).
  const Vec3 tau(0.0, 5.0 * 149.4794 * 0.8 * 0.1 * 3.14159265358979323846, 5.0 * 9.81);
  TensionDistribution out;
  tension_distribution(W, tau, 0.0, 10000.0, out);
  EXPECT_FALSE(out.feasible);
  EXPECT_LT(out.force.y(), tau.y());
  EXPECT_GT(out.force.y(), 0.0);
}

}  // namespace
}  // namespace cdpr
