// model.md §9: the rigid platform's plant, held to independent truths: the structure matrix against
// finite differences of the cable lengths (virtual work), the free body's conserved energy and angular
// momentum, the presets' hover (an LP, GLPK), and MuJoCo driven by the same held tensions.
#include <glpk.h>
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <Eigen/Dense>
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "plant/dynamics.hpp"
#include "plant/nearest_wrench.hpp"
#include "plant/platform.hpp"
#include "plant/platform_presets.hpp"
#include "plant/tension_distribution.hpp"
#include "plant/workspace.hpp"
#include "plant/wrench_newton.hpp"
#include "rollout/platform_rollout.hpp"
#include "platform_support.hpp"

namespace cdpr {
namespace {

PlatformState at(const Vec3& P, const Mat3& R) {
  PlatformState x;
  x.position = P;
  x.orientation = quaternion_of(R);
  return x;
}

double cable_length(const Frame& f, const Platform& p, int i, const Vec3& P, const Mat3& R) {
  return (f.anchors[static_cast<std::size_t>(i)] - (P + R * p.attachments[static_cast<std::size_t>(i)])).norm();
}

TEST(Platform, RotationHelpersInvertEachOther) {
  for (const Vec3& r : {Vec3(0.3, -0.2, 0.1), Vec3(0, 0, 3.0), Vec3(1e-14, 0, 0), Vec3(-2.0, 1.0, 0.5)}) {
    const Mat3 R = rotation_exp(r);
    EXPECT_NEAR((R * R.transpose() - Mat3::Identity()).norm(), 0, 1e-14);
    EXPECT_NEAR((rotation_log(R) - r).norm(), 0, 1e-12) << r.transpose();
    EXPECT_NEAR((rotation_matrix(quaternion_of(R)) - R).norm(), 0, 1e-14);
  }
  EXPECT_NEAR(rotation_log(rotation_exp(Vec3(0, M_PI - 1e-9, 0))).norm(), M_PI - 1e-9, 1e-8);
}

// The loop's orientation error from quaternions is Log(R_d Rᵀ) from matrices (Shepperd's method), on
// random pairs, near identity, near π, and with either sign of either quaternion.
TEST(Platform, OrientationErrorFromQuaternionsIsTheLogOfTheRelativeRotation) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<std::pair<Vec3, Vec3>> pairs = {{Vec3(0, 0, 0), Vec3(1e-13, 0, 0)}, {Vec3(0, M_PI - 1e-6, 0), Vec3(0, 0, 0)},
                                              {Vec3(0.3, -0.2, 0.1), Vec3(0.3, -0.2, 0.1)}};
  for (int k = 0; k < 200; ++k) pairs.push_back({Vec3(n(rng), n(rng), n(rng)), 0.3 * Vec3(n(rng), n(rng), n(rng))});
  for (const auto& [a, b] : pairs) {
    const Mat3 Rd = rotation_exp(a), R = rotation_exp(b);
    const Vec3 expected = rotation_log(Rd * R.transpose());
    for (double sd : {1.0, -1.0})
      for (double sq : {1.0, -1.0}) {
        const Vec3 got = orientation_error(Quat(sd * quaternion_of(Rd)), Quat(sq * quaternion_of(R)));
        EXPECT_NEAR((got - expected).norm(), 0.0, 1e-12 * (1.0 + expected.norm())) << a.transpose() << " / " << b.transpose();
      }
  }
}

// §9's measured orientation R̃ = Exp(n) R in quaternions: quaternion_exp(r) is the rotation matrix
// Exp(r) (Rodrigues, via Eigen's AngleAxis), the product's matrix is the matrices' product, and the
// error the loop sees between R̃ and R is n itself; a constant ω over Ts is recovered by differencing,
// Log(R_k R_{k−1}ᵀ)/Ts = ω (the "difference" estimate's exact case).
TEST(Platform, MeasuredOrientationIsExpOfTheNoiseTimesTheTrueOne) {
  std::mt19937_64 rng(10);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    const Vec3 r = (k % 2 ? 1e-3 : 1.0) * Vec3(n(rng), n(rng), n(rng)), b(n(rng), n(rng), n(rng));
    const Quat e = quaternion_exp(r), q = quaternion_of(rotation_exp(b));
    EXPECT_NEAR(norm4(e), 1.0, 1e-15);
    EXPECT_NEAR((rotation_matrix(e) - rotation_exp(r)).norm(), 0.0, 1e-14) << r.transpose();
    const Quat measured = quaternion_product(e, q);
    EXPECT_NEAR((rotation_matrix(measured) - rotation_exp(r) * rotation_exp(b)).norm(), 0.0, 1e-13);
    if (r.norm() < M_PI) {
      EXPECT_NEAR((orientation_error(measured, q) - r).norm(), 0.0, 1e-12 * (1 + r.norm()));
    }
    const Vec3 omega = 0.5 * Vec3(n(rng), n(rng), n(rng));
    const double Ts = 1e-3;
    const Quat next = quaternion_product(quaternion_exp(Ts * omega), q);
    EXPECT_NEAR((orientation_error(next, q) / Ts - omega).norm(), 0.0, 1e-9);
  }
  EXPECT_EQ(quaternion_exp(Vec3::Zero()), Quat(1, 0, 0, 0));
  const Quat q(0.5, 0.5, -0.5, 0.5);
  EXPECT_EQ(quaternion_product(Quat(1, 0, 0, 0), q), q) << "no noise, no change, to the bit";
}

// Virtual work: a tension T_i does −T_i dl_i, so column i of W is −∂l_i/∂(P, rotation) (§9: pulling
// along u_i shortens the cable). The rotation is a small world-frame rotation vector δ: R → Exp(δ) R.
TEST(Platform, StructureMatrixIsMinusTheGradientOfTheCableLengths) {
  for (const PlatformPreset& preset : platform_presets()) {
    const Mat3 R = rotation_exp(Vec3(0.1, -0.05, 0.2));
    const Vec3 P = preset.start + Vec3(0.1, -0.2, 0.05);
    WrenchMatrix W;
    wrench_matrix(preset.frame, preset.platform, P, R, W);
    const double h = 1e-6;
    for (int i = 0; i < preset.frame.cables(); ++i)
      for (int a = 0; a < 6; ++a) {
        Vec3 dP = Vec3::Zero(), dr = Vec3::Zero();
        (a < 3 ? dP : dr)(a % 3) = h;
        const double plus = cable_length(preset.frame, preset.platform, i, P + dP, rotation_exp(dr) * R);
        const double minus = cable_length(preset.frame, preset.platform, i, P - dP, rotation_exp(-dr) * R);
        EXPECT_NEAR(W(a, i), -(plus - minus) / (2 * h), 1e-8) << preset.name << " cable " << i << " row " << a;
      }
  }
}

