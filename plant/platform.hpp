#pragma once
// model.md §9: a rigid platform on N ≥ 6 cables. The body frame sits at the platform's centre of mass
// (CoM); the pose is the CoM position P and a unit quaternion q = (q_w, q_x, q_y, q_z) (body → world);
// Ṗ and ω are in the world frame. Cable i runs from the world attachment B_i = P + R b_i to its
// anchor A_i; tension T_i pulls along u_i = (A_i − B_i)/‖A_i − B_i‖ and gives the moment
// T_i (R b_i) × u_i about the CoM. Newton–Euler with held tensions, the wrench recomputed at every RK4
// stage, the quaternion renormalised after each (sub)step (§9, Integration [decision]).
//
// Model data (Platform) is immutable; PlatformState is the rollout's. Nothing here allocates.
#include <Eigen/Core>
#include <cmath>
#include <optional>
#include <vector>

#include "plant/frame.hpp"

namespace cdpr {

using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Vector4d;  // (w, x, y, z)
using Vec6 = Eigen::Matrix<double, 6, 1>;
/// W(P, R), 6 × N: column i = [u_i ; (R b_i) × u_i] (§9, Cables).
using WrenchMatrix = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxCables>;

/// The rigid body of §9: attachments b_i relative to the CoM (body frame) and the inertia about the
/// CoM in the body frame, Î_b. Mass and anchors are the Frame's.
struct Platform {
  std::vector<Vec3> attachments;  // b_i [m], one per anchor
  Mat3 inertia = Mat3::Identity();  // Î_b [kg·m²], symmetric positive definite

  /// ℓ = max_i ‖b_i‖: the attachments' radius, which weighs moments against forces (§9).
  double radius() const;

  /// The first broken rule for a frame of `cables` anchors: one attachment per anchor, finite
  /// coordinates, Î_b symmetric positive definite (fields "attachments", "inertia").
  std::optional<FieldError> validate(int cables) const;
};

/// §9: the inertia tensor from [Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (the document's form).
Mat3 inertia_tensor(const std::vector<double>& entries);

/// The pose and twist of §9's 13-vector [P, q, Ṗ, ω].
struct PlatformState {
  Vec3 position = Vec3::Zero();         // P [m], the CoM
  Quat orientation = Quat(1, 0, 0, 0);  // q, unit
  Vec3 velocity = Vec3::Zero();         // Ṗ [m/s]
  Vec3 angular_velocity = Vec3::Zero(); // ω [rad/s], world frame
};

/// The small products of §9 with every sum left to right, as the batched kernel's lanes compute them
/// (rollout/platform_rollout.cpp), so that the one-lane plant and the kernel give the same bits.
inline Vec3 rotate(const Mat3& R, const Vec3& v) {  // R v
  return Vec3((R(0, 0) * v(0) + R(0, 1) * v(1)) + R(0, 2) * v(2), (R(1, 0) * v(0) + R(1, 1) * v(1)) + R(1, 2) * v(2),
              (R(2, 0) * v(0) + R(2, 1) * v(1)) + R(2, 2) * v(2));
}
inline Vec3 rotate_back(const Mat3& R, const Vec3& v) {  // Rᵀ v
  return Vec3((R(0, 0) * v(0) + R(1, 0) * v(1)) + R(2, 0) * v(2), (R(0, 1) * v(0) + R(1, 1) * v(1)) + R(2, 1) * v(2),
              (R(0, 2) * v(0) + R(1, 2) * v(1)) + R(2, 2) * v(2));
}
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return Vec3(a(1) * b(2) - a(2) * b(1), a(2) * b(0) - a(0) * b(2), a(0) * b(1) - a(1) * b(0));
}
inline double dot3(const Vec3& a, const Vec3& b) { return (a(0) * b(0) + a(1) * b(1)) + a(2) * b(2); }
inline double norm3(const Vec3& a) { return std::sqrt(dot3(a, a)); }
inline double norm4(const Quat& q) { return std::sqrt(((q(0) * q(0) + q(1) * q(1)) + q(2) * q(2)) + q(3) * q(3)); }

/// R(q) for a unit quaternion q = (w, x, y, z).
Mat3 rotation_matrix(const Quat& q);
/// The rotation vector of R (Log, ‖·‖ ≤ π) and its inverse, Exp (Rodrigues).
Vec3 rotation_log(const Mat3& R);
Mat3 rotation_exp(const Vec3& r);
/// The unit quaternion of R (Shepperd's method), with w ≥ 0.
Quat quaternion_of(const Mat3& R);
/// §9's orientation error Log(R_d Rᵀ) from the unit quaternions of R_d and R: the error quaternion
/// q_e = q_d ⊗ q̄ (taken with w ≥ 0), θ = 2 atan2(‖v‖, w), Log = θ v/‖v‖ (2v/w as v → 0). Equal to
/// rotation_log(R_d Rᵀ) up to rounding, without the matrix product and Shepperd's method.
Vec3 orientation_error(const Quat& qd, const Quat& q);
/// a ⊗ b (Hamilton), each sum left to right: R(a ⊗ b) = R(a) R(b).
inline Quat quaternion_product(const Quat& a, const Quat& b) {
  return Quat(((a(0) * b(0) - a(1) * b(1)) - a(2) * b(2)) - a(3) * b(3),
              ((a(0) * b(1) + a(1) * b(0)) + a(2) * b(3)) - a(3) * b(2),
              ((a(0) * b(2) - a(1) * b(3)) + a(2) * b(0)) + a(3) * b(1),
              ((a(0) * b(3) + a(1) * b(2)) - a(2) * b(1)) + a(3) * b(0));
}
/// The unit quaternion of Exp(r): (cos(θ/2), sin(θ/2) r/θ), θ = ‖r‖ ((1, r/2) as θ → 0).
Quat quaternion_exp(const Vec3& r);

/// W(P, R) of `frame`'s anchors and `platform`'s attachments (§9, Cables).
void wrench_matrix(const Frame& frame, const Platform& platform, const Vec3& P, const Mat3& R, WrenchMatrix& W);

/// The true body's parameters for one rollout: m = mass_scale·m̂, I_b = mass_scale·Î_b (§9, Body).
struct RigidBody {
  double mass;
  Mat3 inertia;  // I_b, body frame
  double gravity;
};

/// What acts besides the cables during one RK4 step of length h from t0: the disturbance force D and
/// moment D_n at t0, t0 + h/2 and t0 + h (zero: none).
struct StepLoads {
  Vec3 force[3] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  Vec3 moment[3] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
};

/// One classical RK4 step of length h of §9's Newton–Euler equations with the tensions T[0..N) held
/// and the wrench recomputed at each stage's pose (stage R from the stage quaternion normalised, q̇ from
/// it as it is), then q ← q/‖q‖.
void platform_rk4_step(const Frame& frame, const Platform& platform, const RigidBody& body, const double* T,
                       const StepLoads& loads, double h, PlatformState& x);
/// The same with the wrench [f ; n] held over the step (ideal actuation, §9: "the wrench command itself").
void platform_rk4_step(const RigidBody& body, const Vec6& wrench, const StepLoads& loads, double h, PlatformState& x);

}  // namespace cdpr
