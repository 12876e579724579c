#include "plant/platform.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace cdpr {

double Platform::radius() const {
  double l = 0.0;
  for (const Vec3& b : attachments) l = std::max(l, b.norm());
  return l;
}

std::optional<FieldError> Platform::validate(int cables) const {
  if (static_cast<int>(attachments.size()) != cables)
    return FieldError{"attachments", "one attachment per anchor (" + std::to_string(cables) + ")",
                      {static_cast<double>(attachments.size())}, {}};
  for (std::size_t i = 0; i < attachments.size(); ++i)
    if (!attachments[i].allFinite())
      return FieldError{"attachments[" + std::to_string(i) + "]", "finite coordinates [m]",
                        {attachments[i].x(), attachments[i].y(), attachments[i].z()}, {}};
  const std::vector<double> entries = {inertia(0, 0), inertia(1, 1), inertia(2, 2),
                                       inertia(0, 1), inertia(0, 2), inertia(1, 2)};
  const bool symmetric = inertia(0, 1) == inertia(1, 0) && inertia(0, 2) == inertia(2, 0) && inertia(1, 2) == inertia(2, 1);
  const Eigen::LLT<Mat3> llt(inertia);
  if (!inertia.allFinite() || !symmetric || llt.info() != Eigen::Success)
    return FieldError{"inertia", "a symmetric positive definite tensor [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (kg·m²)",
                      entries, {}};
  return std::nullopt;
}

Mat3 inertia_tensor(const std::vector<double>& e) {
  Mat3 I = Mat3::Zero();
  I(0, 0) = e.at(0), I(1, 1) = e.at(1), I(2, 2) = e.at(2);
  if (e.size() == 6) {
    I(0, 1) = I(1, 0) = e[3];
    I(0, 2) = I(2, 0) = e[4];
    I(1, 2) = I(2, 1) = e[5];
  }
  return I;
}

Mat3 rotation_matrix(const Quat& q) {
  const double w = q(0), x = q(1), y = q(2), z = q(3);
  Mat3 R;
  R << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),  //
      2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),    //
      2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y);
  return R;
}

Quat quaternion_of(const Mat3& R) {
  const Eigen::Quaterniond e(R);  // Shepperd's method (Eigen)
  Quat q(e.w(), e.x(), e.y(), e.z());
  return q(0) < 0 ? Quat(-q) : q;
}

Vec3 rotation_log(const Mat3& R) {
  // From the quaternion (w ≥ 0): θ = 2 atan2(‖v‖, w) ∈ [0, π], r = θ v/‖v‖; θ/‖v‖ → 2/w as v → 0.
  const Quat q = quaternion_of(R);
  const Vec3 v = q.tail<3>();
  const double s = v.norm();
  if (s < 1e-12) return (2.0 / q(0)) * v;
  return (2.0 * std::atan2(s, q(0)) / s) * v;
}

Vec3 orientation_error(const Quat& qd, const Quat& q) {
  const double aw = qd(0), ax = qd(1), ay = qd(2), az = qd(3), w = q(0), x = q(1), y = q(2), z = q(3);
  double ew = ((aw * w + ax * x) + ay * y) + az * z;  // q_d ⊗ (w, −x, −y, −z)
  Vec3 v((-(aw * x) + w * ax) - (ay * z - az * y), (-(aw * y) + w * ay) - (az * x - ax * z),
         (-(aw * z) + w * az) - (ax * y - ay * x));
  if (ew < 0) ew = -ew, v = -v;
  const double s = norm3(v);
  if (s < 1e-12) return (2.0 / ew) * v;
  return (2.0 * std::atan2(s, ew) / s) * v;
}

Quat quaternion_exp(const Vec3& r) {
  const double theta = norm3(r);
  if (theta < 1e-12) return Quat(1.0, 0.5 * r(0), 0.5 * r(1), 0.5 * r(2));
  const double s = std::sin(0.5 * theta) / theta;
  return Quat(std::cos(0.5 * theta), s * r(0), s * r(1), s * r(2));
}

Mat3 rotation_exp(const Vec3& r) {
  const double theta = r.norm();
  if (theta < 1e-12) {
    Mat3 K;
    K << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
    return Mat3::Identity() + K;
  }
  return Eigen::AngleAxisd(theta, r / theta).toRotationMatrix();
}

