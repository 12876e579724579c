// Frame presets (job/presets.hpp): what plant.preset stands for, and that each default trajectory
// lies in its frame's workspace.
#include "job/presets.hpp"

#include <gtest/gtest.h>

#include "job/job_document.hpp"
#include "job/report.hpp"
#include "job/workspace_check.hpp"

namespace cdpr {
namespace {

using nlohmann::json;

TEST(Presets, EachStandsForItsFieldsAndItsTrajectoryIsInsideTheWorkspace) {
  ASSERT_GE(frame_presets().size(), 3u);
  EXPECT_EQ(frame_presets()[0].name, "paper-4");
  for (const FramePreset& p : frame_presets()) {
    SCOPED_TRACE(p.name);
    const JobDocument by_name = parse_job_document({{"plant", {{"preset", p.name}}}, {"simulation", {{"duration", 1.0}}}});
    EXPECT_EQ(by_name.model.frame.anchors, p.frame.anchors);
    EXPECT_EQ(by_name.model.frame.mass, p.frame.mass);
    EXPECT_EQ(by_name.model.frame.tension_min, p.frame.tension_min);
    EXPECT_EQ(by_name.model.frame.tension_max, p.frame.tension_max);
    EXPECT_EQ(by_name.model.initial_state.position, Vec3(p.trajectory.center + Vec3(p.trajectory.radius, 0, 0)));
    // The listed fields, written out in a document, run the same bits.
    const json listed = preset_json(p);
    const JobDocument by_fields =
        parse_job_document({{"plant", listed["plant"]}, {"trajectory", listed["trajectory"]}, {"simulation", {{"duration", 1.0}}}});
    EXPECT_EQ(simulate_json(by_name).dump(), simulate_json(by_fields).dump());
    // A whole lap of the default circle is inside the wrench-feasible workspace, with room to spare.
    const json check = run_checks(parse_job_document({{"plant", {{"preset", p.name}}}}))["workspace"];
    EXPECT_EQ(check["status"], "passed");
    EXPECT_GT(check["min_margin"].get<double>(), 1.0);
  }
  EXPECT_EQ(parse_job_document({{"plant", {{"preset", "paper-4"}}}}).model.frame.anchors, Frame{}.anchors);
}

TEST(Presets, DocumentFieldsOverrideThePreset) {
  const JobDocument job = parse_job_document(json::parse(
      R"({"plant": {"preset": "cube-8", "mass": 3.0}, "trajectory": {"radius": 0.3}})"));
  EXPECT_EQ(job.model.frame.cables(), 8);
  EXPECT_EQ(job.model.frame.mass, 3.0);
  EXPECT_EQ(job.model.frame.tension_min, find_preset("cube-8")->frame.tension_min);
  const auto& c = std::get<CircleTrajectory>(job.model.trajectory.shape);
  EXPECT_EQ(c.center, find_preset("cube-8")->trajectory.center) << "the preset's circle, a smaller radius";
  EXPECT_EQ(c.radius, 0.3);
  try {
    parse_job_document(json::parse(R"({"plant": {"preset": "cube-9"}})"));
    FAIL();
  } catch (const JobError& e) {
    EXPECT_EQ(e.path(), "plant.preset");
    EXPECT_NE(std::string(e.what()).find("\"rectangle-6\""), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_job_document(json::parse(R"({"plant": {"preset": 4}})")), JobError);
}

}  // namespace
}  // namespace cdpr
