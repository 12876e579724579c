// `cdpr-tune workspace` / POST /v1/workspace (job/workspace_map.hpp): the grid, its JSON, CSV and SVG.
#include "job/workspace_map.hpp"

#include <gtest/gtest.h>

#include <random>

#include <sstream>

namespace cdpr {
namespace {

using nlohmann::json;

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// The paper frame's box is [0, 4]² × [0, 3] (down to the floor); at 0.5 m that is 9 × 9 × 7 points,
// each the capacity margin at that point for the job's required forces.
TEST(WorkspaceMap, TheGridCoversTheFrameDownToTheFloor) {
  const JobDocument job = parse_job_document(json::object());
  WorkspaceMapOptions options;
  options.step = 0.5;
  const WorkspaceMap map = workspace_map(job, options, "--grid");
  EXPECT_EQ(map.lower, Vec3(0, 0, 0));
  EXPECT_EQ(map.upper, Vec3(4, 4, 3));
  ASSERT_EQ(map.grid.nx, 9);
  ASSERT_EQ(map.grid.ny, 9);
  ASSERT_EQ(map.grid.nz, 7);
  std::size_t feasible = 0;
  for (int k = 0; k < 7; ++k)
    for (int j = 0; j < 9; ++j)
      for (int i = 0; i < 9; ++i) {
        const double m = capacity_margin(job.model.frame, map.grid.point(i, j, k), map.box).margin;
        EXPECT_EQ(map.grid.at(i, j, k), m);
        feasible += m >= 0;
      }
  const json out = workspace_json(job, map);
  EXPECT_EQ(out["feasible_node_fraction"].get<double>(), feasible / 567.0);
  EXPECT_EQ(out["feasible_fraction"].get<double>(), map.feasible_fraction);
  ASSERT_EQ(out["margins"].size(), 567u);
  EXPECT_TRUE(out["margins"][9 * 9 * 6].is_null()) << "(0, 0, 3) is anchor 1: not a pose";
  EXPECT_EQ(out["checks"]["workspace"]["status"], "passed");
  EXPECT_EQ(out["grid"]["nz"], 7);
  std::ostringstream csv;
  write_workspace_csv(csv, map);
  EXPECT_EQ(count(csv.str(), "\n"), 568u);
  EXPECT_EQ(csv.str().rfind("x,y,z,margin\n0,0,0,", 0), 0u);
  // Default slices: the circle's height 1.5 m and the quarter heights 0.75, 1.5, 2.25 m, once each.
  ASSERT_EQ(map.slices.size(), 3u);
  EXPECT_EQ(map.slices[1].lower.z(), 1.5);
  const std::string svg = workspace_svg(job, map);
  EXPECT_EQ(count(svg, "% of the area feasible</text>"), 3u);
  EXPECT_EQ(count(svg, "<circle"), 3u * 4u) << "four anchors on each slice";
  EXPECT_EQ(count(svg, "<polyline"), 3u) << "the trajectory on each slice";
  EXPECT_EQ(svg.find("red x"), std::string::npos) << "no violation to mark";
}

// A trajectory that leaves the workspace is mapped, not refused: the map says where it fails.
TEST(WorkspaceMap, ALeavingTrajectoryIsShownNotRefused) {
  const JobDocument job = parse_job_document(json::parse(
      R"({"trajectory": {"type": "line", "start": [2, 2, 1.5], "end": [4.6, 2, 1.5], "duration": 4}, "simulation": {"duration": 5}})"));
  WorkspaceMapOptions options;
  options.step = 0.25;
  options.slices = {1.5, 2.5};
  const WorkspaceMap map = workspace_map(job, options, "--grid");
  EXPECT_EQ(map.checks["workspace"]["status"], "failed");
  EXPECT_EQ(map.slices.size(), 2u);
  const std::string svg = workspace_svg(job, map);
  EXPECT_NE(svg.find("red x: its first infeasible point"), std::string::npos);
  EXPECT_EQ(count(svg, "&#215;"), 2u);
}

TEST(WorkspaceMap, BadOptionsAndTooFineAGridNameTheirField) {
  const JobDocument job = parse_job_document(json::object());
  WorkspaceMapOptions options;
  options.step = 0;
  EXPECT_THROW(options.validate("grid", "slices"), JobError);
  options.step = 0.1;
  options.max_points = 1000;
  try {
    workspace_map(job, options, "grid");
    FAIL();
  } catch (const JobError& e) {
    EXPECT_EQ(e.path(), "grid");
    EXPECT_NE(std::string(e.what()).find("at most 1000 points"), std::string::npos) << e.what();
  }
  options.max_points = kMaxWorkspacePoints;
  options.step = 1e-4;
  EXPECT_THROW(workspace_map(job, options, "grid"), JobError);
}

}  // namespace
}  // namespace cdpr

namespace {

// Issue 24: the feasible fraction was the share of grid nodes, and the box's faces (always infeasible
// for a frame whose anchors span it) made it fall as the grid coarsened: paper-4 71.9 % at 0.25 m,
// 87.6 % at 0.1 m, while 10⁵ random points give 98.7 %. It is now the share of the volume (Halton
// points), held here to a Monte Carlo estimate from the capacity margin at 20 000 uniform random
// points (the margin itself is held to a GLPK LP in tests/plant/workspace_test.cpp) and to the
// same value at both grids.
TEST(WorkspaceMap, TheFeasibleFractionIsOfTheVolumeWhateverTheGrid) {
  for (const char* preset : {"paper-4", "rectangle-6", "cube-8"}) {
    const cdpr::JobDocument job = cdpr::parse_job_document(nlohmann::json{{"plant", {{"preset", preset}}}});
    cdpr::WorkspaceMapOptions coarse, fine;
    coarse.step = 0.25;
    fine.step = 0.1;
    const cdpr::WorkspaceMap a = cdpr::workspace_map(job, coarse, "--grid"), b = cdpr::workspace_map(job, fine, "--grid");
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    int inside = 0;
    const int samples = 20000;
    for (int i = 0; i < samples; ++i) {
      const cdpr::Vec3 p = a.lower + (a.upper - a.lower).cwiseProduct(cdpr::Vec3(u01(rng), u01(rng), u01(rng)));
      inside += cdpr::capacity_margin(job.model.frame, p, a.box).margin >= 0;
    }
    const double monte_carlo = static_cast<double>(inside) / samples;  // ± 0.4 % (2σ at 90 %)
    EXPECT_NEAR(a.feasible_fraction, monte_carlo, 0.02) << preset << " at 0.25 m";
    EXPECT_NEAR(b.feasible_fraction, monte_carlo, 0.01) << preset << " at 0.1 m";
    EXPECT_LT(a.grid.feasible_fraction(), a.feasible_fraction - 0.02) << preset << ": the nodes' share is the biased one";
  }
}

}  // namespace