void wrench_matrix(const Frame& frame, const Platform& platform, const Vec3& P, const Mat3& R, WrenchMatrix& W) {
  const int n = frame.cables();
  W.resize(6, n);
  for (int i = 0; i < n; ++i) {
    const Vec3 r = rotate(R, platform.attachments[static_cast<std::size_t>(i)]);  // R b_i
    const Vec3 c = frame.anchors[static_cast<std::size_t>(i)] - (P + r);          // c_i = A_i − B_i
    const Vec3 u = c * (1.0 / norm3(c));  // (the batched kernel's order: one division)
    W.col(i).head<3>() = u;
    W.col(i).tail<3>() = cross(r, u);
  }
}

namespace {

struct Rates {
  Vec3 dP;
  Quat dq;
  Vec3 dV, dw;
};

// §9's right-hand side at one RK4 stage: the stage's R from its quaternion normalised, the wrench
// W(P, R) T of the held tensions (or the `held` wrench itself: ideal actuation), Newton–Euler in the world frame, q̇ = ½ (0, ω) ⊗ q as q is. With
// I_w = R I_b Rᵀ: I_w ω = R (I_b (Rᵀ ω)) and I_w⁻¹ x = R (I_b⁻¹ (Rᵀ x)), I_b⁻¹ once per step.
Rates rates(const Frame& frame, const Platform& platform, const RigidBody& body, const Mat3& inverse_inertia,
            const double* T, const Vec6* held, const Vec3& D, const Vec3& Dn, const PlatformState& x) {
  const Mat3 R = rotation_matrix(x.orientation / norm4(x.orientation));
  Vec6 w = Vec6::Zero();
  if (held) {
    w = *held;
  } else {
    WrenchMatrix W;
    wrench_matrix(frame, platform, x.position, R, W);
    for (int i = 0; i < W.cols(); ++i) w += W.col(i) * T[i];  // summed over the cables in index order
  }
  const Vec3 f = w.head<3>(), n = w.tail<3>(), om = x.angular_velocity;
  const Vec3 momentum = rotate(R, rotate(body.inertia, rotate_back(R, om)));  // I_w ω
  Rates k;
  k.dP = x.velocity;
  k.dV = (f + D) / body.mass - Vec3(0, 0, body.gravity);
  k.dw = rotate(R, rotate(inverse_inertia, rotate_back(R, (n + Dn) - cross(om, momentum))));
  const Vec3 v = x.orientation.tail<3>();
  const double qw = x.orientation(0);
  k.dq(0) = -0.5 * dot3(om, v);
  k.dq.tail<3>() = 0.5 * (qw * om + cross(om, v));
  return k;
}

PlatformState advanced(const PlatformState& x, const Rates& k, double dt) {
  PlatformState y;
  y.position = x.position + dt * k.dP;
  y.orientation = x.orientation + dt * k.dq;
  y.velocity = x.velocity + dt * k.dV;
  y.angular_velocity = x.angular_velocity + dt * k.dw;
  return y;
}

void rk4_step(const Frame& frame, const Platform& platform, const RigidBody& body, const double* T, const Vec6* held,
              const StepLoads& loads, double h, PlatformState& x) {
  const Mat3 Ii = body.inertia.inverse();
  const Rates k1 = rates(frame, platform, body, Ii, T, held, loads.force[0], loads.moment[0], x);
  const Rates k2 = rates(frame, platform, body, Ii, T, held, loads.force[1], loads.moment[1], advanced(x, k1, 0.5 * h));
  const Rates k3 = rates(frame, platform, body, Ii, T, held, loads.force[1], loads.moment[1], advanced(x, k2, 0.5 * h));
  const Rates k4 = rates(frame, platform, body, Ii, T, held, loads.force[2], loads.moment[2], advanced(x, k3, h));
  const double s = h / 6.0;
  x.position += s * (((k1.dP + 2.0 * k2.dP) + 2.0 * k3.dP) + k4.dP);
  x.orientation += s * (((k1.dq + 2.0 * k2.dq) + 2.0 * k3.dq) + k4.dq);
  x.velocity += s * (((k1.dV + 2.0 * k2.dV) + 2.0 * k3.dV) + k4.dV);
  x.angular_velocity += s * (((k1.dw + 2.0 * k2.dw) + 2.0 * k3.dw) + k4.dw);
  x.orientation /= norm4(x.orientation);  // §9: q ← q/‖q‖ after each (sub)step
}

}  // namespace

void platform_rk4_step(const Frame& frame, const Platform& platform, const RigidBody& body, const double* T,
                       const StepLoads& loads, double h, PlatformState& x) {
  rk4_step(frame, platform, body, T, nullptr, loads, h, x);
}

void platform_rk4_step(const RigidBody& body, const Vec6& wrench, const StepLoads& loads, double h, PlatformState& x) {
  rk4_step(Frame{}, Platform{}, body, nullptr, &wrench, loads, h, x);
}

}  // namespace cdpr