// Without cables, gravity or loads the body is free: ½ m ‖Ṗ‖² + ½ ωᵀ I_w ω and the angular momentum
// I_w ω are conserved (a tumbling asymmetric body: ω × (I_w ω) ≠ 0), and RK4 keeps them to its order.
TEST(Platform, AFreeBodyConservesEnergyAndAngularMomentum) {
  const PlatformPreset& cogiro = platform_presets().front();
  Frame frame = cogiro.frame;
  const RigidBody body{cogiro.frame.mass, cogiro.platform.inertia, 0.0};
  PlatformState x = at(cogiro.start, Mat3::Identity());
  x.velocity = Vec3(0.1, 0.2, -0.1);
  x.angular_velocity = Vec3(0.7, -1.1, 0.4);
  auto energy_momentum = [&](const PlatformState& s) {
    const Mat3 R = rotation_matrix(s.orientation);
    const Mat3 Iw = R * body.inertia * R.transpose();
    const Vec3 L = Iw * s.angular_velocity;
    return std::pair{0.5 * body.mass * s.velocity.squaredNorm() + 0.5 * s.angular_velocity.dot(L), L};
  };
  const auto [E0, L0] = energy_momentum(x);
  const double T[8] = {};
  for (int k = 0; k < 5000; ++k) platform_rk4_step(frame, cogiro.platform, body, T, StepLoads{}, 1e-3, x);
  const auto [E1, L1] = energy_momentum(x);
  EXPECT_NEAR(E1 / E0, 1.0, 1e-9);
  EXPECT_NEAR((L1 - L0).norm() / L0.norm(), 0.0, 1e-9);
  EXPECT_NEAR((x.position - (cogiro.start + 5.0 * Vec3(0.1, 0.2, -0.1))).norm(), 0.0, 1e-10);  // 5 000 sums of ~1e-16
}

// Tensions in [lo, hi] with W T = w, by GLPK's simplex (minimum Σ T); false where none exists.
bool lp_tensions(const WrenchMatrix& W, const Vec6& w, double lo, double hi, Eigen::VectorXd& T) {
  const int n = static_cast<int>(W.cols());
  glp_prob* lp = glp_create_prob();
  glp_set_obj_dir(lp, GLP_MIN);
  glp_add_rows(lp, 6);
  for (int r = 0; r < 6; ++r) glp_set_row_bnds(lp, r + 1, GLP_FX, w(r), w(r));
  glp_add_cols(lp, n);
  std::vector<int> ia{0}, ja{0};
  std::vector<double> ar{0.0};
  for (int k = 0; k < n; ++k) {
    glp_set_col_bnds(lp, k + 1, GLP_DB, lo, hi);
    glp_set_obj_coef(lp, k + 1, 1.0);
    for (int r = 0; r < 6; ++r) ia.push_back(r + 1), ja.push_back(k + 1), ar.push_back(W(r, k));
  }
  glp_load_matrix(lp, static_cast<int>(ia.size()) - 1, ia.data(), ja.data(), ar.data());
  glp_term_out(GLP_OFF);
  glp_smcp parm;
  glp_init_smcp(&parm);
  const bool ok = glp_simplex(lp, &parm) == 0 && glp_get_status(lp) == GLP_OPT;
  T.resize(n);
  for (int k = 0; ok && k < n; ++k) T(k) = glp_get_col_prim(lp, k + 1);
  glp_delete_prob(lp);
  return ok;
}

Vec6 hover_wrench(const PlatformPreset& p) {
  Vec6 w = Vec6::Zero();
  w(2) = p.frame.mass * p.frame.gravity;  // the cables carry m g; no moment about the CoM
  return w;
}

// §9: a platform needs rank W = 6 and a feasible hover at the start pose.
TEST(Platform, EveryPresetHasRankSixAndHoversWithTautCablesAtItsStart) {
  for (const PlatformPreset& p : platform_presets()) {
    ASSERT_FALSE(p.platform.validate(p.frame.cables())) << p.name;
    ASSERT_FALSE(p.frame.validate()) << p.name;
    WrenchMatrix W;
    wrench_matrix(p.frame, p.platform, p.start, Mat3::Identity(), W);
    EXPECT_EQ(Eigen::FullPivLU<Eigen::MatrixXd>(W).rank(), 6) << p.name;
    Eigen::VectorXd T;
    ASSERT_TRUE(lp_tensions(W, hover_wrench(p), p.frame.tension_min, p.frame.tension_max, T)) << p.name;
    EXPECT_NEAR((W * T - hover_wrench(p)).norm(), 0.0, 1e-9 * p.frame.mass * p.frame.gravity) << p.name;
  }
}

TEST(Platform, ValidationNamesTheField) {
  Platform p = platform_presets().front().platform;
  EXPECT_EQ(p.validate(7)->field, "attachments");
  p.inertia(0, 1) = 100.0, p.inertia(1, 0) = 100.0;  // indefinite
  EXPECT_EQ(p.validate(8)->field, "inertia");
  p = platform_presets().front().platform;
  p.attachments[3].x() = std::nan("");
  EXPECT_EQ(p.validate(8)->field, "attachments[3]");
}

// ---- §9 tension distribution and workspace, on ≥ 1 000 poses per preset against GLPK.

struct PoseAndWrench {
  Vec3 P;
  Mat3 R;
  Vec6 tau;
};

// A pose within ±0.6, ±0.6, ±0.4 m of the preset's start, rotated up to ≈ 0.35 rad, and the hover
// wrench moved in a random scaled direction by up to 3 × the hover's capacity margin at the start (the
// radius of the largest scaled ball of feasible wrenches there): about half of them are infeasible.
PoseAndWrench draw(const PlatformPreset& p, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double l = p.platform.radius();
  WrenchMatrix W0;
  wrench_matrix(p.frame, p.platform, p.start, Mat3::Identity(), W0);
  WrenchBox hover;
  hover.center = hover_wrench(p);
  const double reach = 3.0 * wrench_capacity_margin(W0, p.frame.tension_min, p.frame.tension_max, l, hover).margin;
  PoseAndWrench x;
  x.P = p.start + Vec3(0.6 * u(rng), 0.6 * u(rng), 0.4 * u(rng));
  x.R = rotation_exp(Vec3(0.2 * u(rng), 0.2 * u(rng), 0.2 * u(rng)));
  Vec6 d;
  for (int a = 0; a < 6; ++a) d(a) = u(rng);
  d *= reach * 0.5 * (1.0 + u(rng)) / d.norm();
  d.tail<3>() *= l;  // S⁻¹
  x.tau = hover_wrench(p) + d;
  return x;
}

