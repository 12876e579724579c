#pragma once
// Frame presets (issue 14): "plant": {"preset": NAME} starts the plant from a documented frame, and
// a document without "trajectory" then follows the preset's default circle, which lies inside that
// frame's wrench-feasible workspace (tests/job/presets_test.cpp). Listed by `cdpr-tune presets`
// and GET /v1/presets. The platform presets (model.md §9: cogiro, ipanema-2, ipanema-3, from
// plant/platform_presets.hpp) add a rigid platform and a reference orientation turning by a little.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "rollout/trajectory.hpp"

namespace cdpr {

struct FramePreset {
  std::string name;
  std::string description;
  Frame frame;                  // anchors, mass, tension limits (gravity, actuation, motor: Frame's defaults)
  CircleTrajectory trajectory;  // the default reference, inside the workspace
  std::optional<Platform> platform;  // §9: b_i relative to the CoM, Î_b about it; none: a point mass
  OrientationReference rotation;     // §9: a platform's default R_d(t)
};

/// Every preset, in the order `cdpr-tune presets` lists them; the first is the paper's frame.
const std::vector<FramePreset>& frame_presets();

/// The preset of that name, or nullptr.
const FramePreset* find_preset(std::string_view name);

/// "one of \"paper-4\", …": what a document's plant.preset may be.
std::string preset_names();

/// {"name", "description", "plant": {…}, "trajectory": {…}}: the fields the preset stands for, in
/// the job document's own words (a document with these fields in place of the preset runs the same);
/// a platform's plant.platform in §9's form (attachments relative to the CoM, inertia about it).
nlohmann::json preset_json(const FramePreset& preset);

}  // namespace cdpr
