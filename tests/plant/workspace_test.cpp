// The capacity margin (plant/workspace.hpp) against independent truths: frames whose available
// force set is a box one can write down, and GLPK's simplex method on the linear program
// "W T = f, T_min ≤ T ≤ T_max" at random points of several frames.
#include "plant/workspace.hpp"

#include <glpk.h>
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <random>

#include "job/presets.hpp"
#include "test_support.hpp"

namespace cdpr {
namespace {

// max t ≥ 0 such that f + t d = W T for some T in [lo, hi]^N (d = 0: t = 0, feasibility of f),
// by GLPK's primal simplex. nullopt: no such T, f itself is infeasible.
std::optional<double> lp_reach(const StructureMatrix& W, double lo, double hi, const Vec3& f, const Vec3& d) {
  const int n = static_cast<int>(W.cols());
  glp_prob* lp = glp_create_prob();
  glp_set_obj_dir(lp, GLP_MAX);
  glp_add_rows(lp, 3);
  for (int r = 0; r < 3; ++r) glp_set_row_bnds(lp, r + 1, GLP_FX, f(r), f(r));
  glp_add_cols(lp, n + 1);
  for (int k = 0; k < n; ++k) glp_set_col_bnds(lp, k + 1, lo == hi ? GLP_FX : GLP_DB, lo, hi);
  glp_set_col_bnds(lp, n + 1, d.isZero() ? GLP_FX : GLP_LO, 0.0, 0.0);  // t
  glp_set_obj_coef(lp, n + 1, 1.0);
  std::vector<int> ia(1), ja(1);
  std::vector<double> ar(1);
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < n; ++k) ia.push_back(r + 1), ja.push_back(k + 1), ar.push_back(W(r, k));
    // W T − t d = f. (A coefficient of 1e-17 left in makes GLPK's scaled phase 1 report no feasible
    // point for a feasible f: such round-off is dropped.)
    if (std::abs(d(r)) > 1e-12) ia.push_back(r + 1), ja.push_back(n + 1), ar.push_back(-d(r));
  }
  glp_load_matrix(lp, static_cast<int>(ia.size()) - 1, ia.data(), ja.data(), ar.data());
  glp_term_out(GLP_OFF);
  glp_scale_prob(lp, GLP_SF_AUTO);
  glp_smcp parm;
  glp_init_smcp(&parm);
  parm.msg_lev = GLP_MSG_OFF;
  const int ret = glp_simplex(lp, &parm);
  std::optional<double> out;
  if (ret == 0 && glp_get_status(lp) == GLP_OPT) out = glp_get_obj_val(lp);
  glp_delete_prob(lp);
  return out;
}

using test::structure_at;

Frame frame_of(std::vector<Vec3> anchors, double lo, double hi) {
  Frame f;
  f.anchors = std::move(anchors);
  f.tension_min = lo;
  f.tension_max = hi;
  return f;
}