// Optimality certificates. Feasible: T in the box, W T = τ, and T = clamp(Wᵀy) for the y that fits
// the free cables (the QP's KKT conditions). Infeasible: the scaled residual r = S(W T − τ) has
// g = (S W)ᵀ r ≥ 0 on cables at T_min, ≤ 0 at T_max, 0 on the others (BVLS's).
TEST(PlatformTensions, MinimumNormOrNearestWrenchAgreeWithAnLpAndTheirOptimalityConditions) {
  std::mt19937_64 rng(19);
  for (const PlatformPreset& p : platform_presets()) {
    const double lo = p.frame.tension_min, hi = p.frame.tension_max, l = p.platform.radius();
    const double scale = p.frame.mass * p.frame.gravity;
    int feasible = 0, agree = 0;
    constexpr int kPoses = 1000;
    for (int k = 0; k < kPoses; ++k) {
      const PoseAndWrench x = draw(p, rng);
      WrenchMatrix W;
      wrench_matrix(p.frame, p.platform, x.P, x.R, W);
      WrenchDistribution d;
      wrench_distribution(W, x.tau, lo, hi, l, d);
      Eigen::VectorXd Tlp;
      const bool lp = lp_tensions(W, x.tau, lo, hi, Tlp);
      agree += lp == d.feasible;
      EXPECT_EQ(lp, d.feasible) << p.name << " pose " << k;
      const Eigen::VectorXd T = d.tensions;
      ASSERT_TRUE((T.array() >= lo).all() && (T.array() <= hi).all()) << p.name << " pose " << k;
      const double tol = 1e-7 * scale;
      if (d.feasible) {
        ++feasible;
        EXPECT_NEAR((W * T - x.tau).norm(), 0.0, 1e-8 * scale) << p.name << " pose " << k;
        std::vector<int> free;
        for (int i = 0; i < T.size(); ++i)
          if (T(i) > lo + 1e-9 * hi && T(i) < hi - 1e-9 * hi) free.push_back(i);
        Eigen::MatrixXd WF(6, free.size());
        Eigen::VectorXd TF(free.size());
        for (std::size_t j = 0; j < free.size(); ++j) WF.col(j) = W.col(free[j]), TF(j) = T(free[j]);
        const Vec6 y = WF.transpose().completeOrthogonalDecomposition().solve(TF);
        const Eigen::VectorXd s = W.transpose() * y;
        for (int i = 0; i < T.size(); ++i) {
          if (T(i) <= lo + 1e-9 * hi) EXPECT_LE(s(i), lo + 1e-6 * hi) << p.name << " pose " << k << " cable " << i;
          else if (T(i) >= hi - 1e-9 * hi) EXPECT_GE(s(i), hi - 1e-6 * hi) << p.name << " pose " << k << " cable " << i;
          else EXPECT_NEAR(s(i), T(i), 1e-6 * hi) << p.name << " pose " << k << " cable " << i;
        }
      } else {
        Vec6 sc = Vec6::Ones();
        sc.tail<3>().setConstant(1.0 / l);
        const WrenchMatrix SW = sc.asDiagonal() * W;
        const Eigen::VectorXd g = SW.transpose() * (SW * T - sc.cwiseProduct(x.tau));
        for (int i = 0; i < T.size(); ++i) {  // (at a bound: within rounding of the active-set steps)
          if (T(i) <= lo + 1e-9 * hi) EXPECT_GE(g(i), -tol) << p.name << " pose " << k << " cable " << i;
          else if (T(i) >= hi - 1e-9 * hi) EXPECT_LE(g(i), tol) << p.name << " pose " << k << " cable " << i;
          else EXPECT_NEAR(g(i), 0.0, tol) << p.name << " pose " << k << " cable " << i << " T " << T(i);
        }
      }
    }
    std::printf("%-10s %d poses: %d feasible, LP agrees on %d\n", p.name.c_str(), kPoses, feasible, agree);
    EXPECT_GT(feasible, kPoses / 5) << p.name;
    EXPECT_LT(feasible, kPoses - kPoses / 5) << p.name;
  }
}

