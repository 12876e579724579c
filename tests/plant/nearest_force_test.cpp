// plant/nearest_force.hpp: the lockstep nearest feasible force, against an exact certificate (the
// projection onto a convex set is characterised by a variational inequality whose worst case over the
// zonotope is one box vertex), against the general method (BVLS and the active-set minimum norm of
// tension_distribution.cpp, a different algorithm), and lane by lane against itself on one lane.
#include "plant/nearest_force.hpp"
#include "plant/tension_distribution.hpp"

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "test_support.hpp"

namespace cdpr {
namespace {

constexpr double kLo = 5.0, kHi = 300.0;

using test::structure_at;

// One lane: ok, and T, F where ok.
bool solve_one(const StructureMatrix& W, const Vec3& tau, TensionVector& T, Vec3& F) {
  const int n = static_cast<int>(W.cols());
  NearestForceLanes<1> d;
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) d.w[i][c][0] = W(c, i);
  for (int c = 0; c < 3; ++c) d.tau[c][0] = tau(c);
  d.run[0] = 1.0;
  d.warm[0] = 0.0;
  nearest_force_lanes<1>(d, n, kLo, kHi);
  EXPECT_EQ(d.run[0], 0.0);
  T.resize(n);
  for (int i = 0; i < n; ++i) T(i) = d.T[i][0];
  F = Vec3(d.F[0][0], d.F[1][0], d.F[2][0]);
  return d.ok[0] != 0.0;
}

// A command answered both ways: by the general method (the reference) and by one lane.
struct BothAnswers {
  TensionDistribution general;
  TensionVector T;
  Vec3 F;
  bool ok = false;
};
BothAnswers answer_both(const StructureMatrix& W, const Vec3& tau) {
  BothAnswers a;
  tension_distribution(W, tau, kLo, kHi, a.general, TensionMethod::general);
  a.ok = solve_one(W, tau, a.T, a.F);
  return a;
}

// The general method's answer (tension_distribution.cpp's BVLS and active set: another algorithm):
// the same force to 1e-8 and the same minimum-norm tensions to 1e-6.
void expect_general_answer(const TensionVector& T, const Vec3& F, const TensionDistribution& general,
                           const Vec3& tau, const std::string& what) {
  EXPECT_LT((F - general.force).norm(), 1e-8 * (1 + tau.norm())) << what;
  EXPECT_LT((T - general.tensions).norm(), 1e-6 * (1 + T.norm())) << what;
}

// Commands from well inside the set to far outside it, in every direction.
Vec3 random_command(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> side(-900.0, 900.0), up(-300.0, 1500.0);
  return Vec3(side(rng), side(rng), up(rng));
}

TEST(NearestForce, IsTheProjectionOntoTheFeasibleForcesAndTheGeneralMethodsAnswer) {
  std::mt19937_64 rng(26);
  for (int n : {3, 4, 5, 6, 8, 12}) {
    int infeasible = 0, answered = 0;
    for (int trial = 0; trial < 400; ++trial) {
      const Frame f = test::random_frame(n, rng);
      const StructureMatrix W = structure_at(f, test::random_pose(rng));
      const Vec3 tau = random_command(rng);
      const auto [general, T, F, ok] = answer_both(W, tau);
      if (general.feasible) {
        EXPECT_FALSE(ok) << "N=" << n << " trial " << trial << ": a feasible command is not answered";
        continue;
      }
      ++infeasible;
      if (!ok) continue;
      ++answered;
      EXPECT_GE(T.minCoeff(), kLo);
      EXPECT_LE(T.maxCoeff(), kHi);
      EXPECT_LT((W * T - F).norm(), 1e-12 * (1 + T.sum()));
      // (τ − F)·(F' − F) ≤ 0 for all F' ∈ Z; the left side is largest at the vertex sign(Wᵀ(τ − F)).
      const Vec3 r = tau - F;
      const TensionVector g = W.transpose() * r;
      TensionVector vertex(n);
      for (int i = 0; i < n; ++i) vertex(i) = g(i) > 0 ? kHi : kLo;
      EXPECT_LE(r.dot(W * vertex - F), 1e-9 * (1 + tau.squaredNorm())) << "N=" << n << " trial " << trial;
      expect_general_answer(T, F, general, tau, "N=" + std::to_string(n) + " trial " + std::to_string(trial));
    }
    EXPECT_GT(infeasible, 100) << "N=" << n << ": the commands exercise the infeasible case";
    EXPECT_GE(answered, infeasible * 98 / 100) << "N=" << n << ": the general method is the exception";
  }
}

// Commands inside the set, on its boundary's faces and within rounding of them: never answered, so
// that tension_distribution() keeps them feasible.
TEST(NearestForce, NeverAnswersACommandTheCablesCanMeet) {
  std::mt19937_64 rng(27);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int n : {3, 4, 6, 8}) {
    for (int trial = 0; trial < 300; ++trial) {
      const Frame f = test::random_frame(n, rng);
      const StructureMatrix W = structure_at(f, test::random_pose(rng));
      TensionVector T0(n);
      for (int i = 0; i < n; ++i) {
        const double u = unit(rng);
        T0(i) = trial % 3 == 0 ? (u < 0.5 ? kLo : kHi) : kLo + (kHi - kLo) * u;  // a vertex, or inside
      }
      const Vec3 tau = W * T0;
      TensionVector T;
      Vec3 F;
      EXPECT_FALSE(solve_one(W, tau, T, F)) << "N=" << n << " trial " << trial;
      if (trial % 3 == 0) continue;  // (at a vertex the N ≤ 4 closed forms may miss by rounding: infeasible)
      TensionDistribution out;
      tension_distribution(W, tau, kLo, kHi, out);
      EXPECT_TRUE(out.feasible) << "N=" << n << " trial " << trial;
    }
  }
}

