#pragma once
// model.md §9's rigid-platform robots as their sources publish them (issue 25), with §9's b_i relative
// to the CoM. A job document names them as plant.preset (job/presets.cpp adds each one's default
// reference); the plant and rollout/platform_rollout are checked on them against MuJoCo and an LP
// (tests/plant/platform_test.cpp).
#include <string>
#include <vector>

#include "plant/platform.hpp"

namespace cdpr {

struct PlatformPreset {
  std::string name;
  std::string source;  // where the numbers come from
  Frame frame;         // anchors A_i, mass m̂, tension limits
  Platform platform;   // b_i (relative to the CoM), Î_b (about the CoM)
  Vec3 start;          // a CoM position where the identity orientation hovers with taut cables
};

/// cogiro, ipanema-2, ipanema-3.
const std::vector<PlatformPreset>& platform_presets();

}  // namespace cdpr