// The lockstep nearest wrench (plant/nearest_wrench.hpp) against the general method (nearest_wrench():
// BVLS and a least-norm active set on Eigen's decompositions), on the draws above, from three starts: cold
// (every cable at T_min), warm on the wrong facet (the previous draw's answer) and the dual Newton
// method's last clamps (what the rollout passes). Where it answers (ok), its tensions are the general
// method's to 1e-6 T_max and its scaled residual to 1e-9 relative; it answers ≥ 95 % of the infeasible
// draws from every start; it never answers a feasible τ (that is the dual Newton method's minimum-norm
// T); each of 8 lanes equals the same problem alone (L = 1) to the bit; a lane not asked is left as it
// was; and a start with a NaN is either answered correctly or not at all. Then the same with cable 0
// duplicated (a facet whose tensions are not unique where both copies are free).
struct NearestWrenchTally {
  int infeasible = 0, feasible_answered = 0, answered[3] = {0, 0, 0}, asked[3] = {0, 0, 0};
};
void check_nearest_wrench_lanes(const PlatformPreset& p, const std::vector<WrenchMatrix>& Ws, const std::vector<Vec6>& taus,
                                NearestWrenchTally& tally) {
  const double lo = p.frame.tension_min, hi = p.frame.tension_max, l = p.platform.radius();
  const int n = static_cast<int>(Ws[0].cols());
  Vec6 sc = Vec6::Ones();
  sc.tail<3>().setConstant(1.0 / l);
  std::array<double, kMaxCables> previous_T{}, previous_bound{};
  for (std::size_t batch = 0; batch + 8 <= Ws.size(); batch += 8) {
    NearestWrenchLanes<8> d[3];  // the three starts
    WrenchNewtonLanes<8> dual;
    double w[kMaxCables][6][8] = {}, tau[6][8] = {};
    WrenchDistribution general[8];
    for (int k = 0; k < 8; ++k) {
      const WrenchMatrix& W = Ws[batch + k];
      for (int i = 0; i < n; ++i)
        for (int r = 0; r < 6; ++r) w[i][r][k] = dual.w[i][r][k] = W(r, i);
      for (int r = 0; r < 6; ++r) tau[r][k] = dual.tau[r][k] = taus[batch + k](r);
      nearest_wrench(W, taus[batch + k], lo, hi, l, general[k]);
      tally.infeasible += !general[k].feasible;
      for (int i = 0; i < n; ++i) {
        d[0].T[i][k] = lo, d[0].bound[i][k] = -1.0;
        d[1].T[i][k] = previous_T[i], d[1].bound[i][k] = previous_bound[i];
        previous_T[i] = general[k].tensions(i);
        previous_bound[i] = previous_T[i] <= lo ? -1.0 : (previous_T[i] >= hi ? 1.0 : 0.0);
      }
      d[0].run[k] = d[1].run[k] = d[2].run[k] = 1.0;
      dual.run[k] = 1.0, dual.warm[k] = 0.0;
    }
    wrench_newton_lanes<8>(dual, n, lo, hi);
    for (int k = 0; k < 8; ++k)
      for (int i = 0; i < n; ++i) {
        const double s = dual.s[i][k];
        d[2].T[i][k] = dual.T[i][k], d[2].bound[i][k] = s <= lo ? -1.0 : (s >= hi ? 1.0 : 0.0);
      }
    // Lane 7 of the cold start is not asked (its NaN must stay), lane 6 of the warm one starts with a NaN.
    const double nan = std::nan("");
    for (int i = 0; i < n; ++i) d[0].T[i][7] = nan;
    d[0].run[7] = 0.0;
    d[1].T[0][6] = nan, d[1].bound[0][6] = 0.0;
    for (int start = 0; start < 3; ++start) {
      NearestWrenchLanes<8> lanes = d[start];
      nearest_wrench_lanes<8>(w, tau, lanes, n, lo, hi, l);
      for (int k = 0; k < 8; ++k) {
        NearestWrenchLanes<1> one;
        double w1[kMaxCables][6][1] = {}, tau1[6][1];
        for (int i = 0; i < n; ++i) {
          one.T[i][0] = d[start].T[i][k], one.bound[i][0] = d[start].bound[i][k];
          for (int r = 0; r < 6; ++r) w1[i][r][0] = w[i][r][k];
        }
        for (int r = 0; r < 6; ++r) tau1[r][0] = tau[r][k];
        one.run[0] = d[start].run[k];
        nearest_wrench_lanes<1>(w1, tau1, one, n, lo, hi, l);
        ASSERT_EQ(std::bit_cast<std::uint64_t>(one.ok[0]), std::bit_cast<std::uint64_t>(lanes.ok[k])) << p.name;
        for (int i = 0; i < n; ++i)
          ASSERT_EQ(std::bit_cast<std::uint64_t>(one.T[i][0]), std::bit_cast<std::uint64_t>(lanes.T[i][k]))
              << p.name << " start " << start << " lane " << k << " cable " << i;
        if (d[start].run[k] == 0.0) {  // not asked: left as it was
          EXPECT_EQ(lanes.ok[k], 0.0);
          for (int i = 0; i < n; ++i) EXPECT_TRUE(std::isnan(lanes.T[i][k])) << p.name << " cable " << i;
          continue;
        }
        const bool counted = !general[k].feasible && !(start == 1 && k == 6);  // (the NaN start: not counted)
        tally.asked[start] += counted;
        if (lanes.ok[k] == 0.0) continue;
        if (general[k].feasible) {
          ++tally.feasible_answered;
          continue;
        }
        tally.answered[start] += counted;
        Eigen::VectorXd T(n);
        for (int i = 0; i < n; ++i) T(i) = lanes.T[i][k];
        const WrenchMatrix& W = Ws[batch + k];
        const Vec6& t6 = taus[batch + k];
        const double rho = sc.cwiseProduct(W * T - t6).norm(), rho_general = sc.cwiseProduct(general[k].wrench - t6).norm();
        EXPECT_NEAR(rho, rho_general, 1e-9 * rho_general) << p.name << " batch " << batch << " lane " << k;
        EXPECT_LE((T - general[k].tensions).cwiseAbs().maxCoeff(), 1e-6 * hi)
            << p.name << " batch " << batch << " start " << start << " lane " << k;
      }
    }
  }
}

TEST(PlatformTensions, TheLockstepNearestWrenchIsTheGeneralMethodsAnswer) {
  std::mt19937_64 rng(43);
  for (const PlatformPreset& p : platform_presets()) {
    std::vector<WrenchMatrix> Ws, twins;
    std::vector<Vec6> taus;
    for (int k = 0; k < 1000; ++k) {
      const PoseAndWrench x = draw(p, rng);
      WrenchMatrix W;
      wrench_matrix(p.frame, p.platform, x.P, x.R, W);
      WrenchMatrix twin(6, W.cols() + 1);
      twin << W, W.col(0);
      Ws.push_back(W), twins.push_back(twin), taus.push_back(x.tau);
    }
    NearestWrenchTally plain, doubled;
    check_nearest_wrench_lanes(p, Ws, taus, plain);
    check_nearest_wrench_lanes(p, twins, taus, doubled);
    std::printf("%-10s 1000 draws, %d infeasible; the lanes answer, cold %d of %d, warm from another facet %d of "
                "%d, from the dual's clamps %d of %d; with cable 0 twice: %d, %d, %d of %d, %d, %d\n",
                p.name.c_str(), plain.infeasible, plain.answered[0], plain.asked[0], plain.answered[1], plain.asked[1],
                plain.answered[2], plain.asked[2], doubled.answered[0], doubled.answered[1], doubled.answered[2],
                doubled.asked[0], doubled.asked[1], doubled.asked[2]);
    EXPECT_EQ(plain.feasible_answered + doubled.feasible_answered, 0) << p.name;
    for (int start = 0; start < 3; ++start) EXPECT_GE(plain.answered[start], 0.95 * plain.asked[start]) << p.name;
    EXPECT_GT(plain.infeasible, 200) << p.name;
  }
}

