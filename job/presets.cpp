#include "job/presets.hpp"

#include "job/json_reader.hpp"
#include "plant/platform_presets.hpp"

namespace cdpr {

using nlohmann::json;

namespace {

FramePreset make(std::string name, std::string description, std::vector<Vec3> anchors, double mass, double t_min,
                 double t_max, Vec3 center, double radius) {
  FramePreset p{std::move(name), std::move(description), Frame{}, CircleTrajectory{}, std::nullopt, OrientationReference{}};
  p.frame.anchors = std::move(anchors);
  p.frame.mass = mass;
  p.frame.tension_min = t_min;
  p.frame.tension_max = t_max;
  p.trajectory.center = center;
  p.trajectory.radius = radius;  // angular_rate, phase: the paper's (one lap in 20 s)
  return p;
}


// §9's presets: a 0.2 m circle at the paper's rate starting at the preset's hover pose, turning by
// 0.05 rad about a tilted axis at 0.1 Hz (inside each workspace: tests/job/presets_test.cpp).
FramePreset platform_preset(const PlatformPreset& p) {
  FramePreset f = make(p.name, p.source, p.frame.anchors, p.frame.mass, p.frame.tension_min, p.frame.tension_max,
                       p.start - Vec3(0.2, 0, 0), 0.2);
  f.platform = p.platform;
  f.rotation.axis = Vec3(0.3, -0.2, 1.0).normalized();
  f.rotation.amplitude = 0.05;
  f.rotation.frequency = 0.1;
  return f;
}

}  // namespace

const std::vector<FramePreset>& frame_presets() {
  static const std::vector<FramePreset> presets = [] {
    std::vector<FramePreset> p;
    p.push_back(make("paper-4", "the paper's frame: 4 cables from the corners of a 4 x 4 m square at 3 m, 5 kg (Table 2)",
                     Frame{}.anchors, 5.0, 0.0, 10000.0, CircleTrajectory{}.center, CircleTrajectory{}.radius));
    p.push_back(make("rectangle-6",
                     "6 cables from a 6 x 4 m rectangle at 3 m (corners and the long sides' midpoints), suspended and "
                     "redundant, 5 kg, taut cables T >= 5 N",
                     {{0, 0, 3}, {3, 0, 3}, {6, 0, 3}, {6, 4, 3}, {3, 4, 3}, {0, 4, 3}}, 5.0, 5.0, 2000.0,
                     Vec3(3.0, 2.0, 1.5), 1.0));
    p.push_back(make("cube-8",
                     "8 cables, fully constrained: a 3 m cube with anchors at its top and bottom corners, 2 kg, "
                     "T >= 10 N",
                     {{0, 0, 3}, {3, 0, 3}, {3, 3, 3}, {0, 3, 3}, {0, 0, 0}, {3, 0, 0}, {3, 3, 0}, {0, 3, 0}}, 2.0, 10.0,
                     2000.0, Vec3(1.5, 1.5, 1.5), 0.5));
    for (const PlatformPreset& q : platform_presets()) p.push_back(platform_preset(q));
    return p;
  }();
  return presets;
}

const FramePreset* find_preset(std::string_view name) {
  for (const FramePreset& p : frame_presets())
    if (p.name == name) return &p;
  return nullptr;
}

std::string preset_names() {
  std::string s;
  for (const FramePreset& p : frame_presets()) s += (s.empty() ? "one of \"" : ", \"") + p.name + "\"";
  return s;
}

json preset_json(const FramePreset& p) {
  json anchors = json::array();
  for (const Vec3& a : p.frame.anchors) anchors.push_back(vec3_json(a));
  const CircleTrajectory& c = p.trajectory;
  json out = {{"name", p.name},
              {"description", p.description},
              {"plant", {{"anchors", anchors}, {"mass", p.frame.mass}, {"tension_limits", {p.frame.tension_min, p.frame.tension_max}}}},
              {"trajectory", {{"type", "circle"}, {"center", vec3_json(c.center)}, {"radius", c.radius},
                              {"angular_rate", c.angular_rate}, {"phase", c.phase}}}};
  if (p.platform) {
    json attachments = json::array();
    for (const Vec3& b : p.platform->attachments) attachments.push_back(vec3_json(b));
    const Mat3& I = p.platform->inertia;
    out["plant"]["platform"] = {{"attachments", attachments},
                                {"inertia", {I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)}}};
    const OrientationReference& r = p.rotation;
    out["trajectory"]["orientation"] = {r.orientation(0), r.orientation(1), r.orientation(2), r.orientation(3)};
    out["trajectory"]["rotation"] = {{"axis", vec3_json(r.axis)}, {"amplitude", r.amplitude}, {"frequency", r.frequency}};
  }
  return out;
}

}  // namespace cdpr
