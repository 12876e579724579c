#include "plant/platform_presets.hpp"

namespace cdpr {
namespace {

// b_i relative to the CoM: the sources give them in the platform frame, whose origin is not the CoM.
PlatformPreset make(std::string name, std::string source, std::vector<Vec3> anchors, std::vector<Vec3> attachments,
                    const Vec3& com, double mass, Mat3 inertia, double t_min, double t_max, Vec3 start) {
  PlatformPreset p{std::move(name), std::move(source), Frame{}, Platform{}, start};
  p.frame.anchors = std::move(anchors);
  p.frame.mass = mass;
  p.frame.tension_min = t_min;
  p.frame.tension_max = t_max;
  for (const Vec3& b : attachments) p.platform.attachments.push_back(b - com);
  p.platform.inertia = inertia;
  return p;
}

// ipanema-2's (x, y) signs, cable by cable, for anchors and attachments alike (model.md §9).
constexpr double kSigns[4][2] = {{-1, 1}, {1, 1}, {1, -1}, {-1, -1}};

}  // namespace

const std::vector<PlatformPreset>& platform_presets() {
  static const std::vector<PlatformPreset> presets = [] {
    std::vector<PlatformPreset> p;
    p.push_back(make(
        "cogiro",
        "CoGiRo (LIRMM/Tecnalia), suspended, 8 cables, 91.058 kg: CASPR's model files "
        "(data/model_config/models/SCDM/spatial_manipulators/CoGiRo), T in [100, 5000] N",
        {{-7.1775, -5.4361, 5.3911}, {-7.4594, -5.1504, 5.3999}, {-7.3911, 5.1940, 5.3976}, {-7.1026, 5.4753, 5.4094},
         {7.2398, 5.3759, 5.4093}, {7.5208, 5.0851, 5.4200}, {7.4461, -5.2539, 5.3874}, {7.1608, -5.5342, 5.3973}},
        {{0.5032, -0.4928, 0}, {-0.5097, 0.3508, 0.9976}, {-0.5032, -0.2700, 0}, {0.4960, 0.3561, 0.9996},
         {-0.5032, 0.4928, 0}, {0.4998, -0.3404, 0.9991}, {0.5021, 0.2750, -0.0007}, {-0.5045, -0.3463, 0.9976}},
        Vec3(-0.034, -0.013, 0.264), 91.058,
        inertia_tensor({36.598, 35.982, 25.439, -0.453, 3.012, -1.539}), 100.0, 5000.0, Vec3(0.0, 0.0, 2.5)));
    std::vector<Vec3> a2, b2;
    for (int level = 0; level < 2; ++level)
      for (const auto& s : kSigns) {
        a2.emplace_back(4.0 * s[0], 3.0 * s[1], level == 0 ? 5.0 : 1.0);
        b2.push_back(level == 0 ? Vec3(0.65 * s[0], 0.125 * s[1], 0.25) : Vec3(0.75 * s[0], 0.10 * s[1], 0.75));
      }
    p.push_back(make("ipanema-2",
                     "IPAnema 2 (Fraunhofer IPA), fully constrained, 8 cables, 10 kg: CASPR's model files "
                     "(…/spatial_manipulators/IPAnema2; inertia: CASPR's identity placeholder), T in [10, 200] N "
                     "(the floor is ours: CASPR gives none)",
                     a2, b2, Vec3(0, 0, 0.5), 10.0, Mat3::Identity(), 10.0, 200.0, Vec3(0.0, 0.0, 3.0)));
    p.push_back(make("ipanema-3",
                     "IPAnema 3 (Fraunhofer IPA), fully constrained, crossed, 8 cables, 30 kg: cdpyr's "
                     "robot/sample.py (inertia about the platform origin, taken as the CoM), T in [10, 3000] N "
                     "(ours: no limits are published)",
                     {{-8.544, 5.463, 3.202}, {8.184, 5.692, 3.236}, {8.224, -5.492, 3.25}, {-8.491, -5.322, 3.221},
                      {-8.192, 5.648, -0.589}, {7.208, 6.463, -0.548}, {7.869, -5.557, -0.527}, {-8.27, -5.545, -0.582}},
                     {{-0.07, 0.648, -0.26}, {0.06, 0.648, -0.262}, {0.06, -0.651, -0.262}, {-0.07, -0.651, -0.26},
                      {-0.085, 0.748, 0.261}, {0.095, 0.749, 0.26}, {0.095, -0.745, 0.26}, {-0.085, -0.746, 0.261}},
                     Vec3::Zero(), 30.0, inertia_tensor({5.226, 0.637, 4.724}), 10.0, 3000.0, Vec3(0.0, 0.0, 1.3)));
    return p;
  }();
  return presets;
}

}  // namespace cdpr