// The warm start the platform loop passes from step to step (WrenchStart): along a path of nearby
// poses and wrenches, warm and cold give the same verdict and the same tensions to rounding, and a
// stale start (from far away) changes neither: a warm start that does not converge falls back cold.
TEST(PlatformTensions, AWarmStartChangesNeitherTheVerdictNorTheTensions) {
  std::mt19937_64 rng(31);
  for (const PlatformPreset& p : platform_presets()) {
    const double lo = p.frame.tension_min, hi = p.frame.tension_max, l = p.platform.radius();
    WrenchStart start, stale;
    int warm_feasible = 0;
    PoseAndWrench x = draw(p, rng);
    for (int k = 0; k < 400; ++k) {
      PoseAndWrench next = draw(p, rng);  // a step of 1 % towards a fresh draw: a smooth path
      x.P += 0.01 * (next.P - x.P), x.tau += 0.01 * (next.tau - x.tau);
      x.R = rotation_exp(0.01 * rotation_log(next.R * x.R.transpose())) * x.R;
      WrenchMatrix W;
      wrench_matrix(p.frame, p.platform, x.P, x.R, W);
      WrenchDistribution cold, warm, odd;
      wrench_distribution(W, x.tau, lo, hi, l, cold);
      wrench_distribution(W, x.tau, lo, hi, l, warm, &start);
      if (k % 50 == 0) stale.y = Vec6::Constant(1e3), stale.valid = true;
      wrench_distribution(W, x.tau, lo, hi, l, odd, &stale);
      ASSERT_EQ(warm.feasible, cold.feasible) << p.name << " step " << k;
      ASSERT_EQ(odd.feasible, cold.feasible) << p.name << " step " << k;
      EXPECT_LE((warm.tensions - cold.tensions).cwiseAbs().maxCoeff(), 1e-6 * hi) << p.name << " step " << k;
      EXPECT_LE((odd.tensions - cold.tensions).cwiseAbs().maxCoeff(), 1e-6 * hi) << p.name << " step " << k;
      warm_feasible += warm.feasible;
    }
    EXPECT_GT(warm_feasible, 0) << p.name;
  }
}

// The 6-D capacity margin: its sign is the LP's verdict on every vertex of the box, and its size is
// the distance to the binding facet: 0.99 m along any scaled direction stays feasible, 1.01 m along
// the facet's normal does not.
TEST(PlatformWorkspace, TheCapacityMarginAgreesWithAnLpOnAThousandPosesPerPreset) {
  std::mt19937_64 rng(25);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const PlatformPreset& p : platform_presets()) {
    const double lo = p.frame.tension_min, hi = p.frame.tension_max, l = p.platform.radius();
    Vec6 unscale = Vec6::Ones();
    unscale.tail<3>().setConstant(l);  // S⁻¹
    int positive = 0;
    for (int k = 0; k < 1000; ++k) {
      const PoseAndWrench x = draw(p, rng);
      WrenchMatrix W;
      wrench_matrix(p.frame, p.platform, x.P, x.R, W);
      WrenchBox box;
      box.center = x.tau;
      if (k % 20 == 0)  // a box: every one of its 64 vertices goes to the LP
        for (int a = 0; a < 6; ++a) box.half_widths(a) = 0.05 * p.frame.mass * p.frame.gravity * (a < 3 ? 1.0 : l);
      const WrenchMargin m = wrench_capacity_margin(W, lo, hi, l, box);
      ASSERT_TRUE(std::isfinite(m.margin)) << p.name;
      if (std::abs(m.margin) < 1e-6 * hi) continue;  // on a facet: either answer is right
      bool all = true;
      Eigen::VectorXd T;
      for (unsigned v = 0; v < 64 && all; ++v) {
        Vec6 w = box.center;
        for (int a = 0; a < 6; ++a) w(a) += ((v >> a) & 1u ? 1.0 : -1.0) * box.half_widths(a);
        all = lp_tensions(W, w, lo, hi, T);
        if (box.half_widths.isZero()) break;
      }
      EXPECT_EQ(m.feasible(), all) << p.name << " pose " << k << " margin " << m.margin;
      if (!m.feasible() || !box.half_widths.isZero()) continue;
      ++positive;
      Vec6 d;
      for (int a = 0; a < 6; ++a) d(a) = u(rng);
      d.normalize();
      EXPECT_TRUE(lp_tensions(W, x.tau + 0.99 * m.margin * unscale.cwiseProduct(d), lo, hi, T)) << p.name << " pose " << k;
      EXPECT_FALSE(lp_tensions(W, x.tau + 1.01 * m.margin * unscale.cwiseProduct(m.normal), lo, hi, T))
          << p.name << " pose " << k;
    }
    EXPECT_GT(positive, 100) << p.name;
  }
}

// The margin found from one factorisation per pose (every facet's normal from the kernel of S W)
// equals hyperplane shifting done the direct way: for each five-subset, its normal as the kernel of
// the five generators (full-pivoting LU), and the same support function. Random platforms of 6 to 12
// cables (the closed forms of 6, 7 and 8 cables, and the QR of more), random boxes.
TEST(PlatformWorkspace, TheCapacityMarginEqualsDirectHyperplaneShiftingFromSixToTwelveCables) {
  std::mt19937_64 rng(2512);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double lo = 10, hi = 500, l = 0.6;
  for (int n : {6, 7, 8, 9, 10, 12}) {
    for (int trial = 0; trial < 40; ++trial) {
      WrenchMatrix W(6, n);
      for (int k = 0; k < n; ++k) {  // a unit force direction and its moment about the CoM
        Vec3 dir(u(rng), u(rng), u(rng));
        dir.normalize();
        const Vec3 arm = l * Vec3(u(rng), u(rng), u(rng));
        W.col(k) << dir, arm.cross(dir);
      }
      WrenchBox box;
      for (int a = 0; a < 6; ++a) box.center(a) = 200 * u(rng) * (a < 3 ? 1.0 : l), box.half_widths(a) = 20 * std::abs(u(rng));
      Vec6 s = Vec6::Ones();
      s.tail<3>().setConstant(1.0 / l);
      const WrenchMatrix A = s.asDiagonal() * W;
      const Vec6 c = s.cwiseProduct(box.center), b = s.cwiseProduct(box.half_widths), sum = A.rowwise().sum();
      double direct = std::numeric_limits<double>::infinity();
      for (unsigned subset = 0; subset < (1u << n); ++subset) {
        if (std::popcount(subset) != 5) continue;
        Eigen::Matrix<double, 5, 6> M;
        for (int k = 0, r = 0; k < n; ++k)
          if ((subset >> k) & 1u) M.row(r++) = A.col(k).transpose();
        const Eigen::FullPivLU<Eigen::Matrix<double, 5, 6>> lu(M);
        if (lu.rank() != 5) continue;
        const Vec6 normal = lu.kernel().col(0).normalized();
        double positive = 0;
        for (int k = 0; k < n; ++k) positive += std::max(normal.dot(A.col(k)), 0.0);
        const double ns = normal.dot(sum), spread = normal.cwiseAbs().dot(b);
        direct = std::min({direct, lo * ns + (hi - lo) * positive - normal.dot(c) - spread,
                           -(lo * ns + (hi - lo) * (ns - positive)) + normal.dot(c) - spread});
      }
      const WrenchMargin m = wrench_capacity_margin(W, lo, hi, l, box);
      EXPECT_NEAR(m.margin, direct, 1e-9 * hi) << n << " cables, trial " << trial;
      // The reported normal is the binding facet's: the box's reported vertex lies m.margin inside it.
      const Vec6 vertex = s.cwiseProduct(m.wrench);
      double h = 0;
      for (int k = 0; k < n; ++k) h += std::max(lo * m.normal.dot(A.col(k)), hi * m.normal.dot(A.col(k)));
      EXPECT_NEAR(h - m.normal.dot(vertex), m.margin, 1e-9 * hi) << n << " cables, trial " << trial;
    }
  }
  // Fewer than six independent generators: no wrench closure, −∞.
  WrenchMatrix flat = WrenchMatrix::Zero(6, 8);
  for (int k = 0; k < 8; ++k) flat(k % 3, k) = 1.0;
  EXPECT_EQ(wrench_capacity_margin(flat, lo, hi, l, WrenchBox{}).margin, -std::numeric_limits<double>::infinity());
}

