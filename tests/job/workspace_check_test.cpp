// The feasibility check of a job's trajectory before it runs (job/workspace_check.hpp).
#include "job/workspace_check.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "job/optimize.hpp"
#include "job/report.hpp"

namespace cdpr {
namespace {

using nlohmann::json;

// A straight line from the middle of the paper's frame out past its x = 4 side at z = 1.5.
json line_out(double end_x) {
  return {{"trajectory", {{"type", "line"}, {"start", {2, 2, 1.5}}, {"end", {end_x, 2, 1.5}}, {"duration", 4}}},
          {"simulation", {{"duration", 5}}}};
}

// The paper's circle accelerates only horizontally, |P̈_d| = ρ ω² (reached at t = 0 in x), so the
// box is m̂ ρ ω² wide in x and y and flat in z; the whole lap stays inside the square of anchors.
TEST(WorkspaceCheck, ThePapersJobPasses) {
  const JobDocument job = parse_job_document(json::object());
  const ForceBox box = required_forces(job);
  const double w = 0.1 * 3.14159265358979323846;
  EXPECT_NEAR(box.center.z(), 5.0 * 9.81, 1e-12);
  EXPECT_NEAR(box.half_widths.x(), 5.0 * 0.8 * w * w, 1e-12);
  EXPECT_NEAR(box.half_widths.y(), 5.0 * 0.8 * w * w, 1e-9);
  EXPECT_EQ(box.half_widths.z(), 0.0);
  const json c = run_checks(job)["workspace"];
  EXPECT_EQ(c["status"], "passed");
  EXPECT_GT(c["min_margin"].get<double>(), 1.0);
  EXPECT_FALSE(c.contains("violation"));
}

// Scenario two's disturbance and a heavier true mass widen the box by their worst case.
TEST(WorkspaceCheck, TheBoxCoversEveryScenario) {
  const JobDocument job = parse_job_document(json::parse(R"({"scenarios": [{"name": "a"},
      {"name": "b", "mass_scale": 1.2, "disturbance": {"type": "sinusoid", "amplitude": [4, -2, 4]}}]})"));
  const ForceBox box = required_forces(job);
  const double a = 0.8 * std::pow(0.1 * 3.14159265358979323846, 2);
  EXPECT_NEAR(box.half_widths.x(), 1.2 * 5.0 * a + 4.0, 1e-9);
  EXPECT_NEAR(box.half_widths.y(), 1.2 * 5.0 * a + 2.0, 1e-9);
  EXPECT_NEAR(box.half_widths.z(), 4.0 + 0.2 * 5.0 * 9.81, 1e-9);
  const JobDocument given = parse_job_document(json::parse(R"({"checks": {"force_box": [1, 2, 3]}})"));
  EXPECT_EQ(required_forces(given).half_widths, Vec3(1, 2, 3));
}

// With no extra force (force_box [0, 0, 0]) the hover at (x, 2, 1.5) is feasible exactly for
// 0 ≤ x ≤ 4 (beyond x = 4 the cables to x = 0 would have to push): the first sample refused is the
// first one past x = 4, and the cables named are those two, at T_min.
TEST(WorkspaceCheck, ALineOutOfTheFrameIsRefusedAtItsFirstOutsideSample) {
  json doc = line_out(4.6);
  doc["checks"] = {{"force_box", {0, 0, 0}}};
  const JobDocument job = parse_job_document(doc);
  try {
    run_checks(job);
    FAIL() << "accepted";
  } catch (const JobError& e) {
    EXPECT_EQ(e.path(), "trajectory");
    const std::string m = e.what();
    EXPECT_NE(m.find("cables 1 and 2 are at T_min = 0 N"), std::string::npos) << m;
    EXPECT_NE(m.find("t = "), std::string::npos) << m;
    EXPECT_NE(m.find("\"warn\""), std::string::npos) << m;
  }
  const WorkspaceReport r = check_trajectory(job);
  ASSERT_TRUE(r.first_violation);
  const double Ts = job.model.simulation.control_period;
  const double t = r.first_violation->t;
  EXPECT_GT(job.model.trajectory.at(t).position.x(), 4.0);
  EXPECT_LE(job.model.trajectory.at(t - Ts).position.x(), 4.0);
  EXPECT_EQ(r.first_violation->position, job.model.trajectory.at(t).position);
  EXPECT_EQ(r.first_violation->margin.at_min, 0b0011u);
  EXPECT_EQ(r.first_violation->margin.at_max, 0u);
}

// "warn" runs the job and reports the violation in the result; "off" skips the check; a frame
// without cables has nothing to check.
TEST(WorkspaceCheck, WarnRunsAndSaysSoOffSkips) {
  json doc = line_out(4.6);
  doc["checks"] = {{"workspace", "warn"}};
  doc["simulation"] = {{"duration", 0.5}};  // the line is still inside at 0.5 s…
  EXPECT_EQ(run_checks(parse_job_document(doc))["workspace"]["status"], "passed");
  doc["simulation"] = {{"duration", 5}};  // …and outside by 5 s
  const json out = simulate_json(parse_job_document(doc));
  const json& w = out["checks"]["workspace"];
  EXPECT_EQ(w["status"], "failed");
  EXPECT_LT(w["min_margin"].get<double>(), 0.0);
  EXPECT_EQ(w["violation"]["cables_at_min"], json::array({1, 2}));
  EXPECT_EQ(w["message"].get<std::string>().rfind("trajectory: expected", 0), 0u);
  EXPECT_EQ(out["scenarios"].size(), 1u) << "the simulation ran";
  doc["checks"] = {{"workspace", "off"}};
  EXPECT_EQ(simulate_json(parse_job_document(doc))["checks"]["workspace"], json({{"status", "off"}}));
  doc["plant"] = {{"actuation", "ideal"}};
  doc.erase("checks");
  EXPECT_EQ(run_checks(parse_job_document(doc))["workspace"]["status"], "not_applicable");
}

// optimize refuses before its first evaluation; under "warn" its result carries the check.
TEST(WorkspaceCheck, OptimizeChecksBeforeItsBudget) {
  json doc = line_out(4.6);
  doc["optimizer"] = {{"population", 5}, {"iterations", 2}, {"threads", 1}};
  EXPECT_THROW(run_optimize(parse_job_document(doc), {}), JobError);
  doc["checks"] = {{"workspace", "warn"}};
  const json out = run_optimize(parse_job_document(doc), {});
  EXPECT_EQ(out["checks"]["workspace"]["status"], "failed");
  EXPECT_EQ(out["evaluations"], 10);
}

}  // namespace
}  // namespace cdpr
