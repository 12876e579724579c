#include "rollout/trajectory.hpp"

#include <cmath>

namespace cdpr {
namespace {

Reference circle_at(const CircleTrajectory& c, double t) {
  const double angle = c.angular_rate * t + c.phase;
  const double co = std::cos(angle), si = std::sin(angle);
  const double w = c.angular_rate;
  Reference r;
  r.position = c.center + c.radius * Vec3(co, si, 0.0);
  r.velocity = c.radius * w * Vec3(-si, co, 0.0);
  r.acceleration = -c.radius * w * w * Vec3(co, si, 0.0);
  return r;
}

Reference path_at(const MinimumJerkPath& p, double t) {
  Reference r;
  const std::size_t last = p.points.size() - 1;
  if (t >= p.times[last]) {
    r.position = p.points[last];
    return r;
  }
  std::size_t i = 0;
  while (i + 1 < last && t >= p.times[i + 1]) ++i;
  const double span = p.times[i + 1] - p.times[i];
  const double tau = std::max(0.0, (t - p.times[i]) / span);
  const double t2 = tau * tau, t3 = t2 * tau;
  const double s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
  const double ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2);   // ds/dτ
  const double dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2);  // d²s/dτ²
  const Vec3 delta = p.points[i + 1] - p.points[i];
  r.position = p.points[i] + s * delta;
  r.velocity = (ds / span) * delta;
  r.acceleration = (dds / (span * span)) * delta;
  return r;
}

}  // namespace

Reference Trajectory::at(double t) const {
  if (const auto* c = std::get_if<CircleTrajectory>(&shape)) return circle_at(*c, t);
  return path_at(std::get<MinimumJerkPath>(shape), t);
}

void OrientationReference::at(double t, Mat3& R, Vec3& omega, Vec3& omega_dot) const {
  const Mat3 R0 = rotation_matrix(orientation / orientation.norm());
  const Vec3 a = axis / axis.norm();
  const double phase = 2.0 * M_PI * frequency * t, rate = 2.0 * M_PI * frequency;
  R = rotation_exp(a * (amplitude * std::sin(phase))) * R0;
  omega = a * (amplitude * rate * std::cos(phase));
  omega_dot = a * (-amplitude * rate * rate * std::sin(phase));
}

}  // namespace cdpr