// ---- MuJoCo (model.md §9, An independent engine): the same robot as MJCF, the same held tensions.

std::string num(double x) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", x);
  return b;
}

std::string vec(const Vec3& v) { return num(v.x()) + " " + num(v.y()) + " " + num(v.z()); }

// A free body at the CoM (mass, full inertia), spatial tendons from world sites A_i to body sites b_i,
// one motor per tendon with gear −1 (a positive control pulls), RK4 at Ts/S, contacts off.
std::string platform_mjcf(const Frame& f, const Platform& p, const RigidBody& b, const PlatformState& x0, double dt) {
  std::ostringstream s;
  const Mat3& I = b.inertia;
  s << "<mujoco model=\"platform\">\n  <option timestep=\"" << num(dt) << "\" integrator=\"RK4\" gravity=\"0 0 "
    << num(-b.gravity) << "\"><flag contact=\"disable\"/></option>\n  <worldbody>\n";
  for (int i = 0; i < f.cables(); ++i) s << "    <site name=\"A" << i << "\" pos=\"" << vec(f.anchors[i]) << "\"/>\n";
  const Quat& q = x0.orientation;
  s << "    <body name=\"platform\" pos=\"" << vec(x0.position) << "\" quat=\"" << num(q(0)) << " " << num(q(1)) << " "
    << num(q(2)) << " " << num(q(3)) << "\">\n      <freejoint/>\n      <inertial pos=\"0 0 0\" mass=\"" << num(b.mass)
    << "\" fullinertia=\"" << num(I(0, 0)) << " " << num(I(1, 1)) << " " << num(I(2, 2)) << " " << num(I(0, 1)) << " "
    << num(I(0, 2)) << " " << num(I(1, 2)) << "\"/>\n";
  for (int i = 0; i < f.cables(); ++i)
    s << "      <site name=\"B" << i << "\" pos=\"" << vec(p.attachments[i]) << "\"/>\n";
  s << "    </body>\n  </worldbody>\n  <tendon>\n";
  for (int i = 0; i < f.cables(); ++i)
    s << "    <spatial name=\"c" << i << "\"><site site=\"A" << i << "\"/><site site=\"B" << i << "\"/></spatial>\n";
  s << "  </tendon>\n  <actuator>\n";
  for (int i = 0; i < f.cables(); ++i) s << "    <motor tendon=\"c" << i << "\" gear=\"-1\"/>\n";
  s << "  </actuator>\n</mujoco>\n";
  return s.str();
}

// A point mass on three slide joints; the cable force enters as xfrc_applied (held over the step).
std::string point_mjcf(double mass, double g, double dt) {
  std::ostringstream s;
  s << "<mujoco model=\"point\">\n  <option timestep=\"" << num(dt) << "\" integrator=\"RK4\" gravity=\"0 0 " << num(-g)
    << "\"><flag contact=\"disable\"/></option>\n  <worldbody>\n    <body name=\"ee\" pos=\"0 0 0\">\n"
    << "      <joint name=\"x\" type=\"slide\" axis=\"1 0 0\"/><joint name=\"y\" type=\"slide\" axis=\"0 1 0\"/>"
    << "<joint name=\"z\" type=\"slide\" axis=\"0 0 1\"/>\n      <inertial pos=\"0 0 0\" mass=\"" << num(mass)
    << "\" diaginertia=\"1 1 1\"/>\n    </body>\n  </worldbody>\n</mujoco>\n";
  return s.str();
}

struct MuJoCo {
  mjModel* model = nullptr;
  mjData* data = nullptr;
  explicit MuJoCo(const std::string& xml) {
    const std::filesystem::path file =
        std::filesystem::temp_directory_path() / ("cdpr-mjcf-" + std::to_string(::getpid()) + ".xml");
    std::ofstream(file) << xml;
    char error[1000] = "";
    model = mj_loadXML(file.c_str(), nullptr, error, sizeof error);
    std::filesystem::remove(file);
    if (!model) throw std::runtime_error(std::string("MuJoCo: ") + error + "\n" + xml);
    data = mj_makeData(model);
  }
  ~MuJoCo() {
    mj_deleteData(data);
    mj_deleteModel(model);
  }
};

struct Gap {
  double position = 0, angle = 0;
};

// Both engines from the preset's start, driven by the same tensions: T_h (an LP's hover solution)
// times 1 + 5 % sin(2π f_i t + φ_i), held over each control period of Ts, S substeps of Ts/S.
Gap replay(const PlatformPreset& p, const Mat3& R0, double Ts, int S, double duration, int self_reference = 0) {
  const RigidBody body{p.frame.mass, p.platform.inertia, p.frame.gravity};
  PlatformState x = at(p.start, R0);
  WrenchMatrix W;
  wrench_matrix(p.frame, p.platform, x.position, rotation_matrix(x.orientation), W);
  Eigen::VectorXd Th;
  if (!lp_tensions(W, hover_wrench(p), p.frame.tension_min, p.frame.tension_max, Th)) throw std::runtime_error("no hover");
  MuJoCo mj(platform_mjcf(p.frame, p.platform, body, x, Ts / S));
  mj_forward(mj.model, mj.data);
  const int N = p.frame.cables(), K = static_cast<int>(std::lround(duration / Ts));
  double T[kMaxCables];
  Gap gap;
  PlatformState fine = x;  // self_reference > 0: our plant at S = self_reference in MuJoCo's place
  for (int k = 0; k < K; ++k) {
    const double t = k * Ts;
    for (int i = 0; i < N; ++i) T[i] = Th(i) * (1.0 + 0.05 * std::sin(2 * M_PI * (0.3 + 0.17 * i) * t + i));
    for (int i = 0; i < N; ++i) mj.data->ctrl[i] = T[i];
    for (int s = 0; s < S; ++s) {
      platform_rk4_step(p.frame, p.platform, body, T, StepLoads{}, Ts / S, x);
      if (!self_reference) mj_step(mj.model, mj.data);
    }
    for (int s = 0; s < self_reference; ++s)
      platform_rk4_step(p.frame, p.platform, body, T, StepLoads{}, Ts / self_reference, fine);
    const double* qp = mj.data->qpos;
    const Vec3 P = self_reference ? fine.position : Vec3(qp[0], qp[1], qp[2]);
    const Quat q = self_reference ? fine.orientation : Quat(qp[3], qp[4], qp[5], qp[6]);
    gap.position = std::max(gap.position, (P - x.position).norm());
    gap.angle = std::max(gap.angle, rotation_log(rotation_matrix(q / q.norm()) * rotation_matrix(x.orientation).transpose()).norm());
  }
  return gap;
}