// Three anchors in a line (rectangle-6's long sides): three cables always in one plane, hexagonal
// facets on which T is not unique; the answer is the general method's minimum-norm T.
TEST(NearestForce, ThreeCablesInOnePlaneGetTheMinimumNormTensions) {
  std::mt19937_64 rng(30);
  std::uniform_real_distribution<double> x(1.0, 5.0), y(0.8, 3.2), z(0.5, 2.5);
  Frame f;
  f.anchors = {{0, 0, 3}, {3, 0, 3}, {6, 0, 3}, {6, 4, 3}, {3, 4, 3}, {0, 4, 3}};
  int infeasible = 0, answered = 0, moved = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    const StructureMatrix W = structure_at(f, Vec3(x(rng), y(rng), z(rng)));
    const Vec3 tau = random_command(rng);
    const auto [general, T, F, ok] = answer_both(W, tau);
    if (general.feasible) continue;
    ++infeasible;
    if (!ok) continue;
    ++answered;
    int inside = 0;  // cables strictly inside the box: three on a hexagonal facet's interior
    for (int i = 0; i < 6; ++i) inside += T(i) > kLo && T(i) < kHi;
    moved += inside == 3;
    expect_general_answer(T, F, general, tau, "trial " + std::to_string(trial));
  }
  EXPECT_GE(answered, infeasible * 98 / 100);
  EXPECT_GT(moved, 20) << "the hexagonal facets' interiors are exercised";
}

// Two cables leaving the point along one line: their pair spans no facet and T is not unique on the
// faces they share; whatever the lanes answer is still the general method's answer.
TEST(NearestForce, ParallelCablesGiveTheGeneralMethodsAnswerOrNone) {
  std::mt19937_64 rng(28);
  int answered = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Frame f = test::random_frame(5, rng);
    const Vec3 P = test::random_pose(rng);
    f.anchors[1] = P + 1.7 * (f.anchors[0] - P);  // the same direction as cable 0, further out
    const StructureMatrix W = structure_at(f, P);
    const Vec3 tau = random_command(rng);
    const auto [general, T, F, ok] = answer_both(W, tau);
    if (!ok) continue;
    ++answered;
    ASSERT_FALSE(general.feasible);
    expect_general_answer(T, F, general, tau, "trial " + std::to_string(trial));
  }
  EXPECT_GT(answered, 0);
}

