#include "plant/tension_distribution.hpp"
#include "plant/dual_newton.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "test_support.hpp"

namespace cdpr {
namespace {

constexpr double kLo = 0.0, kHi = 400.0;

using test::structure_at;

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

namespace cdpr {
namespace {

// Fully constrained frames (the 8-cable cube, anchors above and below) with a tension floor, and
// suspended ones with 5 to 12 cables: the dual Newton method (automatic, N ≥ 5) against Dykstra's
// projections, cold and warm-started from a neighbouring pose's solution.
TEST(DualNewton, MinimumNormForFiveToTwelveCablesColdAndWarm) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> tension(12.0, 200.0), step(-0.02, 0.02);
  Frame cube;
  cube.anchors = {{0, 0, 3}, {3, 0, 3}, {3, 3, 3}, {0, 3, 3}, {0, 0, 0}, {3, 0, 0}, {3, 3, 0}, {0, 3, 0}};
  int converged = 0, trials = 0;
  for (int n : {5, 6, 8, 8, 12}) {
    for (int trial = 0; trial < 30; ++trial, ++trials) {
      const bool fully = n == 8 && trial % 2 == 0;
      const Frame f = fully ? cube : test::random_frame(n, rng);
      const Vec3 p = fully ? Vec3(1.5, 1.5, 1.5) + Vec3(step(rng), step(rng), step(rng)) * 20 : test::random_pose(rng);
      const double lo = fully ? 10.0 : 0.0, hi = 250.0;
      const StructureMatrix W = structure_at(f, p);
      TensionVector truth(n);
      for (int i = 0; i < n; ++i) truth(i) = tension(rng);
      const Vec3 tau = W * truth;
      const Eigen::VectorXd reference = dykstra_min_norm(W, tau, lo, hi);
      DualStart start;
      TensionDistribution cold;
      tension_distribution(W, tau, lo, hi, cold, TensionMethod::automatic, &start);
      ASSERT_TRUE(cold.feasible);
      EXPECT_LT((cold.tensions - reference).norm(), 1e-6 * (1.0 + reference.norm())) << "N=" << n << " trial " << trial;
      EXPECT_LT((W * cold.tensions - tau).norm(), 1e-9 * (1.0 + tau.norm()));
      EXPECT_TRUE(start.valid) << "a feasible answer leaves a warm start (recovered if the general method found it)";
      // A neighbouring pose and command from that start: the same minimum (its own truth).
      const Vec3 p2 = p + Vec3(step(rng), step(rng), step(rng));
      const StructureMatrix W2 = structure_at(f, p2);
      const Vec3 tau2 = W2 * truth;
      TensionDistribution warm;
      DualStart copy = start;
      tension_distribution(W2, tau2, lo, hi, warm, TensionMethod::automatic, &copy);
      const Eigen::VectorXd reference2 = dykstra_min_norm(W2, tau2, lo, hi);
      ASSERT_TRUE(warm.feasible);
      EXPECT_LT((warm.tensions - reference2).norm(), 1e-6 * (1.0 + reference2.norm()));
      // Did the warm start converge without the general method? (Its answer is held to Dykstra's above.)
      DualNewtonLanes<1> d;
      for (int i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) d.w[i][c][0] = W2(c, i);
      for (int c = 0; c < 3; ++c) d.tau[c][0] = tau2(c), d.y[c][0] = start.y[c];
      d.warm[0] = 1.0, d.run[0] = 1.0, d.ok[0] = 0.0;
      dual_newton_lanes<1>(d, n, lo, hi);
      converged += d.ok[0] != 0.0;
    }
  }
  EXPECT_GT(converged, trials * 9 / 10) << "warm starts converge without the general method";
}

// Eight lanes in lockstep give each lane the bits it gets alone, whatever its neighbours (cold or
// warm, feasible or not, converging in one step or failing).
TEST(DualNewton, LanesAreIndependentOfTheirNeighbours) {
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> force(-80.0, 80.0), coin(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 5 + trial % 8;
    DualNewtonLanes<8> all;
    DualNewtonLanes<1> one[8];
    for (int l = 0; l < 8; ++l) {
      const Frame f = test::random_frame(n, rng);
      const StructureMatrix W = structure_at(f, test::random_pose(rng));
      const Vec3 tau(force(rng), force(rng), 49.05 + std::abs(force(rng)));
      const bool warm = coin(rng) < 0.5;
      for (int i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) all.w[i][c][l] = one[l].w[i][c][0] = W(c, i);
      for (int c = 0; c < 3; ++c) {
        all.tau[c][l] = one[l].tau[c][0] = tau(c);
        all.y[c][l] = one[l].y[c][0] = force(rng) * 0.01;
      }
      all.warm[l] = one[l].warm[0] = warm ? 1.0 : 0.0;
      all.run[l] = one[l].run[0] = coin(rng) < 0.9 ? 1.0 : 0.0;
      all.ok[l] = one[l].ok[0] = 0.0;
    }
    dual_newton_lanes<8>(all, n, 0.0, 300.0);
    for (int l = 0; l < 8; ++l) {
      dual_newton_lanes<1>(one[l], n, 0.0, 300.0);
      ASSERT_EQ(all.ok[l], one[l].ok[0]) << trial << " lane " << l;
      if (all.ok[l] == 0.0) continue;
      for (int i = 0; i < n; ++i) ASSERT_EQ(all.T[i][l], one[l].T[i][0]);
      for (int c = 0; c < 3; ++c) ASSERT_EQ(all.F[c][l], one[l].F[c][0]);
    }
  }
}

// An infeasible command: the lanes report failure, and tension_distribution falls back to the
// nearest feasible force (plant/nearest_force.hpp, the general method's answer), leaving no warm start.
TEST(DualNewton, InfeasibleCommandsFallBackToTheNearestForce) {
  std::mt19937_64 rng(23);
  const Frame f = test::random_frame(6, rng);
  const StructureMatrix W = structure_at(f, test::random_pose(rng));
  DualStart start;
  TensionDistribution out, general;
  const Vec3 tau(400.0, 0.0, 10.0);  // far more sideways than up: outside the suspended frame's set
  tension_distribution(W, tau, 0.0, 100.0, out, TensionMethod::automatic, &start);
  tension_distribution(W, tau, 0.0, 100.0, general, TensionMethod::general);
  EXPECT_FALSE(out.feasible);
  EXPECT_FALSE(start.valid);
  EXPECT_FALSE(general.feasible);
  EXPECT_LT((out.tensions - general.tensions).norm(), 1e-9 * general.tensions.norm());
  EXPECT_LT((out.force - general.force).norm(), 1e-9 * general.force.norm());
}

}  // namespace
}  // namespace cdpr