// At Ts = 1 ms with S = 1 the two engines differ by up to 1.3e-6 (cogiro, ipanema-2) and 7.2e-6 rad
// (ipanema-3), above the 1e-6: MuJoCo's RK4 combines the stages' angular velocities and then
// steps the quaternion on the manifold, which is second order in the rotation, while §9's RK4 on the
// 4-vector is fourth order. The gap is the scheme's, not the model's: it shrinks 4× per halving of
// Ts/S, as (Ts/S)² (below), while our plant moves by < 1e-9 rad from S = 1 to S = 16. With S = 4 every preset
// agrees within the bound. (cogiro keeps a 2e-8 m, 8e-8 rad floor, the only preset with products of
// inertia: MuJoCo diagonalises the tensor into principal axes.)
TEST(PlatformMuJoCo, EveryPresetAgreesOverFiveSecondsWithAndWithoutARotationAtFourSubsteps) {
  for (const PlatformPreset& p : platform_presets())
    for (const Mat3& R0 : {Mat3(Mat3::Identity()), rotation_exp(Vec3(0.05, -0.03, 0.1))}) {
      const Gap g = replay(p, R0, 1e-3, 4, 5.0);
      std::printf("%-10s rotated %d, S = 4: max |ΔP| %.3g m, max angle %.3g rad\n", p.name.c_str(),
                  R0 != Mat3::Identity(), g.position, g.angle);
      EXPECT_LE(g.position, 1e-6) << p.name;
      EXPECT_LE(g.angle, 1e-6) << p.name;
    }
}

TEST(PlatformMuJoCo, TheGapIsMuJoCosSecondOrderRotationStepNotAModelError) {
  const Mat3 R0 = rotation_exp(Vec3(0.05, -0.03, 0.1));
  for (const PlatformPreset& p : platform_presets()) {
    const Gap mj1 = replay(p, R0, 1e-3, 1, 5.0), mj2 = replay(p, R0, 1e-3, 2, 5.0);
    const Gap own1 = replay(p, R0, 1e-3, 1, 5.0, 16), own2 = replay(p, R0, 1e-3, 2, 5.0, 16);
    std::printf("%-10s MuJoCo gap S=1 %.3g m %.3g rad, S=2 %.3g m %.3g rad; ours against S=16: %.3g, %.3g rad\n",
                p.name.c_str(), mj1.position, mj1.angle, mj2.position, mj2.angle, own1.angle, own2.angle);
    EXPECT_NEAR(mj1.angle / mj2.angle, 4.0, 0.6) << p.name;  // (Ts/S)²
    EXPECT_GE(own1.angle / own2.angle, 12.0) << p.name;      // (Ts/S)⁴
    EXPECT_LE(own1.angle, 1e-9) << p.name;
    EXPECT_LE(own1.position, 1e-9) << p.name;
  }
}

// §3's point mass (paper-4 frame, the force W(P_k) T_k held over the step, here from a fixed tension
// profile) against a MuJoCo body on three slides with the same force as xfrc_applied: both RK4s are
// exact for a constant acceleration, so they agree to rounding.
TEST(PlatformMuJoCo, ThePointMassAgreesWithAnExternalForceReplay) {
  const Frame frame;  // paper-4
  const double m = frame.mass, Ts = 1e-3;
  Vec3 P(2.6, 2.0, 1.5), V = Vec3::Zero();
  MuJoCo mj(point_mjcf(m, frame.gravity, Ts));  // the start goes into qpos below
  for (int a = 0; a < 3; ++a) mj.data->qpos[a] = P(a);
  mj_forward(mj.model, mj.data);
  CableGeometry geo;
  double worst = 0;
  for (int k = 0; k < 5000; ++k) {
    const double t = k * Ts;
    const double T[4] = {20.6 + 3 * std::sin(t), 20.6 + 2 * std::cos(1.3 * t), 30.5 - 2 * std::sin(0.7 * t), 30.5};
    cable_geometry(frame, P, geo);
    double F[3];
    applied_force(geo, T, 4, F);
    const Vec3 Pmj(mj.data->qpos[0], mj.data->qpos[1], mj.data->qpos[2]);
    cable_geometry(frame, Pmj, geo);
    double Fmj[3];
    applied_force(geo, T, 4, Fmj);
    for (int a = 0; a < 3; ++a) mj.data->xfrc_applied[6 * 1 + a] = Fmj[a];
    mj_step(mj.model, mj.data);
    for (int a = 0; a < 3; ++a) {  // model.md §2, §4: the kernel's RK4 with F held
      const double acc = plant_acceleration(F[a], false, 0.0, m, a == 2 ? frame.gravity : 0.0);
      rk4_held_force_step(P(a), V(a), acc, acc, acc, Ts);
    }
    worst = std::max(worst, (Vec3(mj.data->qpos[0], mj.data->qpos[1], mj.data->qpos[2]) - P).norm());
  }
  std::printf("point mass: max |ΔP| %.3g m over 5 s\n", worst);
  EXPECT_LE(worst, 1e-6);
}

// ---- §9's closed loop (rollout/platform_rollout.hpp), one lane.

using test::loop_model;