// Three cables pulling along +x, +y, +z from the origin: W = I, so Z = [lo, hi]³ and the margin is
// the box's smallest clearance to a face of that cube.
TEST(Workspace, OrthogonalCablesGiveTheCubeOfTensions) {
  const Frame f = frame_of({{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, 2.0, 50.0);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> c(-10, 60), b(0, 10);
  for (int trial = 0; trial < 200; ++trial) {
    const ForceBox box{Vec3(c(rng), c(rng), c(rng)), Vec3(b(rng), b(rng), b(rng))};
    double expected = INFINITY;
    for (int a = 0; a < 3; ++a)
      expected = std::min({expected, 50.0 - box.center(a) - box.half_widths(a), box.center(a) - box.half_widths(a) - 2.0});
    const CapacityMargin m = capacity_margin(f, Vec3::Zero(), box);
    EXPECT_NEAR(m.margin, expected, 1e-12) << trial;
  }
}

// Six cables in opposed pairs along the axes: Z = [lo − hi, hi − lo]³. Along +z, cable 2 (+z) is at
// T_max and cable 5 (−z) at T_min on the facet that binds.
TEST(Workspace, OpposedPairsGiveTheSymmetricBoxAndNameTheCables) {
  const Frame f = frame_of({{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {-1, 0, 0}, {0, -1, 0}, {0, 0, -1}}, 10.0, 100.0);
  const ForceBox box{Vec3(5, -20, 60), Vec3(1, 2, 3)};
  const CapacityMargin m = capacity_margin(f, Vec3::Zero(), box);
  EXPECT_NEAR(m.margin, 90.0 - 63.0, 1e-12);
  EXPECT_NEAR(m.normal.z(), 1.0, 1e-12);
  EXPECT_NEAR(m.force.z(), 63.0, 1e-12);
  EXPECT_TRUE(m.at_max & (1u << 2));
  EXPECT_TRUE(m.at_min & (1u << 5));
  EXPECT_FALSE((m.at_max | m.at_min) & (1u << 0 | 1u << 3)) << "the x cables do not bound a z facet";
  const ForceBox too_much{Vec3(0, 0, 95), Vec3(0, 0, 0)};
  EXPECT_NEAR(capacity_margin(f, Vec3::Zero(), too_much).margin, -5.0, 1e-12);
}

// At the height of the paper's anchors W has rank 2 (every cable horizontal): no tension holds the
// weight, and the margin is −m̂ g. A horizontal force inside the square of the four cables is feasible
// with margin 0; at an anchor itself there is no W at all.
TEST(Workspace, FlatAndDegeneratePoses) {
  const Frame paper;
  const ForceBox weight{Vec3(0, 0, paper.mass * paper.gravity), Vec3::Zero()};
  EXPECT_NEAR(capacity_margin(paper, Vec3(2, 2, 3), weight).margin, -paper.mass * paper.gravity, 1e-9);
  const ForceBox sideways{Vec3(3, 1, 0), Vec3::Zero()};
  const CapacityMargin flat = capacity_margin(paper, Vec3(2, 2, 3), sideways);
  EXPECT_EQ(flat.margin, 0.0);
  EXPECT_TRUE(lp_reach(structure_at(paper, Vec3(2, 2, 3)), 0, 1e4, sideways.center, Vec3::Zero()).has_value());
  const ForceBox outward{Vec3(1e5, 0, 0), Vec3::Zero()};
  EXPECT_LT(capacity_margin(paper, Vec3(2, 2, 3), outward).margin, 0.0);
  EXPECT_EQ(capacity_margin(paper, paper.anchors[1], weight).margin, -INFINITY);
}

// A preset's frame with other tension limits.
Frame preset_with(const char* name, double lo, double hi) {
  Frame f = find_preset(name)->frame;
  f.tension_min = lo;
  f.tension_max = hi;
  return f;
}

// For every frame, 1 200 random points of a box around its anchors (some outside, some above) and
// random required boxes: margin ≥ 0 exactly where the LP finds all eight vertices feasible; where it
// is ≥ 0, the LP's largest step from the binding vertex along the facet normal is the margin, and
// along random directions from random vertices it is at least the margin (the margin is the radius
// of a ball inside Z around every required force).
void check_against_lp(const Frame& frame, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Vec3 lo = frame.anchors[0], hi = frame.anchors[0];
  for (const Vec3& a : frame.anchors) lo = lo.cwiseMin(a), hi = hi.cwiseMax(a);
  lo -= Vec3::Constant(0.5), hi += Vec3::Constant(0.3);
  std::uniform_real_distribution<double> u(0, 1), width(0, 8);
  std::normal_distribution<double> normal;
  const double scale = frame.tension_max;
  int feasible = 0, infeasible = 0, skipped = 0;
  for (int trial = 0; trial < 1200; ++trial) {
    const Vec3 p = lo + (hi - lo).cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
    const ForceBox box{Vec3(0, 0, frame.mass * frame.gravity), Vec3(width(rng), width(rng), width(rng))};
    const StructureMatrix W = structure_at(frame, p);
    const CapacityMargin m = capacity_margin(W, frame.tension_min, frame.tension_max, box);
    ASSERT_FALSE(std::isnan(m.margin));
    if (std::abs(m.margin) < 1e-6 * scale) {  // on the boundary: the LP's tolerance decides
      ++skipped;
      continue;
    }
    bool all = true;
    for (int v = 0; v < 8; ++v) {
      Vec3 f = box.center;
      for (int a = 0; a < 3; ++a) f(a) += ((v >> a) & 1) ? box.half_widths(a) : -box.half_widths(a);
      all = all && lp_reach(W, frame.tension_min, frame.tension_max, f, Vec3::Zero()).has_value();
    }
    ASSERT_EQ(all, m.feasible()) << "point " << p.transpose() << " margin " << m.margin;
    if (!m.feasible()) {
      ++infeasible;
      EXPECT_FALSE(lp_reach(W, frame.tension_min, frame.tension_max, m.force, Vec3::Zero()).has_value())
          << "the named vertex is the infeasible one";
      continue;
    }
    ++feasible;
    const auto along = lp_reach(W, frame.tension_min, frame.tension_max, m.force, m.normal);
    ASSERT_TRUE(along.has_value());
    EXPECT_NEAR(*along, m.margin, 1e-6 * scale) << "point " << p.transpose() << " box " << box.half_widths.transpose() << " vertex " << m.force.transpose() << " normal " << m.normal.transpose();
    for (int r = 0; r < 3; ++r) {
      const Vec3 d = Vec3(normal(rng), normal(rng), normal(rng)).normalized();
      Vec3 f = box.center;
      for (int a = 0; a < 3; ++a) f(a) += u(rng) < 0.5 ? box.half_widths(a) : -box.half_widths(a);
      const auto reach = lp_reach(W, frame.tension_min, frame.tension_max, f, d);
      ASSERT_TRUE(reach.has_value());
      EXPECT_GE(*reach, m.margin - 1e-6 * scale);
    }
  }
  std::printf("frame of %d cables [%g, %g]: %d feasible, %d infeasible, %d on the boundary\n", frame.cables(),
              frame.tension_min, frame.tension_max, feasible, infeasible, skipped);
  EXPECT_GE(feasible + infeasible, 1000);
  EXPECT_GT(feasible, 100) << "the test must see both kinds of point";
  EXPECT_GT(infeasible, 100);
  EXPECT_LT(skipped, 100);
}

TEST(Workspace, PaperFrameAgreesWithLinearProgram) {
  check_against_lp(Frame{}, 1);
  Frame tight;  // a tension floor and a ceiling that binds: 4 cables share 49 N
  tight.tension_min = 2.0;
  tight.tension_max = 300.0;
  check_against_lp(tight, 2);
}

// Every preset (job/presets.hpp) as it is, and with other tension limits.
TEST(Workspace, PresetFramesAgreeWithLinearProgram) {
  std::uint64_t seed = 3;
  for (const FramePreset& p : frame_presets()) {
    if (p.platform) continue;  // a rigid platform's workspace is 6-D (tests/plant/platform_test.cpp)
    SCOPED_TRACE(p.name);
    check_against_lp(p.frame, seed++);
  }
  check_against_lp(preset_with("rectangle-6", 0.0, 10000.0), seed++);
  check_against_lp(preset_with("rectangle-6", 5.0, 200.0), seed++);
  check_against_lp(preset_with("cube-8", 0.0, 10000.0), seed++);
  check_against_lp(preset_with("cube-8", 10.0, 100.0), seed++);
}

TEST(Workspace, OtherFramesAgreeWithLinearProgram) {
  std::mt19937_64 rng(9);
  for (int n : {5, 7, 12}) check_against_lp(test::random_frame(n, rng), 10 + n);
}

TEST(Workspace, GridHoldsThePointMarginsInOrder) {
  const Frame paper;
  const ForceBox weight{Vec3(0, 0, paper.mass * paper.gravity), Vec3(1, 1, 1)};
  const WorkspaceGrid g = workspace_grid(paper, weight, Vec3(0, 0, 0), Vec3(4, 4, 3), 0.5);
  EXPECT_EQ(g.nx, 9);
  EXPECT_EQ(g.ny, 9);
  EXPECT_EQ(g.nz, 7);
  ASSERT_EQ(g.margin.size(), 9u * 9u * 7u);
  for (int k = 0; k < g.nz; ++k)
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx; ++i)
        EXPECT_EQ(g.at(i, j, k), capacity_margin(paper, g.point(i, j, k), weight).margin);
  EXPECT_GT(g.feasible_fraction(), 0.2);
  EXPECT_LT(g.feasible_fraction(), 0.9);
  EXPECT_FALSE(g.at(0, 0, 6) >= 0) << "an anchor is not a pose";
  EXPECT_THROW(workspace_grid(paper, weight, Vec3(0, 0, 0), Vec3(4, 4, 3), 0.0), std::invalid_argument);
  EXPECT_THROW(workspace_grid(paper, weight, Vec3(0, 0, 0), Vec3(4, 4, 3), 1e-3), std::invalid_argument);
  EXPECT_THROW(workspace_grid(paper, weight, Vec3(1, 0, 0), Vec3(0, 4, 3), 0.1), std::invalid_argument);
}

}  // namespace
}  // namespace cdpr
