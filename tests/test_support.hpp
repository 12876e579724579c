#pragma once
// Shared helpers for the tests: seeded random frames and poses, and W at a pose.
#include <random>
#include <vector>

#include "plant/frame.hpp"

namespace cdpr::test {

/// N anchors around a 4 × 4 m footprint at heights 2.5–3.5 m, in a seeded random order of angles.
inline Frame random_frame(int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> jitter(-0.3, 0.3), height(2.5, 3.5);
  Frame f;
  f.anchors.clear();
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * 3.14159265358979323846 * (i + 0.5 + 0.3 * jitter(rng)) / n;
    f.anchors.emplace_back(2.0 + 2.0 * std::cos(a) + jitter(rng), 2.0 + 2.0 * std::sin(a) + jitter(rng), height(rng));
  }
  return f;
}

/// A pose well inside the frame and below its anchors.
inline Vec3 random_pose(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> xy(1.2, 2.8), z(0.5, 2.0);
  return Vec3(xy(rng), xy(rng), z(rng));
}

/// W (3 × N) of `frame` at P, as cable_geometry computes it.
inline StructureMatrix structure_at(const Frame& frame, const Vec3& p) {
  CableGeometry g;
  cable_geometry(frame, p, g);
  return g.structure;
}

}  // namespace cdpr::test