// Eight lanes in lockstep give each lane the bits it gets alone, whatever its neighbours: feasible or
// not, run or not, warm from their own previous facet (kept, while a neighbour searches every facet),
// warm from a wrong one, or cold. A lane not run keeps its warm start.
TEST(NearestForce, LanesAreIndependentOfTheirNeighbours) {
  std::mt19937_64 rng(29);
  std::uniform_real_distribution<double> coin(0, 1);
  std::normal_distribution<double> nudge(0.0, 1.0);
  int kept = 0, mixed = 0;
  for (int trial = 0; trial < 120; ++trial) {
    const int n = 3 + trial % 10;
    NearestForceLanes<8> all;
    NearestForceLanes<1> one[8];
    for (int l = 0; l < 8; ++l) {
      const Frame f = test::random_frame(n, rng);
      const StructureMatrix W = structure_at(f, test::random_pose(rng));
      Vec3 tau = random_command(rng);
      const double kind = coin(rng);  // own facet, a random one, or cold
      double pair[2] = {0, 1}, warm = 0.0;
      if (kind < 0.5) {  // the facet of τ's answer, then τ moved a little: usually the same facet
        NearestForceLanes<1> first;
        first.pair[0][0] = 0.0, first.pair[1][0] = 1.0;
        for (int i = 0; i < n; ++i)
          for (int c = 0; c < 3; ++c) first.w[i][c][0] = W(c, i);
        for (int c = 0; c < 3; ++c) first.tau[c][0] = tau(c);
        first.run[0] = 1.0, first.warm[0] = 0.0;
        nearest_force_lanes<1>(first, n, kLo, kHi);
        pair[0] = first.pair[0][0], pair[1] = first.pair[1][0], warm = first.warm[0];
        tau += Vec3(nudge(rng), nudge(rng), nudge(rng));
      } else if (kind < 0.75) {
        pair[0] = static_cast<int>(coin(rng) * (n - 1));
        pair[1] = pair[0] + 1 + static_cast<int>(coin(rng) * (n - 1 - pair[0]));
        warm = 1.0;
      }
      for (int i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) all.w[i][c][l] = one[l].w[i][c][0] = W(c, i);
      for (int c = 0; c < 3; ++c) all.tau[c][l] = one[l].tau[c][0] = tau(c);
      all.run[l] = one[l].run[0] = coin(rng) < 0.9 ? 1.0 : 0.0;
      all.warm[l] = one[l].warm[0] = warm;
      all.pair[0][l] = one[l].pair[0][0] = pair[0], all.pair[1][l] = one[l].pair[1][0] = pair[1];
    }
    double in_pair[2][8], in_warm[8], in_run[8];
    for (int l = 0; l < 8; ++l)
      in_pair[0][l] = all.pair[0][l], in_pair[1][l] = all.pair[1][l], in_warm[l] = all.warm[l], in_run[l] = all.run[l];
    nearest_force_lanes<8>(all, n, kLo, kHi);
    int kept_here = 0, searched_here = 0;
    for (int l = 0; l < 8; ++l) {
      nearest_force_lanes<1>(one[l], n, kLo, kHi);
      ASSERT_EQ(all.ok[l], one[l].ok[0]) << trial << " lane " << l;
      ASSERT_EQ(all.pair[0][l], one[l].pair[0][0]) << trial << " lane " << l;
      ASSERT_EQ(all.pair[1][l], one[l].pair[1][0]) << trial << " lane " << l;
      ASSERT_EQ(all.warm[l], one[l].warm[0]) << trial << " lane " << l;
      if (in_run[l] == 0.0) {  // not run: its warm start as it was
        EXPECT_EQ(all.warm[l], in_warm[l]);
        EXPECT_EQ(all.pair[0][l], in_pair[0][l]);
        EXPECT_EQ(all.pair[1][l], in_pair[1][l]);
        continue;
      }
      const bool same = all.pair[0][l] == in_pair[0][l] && all.pair[1][l] == in_pair[1][l];
      kept_here += in_warm[l] != 0.0 && all.ok[l] != 0.0 && same;
      searched_here += in_warm[l] == 0.0 || !same;
      if (all.ok[l] == 0.0) continue;
      for (int i = 0; i < n; ++i) ASSERT_EQ(all.T[i][l], one[l].T[i][0]);
      for (int c = 0; c < 3; ++c) ASSERT_EQ(all.F[c][l], one[l].F[c][0]);
    }
    kept += kept_here;
    mixed += kept_here > 0 && searched_here > 0;
  }
  EXPECT_GT(kept, 150) << "lanes answered on their warm facet";
  EXPECT_GT(mixed, 60) << "batches where some lanes keep their facet while others search";
}

// The warm start: a command that moves a little each step, with tension_distribution()'s DualStart
// carried from step to step as a rollout carries it, keeps the general method's answer on every step,
// whichever facet it starts from (a wrong one only costs the full search).
TEST(NearestForce, AWarmStartKeepsTheAnswer) {
  std::mt19937_64 rng(31);
  std::normal_distribution<double> step(0.0, 3.0);
  std::uniform_real_distribution<double> coin(0, 1);
  for (int n : {4, 6, 8}) {
    const Frame f = test::random_frame(n, rng);
    Vec3 P = test::random_pose(rng), tau(700.0, -200.0, 300.0);
    DualStart start;
    int infeasible = 0, warm = 0;
    for (int k = 0; k < 600; ++k) {
      P += Vec3(step(rng), step(rng), step(rng)) * 1e-3;
      tau += Vec3(step(rng), step(rng), step(rng));
      if (k % 50 == 0) start.facet[0] = 0, start.facet[1] = n - 1;  // now and then a wrong facet
      warm += start.facet_valid;
      const StructureMatrix W = structure_at(f, P);
      TensionDistribution out, general;
      tension_distribution(W, tau, kLo, kHi, out, TensionMethod::automatic, &start);
      tension_distribution(W, tau, kLo, kHi, general, TensionMethod::general);
      ASSERT_EQ(out.feasible, general.feasible) << "N=" << n << " k=" << k;
      if (out.feasible) continue;
      ++infeasible;
      expect_general_answer(out.tensions, out.force, general, tau, "N=" + std::to_string(n) + " k=" + std::to_string(k));
    }
    EXPECT_GT(infeasible, 500) << "N=" << n;
    EXPECT_GT(warm, 400) << "N=" << n << ": most steps start warm";
  }
}

}  // namespace
}  // namespace cdpr