// At rest on a constant reference the command is the hover wrench exactly, the tensions hold it, and
// the platform stays. (Gravity's sign shows here; the moments' and the rotation error's in the finite
// differences, MuJoCo and the recovery below: at rest e_R = 0, and controller and plant share W.)
TEST(PlatformLoop, EveryPresetHoldsItsHoverAtRest) {
  for (const PlatformPreset& p : platform_presets()) {
    const PlatformModel m = loop_model(p, 0.0, 0.0, 2.0);
    ASSERT_FALSE(m.validate()) << p.name;
    for (ControllerType type : {ControllerType::afsc, ControllerType::pd}) {
      ControllerModel c;
      c.type = type, c.nominal_mass = p.frame.mass;
      const PlatformMetrics r = platform_rollout(m, c, PlatformGains::repeated(c));
      EXPECT_FALSE(r.position.diverged) << p.name;
      EXPECT_LE(r.position.mae, 1e-9) << p.name;
      EXPECT_LE(r.mae_orientation, 1e-9) << p.name;
      EXPECT_EQ(r.position.infeasible_fraction, 0.0) << p.name;
      EXPECT_GE(*r.position.min_tension, p.frame.tension_min) << p.name;
    }
  }
}

// From 3 cm and 0.03 rad off a constant reference, each law brings position and orientation back.
TEST(PlatformLoop, EveryLawRecoversPositionAndOrientationFromAnOffset) {
  for (const PlatformPreset& p : platform_presets()) {
    PlatformModel m = loop_model(p, 0.0, 0.0, 5.0);
    m.initial_state.position += Vec3(0.03, -0.02, 0.01);
    m.initial_state.orientation = quaternion_of(rotation_exp(Vec3(0.02, 0.01, -0.02)));
    for (ControllerType type : {ControllerType::synergetic, ControllerType::afsc, ControllerType::afsmc}) {
      ControllerModel c;
      c.type = type, c.nominal_mass = p.frame.mass;
      std::vector<PlatformSample> series;
      const PlatformMetrics r = platform_rollout(m, c, PlatformGains::repeated(c), Scenario{}, &series);
      ASSERT_FALSE(r.position.diverged) << p.name << " " << controller_info(type).name;
      const PlatformSample& last = series.back();
      EXPECT_LE((last.position - last.reference_position).norm(), 1e-4) << p.name << " " << controller_info(type).name;
      EXPECT_LE(last.theta, 1e-4) << p.name << " " << controller_info(type).name;
    }
  }
}

// The loop's applied tensions, replayed in MuJoCo: the poses it recorded are MuJoCo's (with substeps
// enough for the engines' schemes to agree, above), so the loop passes the plant what it says it applies.
TEST(PlatformLoop, MuJoCoReplayingTheLoopsAppliedTensionsFollowsTheSamePoses) {
  for (const PlatformPreset& p : platform_presets()) {
    PlatformModel m = loop_model(p, 0.2, 0.05, 5.0);
    // S = 8: the loop turns ipanema-2 (1 kg·m²) faster than the open-loop replay, and MuJoCo's
    // second-order rotation step then needs 8 substeps for 1e-6 rad (1.6e-6 at 4, 3.9e-7 at 8, 9.8e-8 at 16).
    const int S = 8;
    m.simulation.substeps = S;
    ControllerModel c;
    c.nominal_mass = p.frame.mass;
    std::vector<PlatformSample> series;
    const PlatformMetrics r = platform_rollout(m, c, PlatformGains::repeated(c), Scenario{}, &series);
    ASSERT_FALSE(r.position.diverged) << p.name;
    const RigidBody body{p.frame.mass, p.platform.inertia, p.frame.gravity};
    MuJoCo mj(platform_mjcf(p.frame, p.platform, body, m.initial_state, m.simulation.control_period / S));
    mj_forward(mj.model, mj.data);
    Gap gap;
    for (std::size_t k = 0; k + 1 < series.size(); ++k) {
      for (int i = 0; i < p.frame.cables(); ++i) mj.data->ctrl[i] = series[k].tensions(i);
      for (int sub = 0; sub < S; ++sub) mj_step(mj.model, mj.data);
      const double* qp = mj.data->qpos;
      const Quat q(qp[3], qp[4], qp[5], qp[6]);
      gap.position = std::max(gap.position, (Vec3(qp[0], qp[1], qp[2]) - series[k + 1].position).norm());
      gap.angle = std::max(gap.angle, rotation_log(rotation_matrix(q / q.norm()) *
                                                   rotation_matrix(series[k + 1].orientation).transpose())
                                          .norm());
    }
    std::printf("%-10s closed loop, circle 0.2 m and 0.05 rad: ITAE %.3g m·s², orientation ITAE %.3g rad·s², "
                "%.1f %% infeasible, T in [%.1f, %.1f] N; MuJoCo replay: %.3g m, %.3g rad\n",
                p.name.c_str(), r.position.itae, r.itae_orientation, 100 * r.position.infeasible_fraction,
                *r.position.min_tension, *r.position.max_tension, gap.position, gap.angle);
    EXPECT_LE(gap.position, 1e-6) << p.name;
    EXPECT_LE(gap.angle, 1e-6) << p.name;
  }
}

TEST(PlatformLoop, AModelThatIsNoPlatformIsRefusedNamingTheField) {
  PlatformModel m = loop_model(platform_presets().front(), 0.0, 0.0, 1.0);
  m.frame.anchors.resize(4);
  EXPECT_EQ(m.validate()->field, "plant.platform");
  m = loop_model(platform_presets().front(), 0.0, 0.0, 1.0);
  m.platform.attachments.pop_back();
  EXPECT_EQ(m.validate()->field, "plant.platform.attachments");
  m = loop_model(platform_presets().front(), 0.0, 0.0, 1.0);
  m.frame.actuation = Actuation::ideal;  // §9's ideal actuation is modelled for a platform
  EXPECT_FALSE(m.validate());
  m = loop_model(platform_presets().front(), 0.0, 0.0, 1.0);
  m.frame.motor.time_constant = 0.01;  // §8.5's motor lag is modelled for a platform
  m.simulation.delay_steps = 2;        // and §8.4's delay
  m.sensing.orientation_noise = 1e-3;  // and §8's sensing
  EXPECT_FALSE(m.validate());
  m.sensing.orientation_noise = -1e-3;
  EXPECT_EQ(m.validate()->field, "sensing.orientation_noise");
  m.sensing.orientation_noise = 0.0;
  m.frame.motor.time_constant = -0.01;
  EXPECT_EQ(m.validate()->field, "plant.motor.time_constant");
  m = loop_model(platform_presets().front(), 0.0, 0.0, 1.0);
  m.initial_state.orientation.setZero();
  EXPECT_EQ(m.validate()->field, "initial_state.orientation");
  m = loop_model(platform_presets().front(), 0.0, 0.0, 1.0);
  m.initial_state.position.z() = 5.3;  // up among the anchors: no tensions in [100, 5000] N hold it
  EXPECT_EQ(m.validate()->field, "plant.platform");
}

}  // namespace
}  // namespace cdpr
