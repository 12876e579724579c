#include "plant/tension_distribution.hpp"

#include "plant/closed_form_four.hpp"
#include "plant/dual_newton.hpp"
#include "plant/nearest_force.hpp"
#include "plant/nearest_wrench.hpp"
#include "plant/wrench_newton.hpp"

#include <Eigen/Dense>
#include <Eigen/QR>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <type_traits>

namespace cdpr {
namespace {

// The general methods below are written once for R rows: R = 3, the point mass's force (§3; these
// are exactly the types StructureMatrix, Vec3 and Matrix3d, so its bits are what they were), and
// R = 6, a platform's wrench (§9).
template <int R>
using Rows = Eigen::Matrix<double, R, Eigen::Dynamic, 0, R, kMaxCables>;  // W, and W_F
template <int R>
using RowsT = Eigen::Matrix<double, Eigen::Dynamic, R, 0, kMaxCables, R>;  // W_Fᵀ
template <int R>
using VecR = Eigen::Matrix<double, R, 1>;
template <int R>
using SquareR = Eigen::Matrix<double, R, R>;
using FreeVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxCables, 1>;
static_assert(std::is_same_v<Rows<3>, StructureMatrix> && std::is_same_v<VecR<3>, Vec3>);

enum class Bound : unsigned char { lower, upper, free };

// Columns of W whose index is free, packed left to right.
template <int R>
int gather_free(const Rows<R>& W, const std::array<Bound, kMaxCables>& state, Rows<R>& WF,
                std::array<int, kMaxCables>& index) {
  const int n = static_cast<int>(W.cols());
  int f = 0;
  for (int i = 0; i < n; ++i)
    if (state[i] == Bound::free) index[f++] = i;
  WF.resize(R, f);
  for (int j = 0; j < f; ++j) WF.col(j) = W.col(index[j]);
  return f;
}

// Minimum-norm least-squares solution of A x = b (complete orthogonal decomposition).
template <class Matrix, class Rhs, class Out>
void min_norm_solve(const Matrix& A, const Rhs& b, Out& x) {
  Eigen::CompleteOrthogonalDecomposition<Matrix> cod(A);
  x = cod.solve(b);
}

// N = 3: W is square; the unique T = W⁻¹ τ is the answer when it lies in the box.
bool closed_form_three(const StructureMatrix& W, const Vec3& tau, double lo, double hi, TensionVector& T) {
  const Eigen::Matrix3d W3 = W;
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(W3);
  if (!lu.isInvertible()) return false;
  T = lu.solve(tau);
  return (T.array() >= lo).all() && (T.array() <= hi).all();
}

// N = 4: the closed form shared with the batched rollout (plant/closed_form_four.hpp).
bool closed_form_four(const StructureMatrix& W, const Vec3& tau, double lo, double hi, TensionVector& T,
                      Vec3& force) {
  double u[4][3], t4[4], f[3];
  for (int i = 0; i < 4; ++i)
    for (int c = 0; c < 3; ++c) u[i][c] = -W(c, i);  // W = −[u_0 … u_3]
  if (!four_cable_tensions(u, tau(0), tau(1), tau(2), lo, hi, t4, f)) return false;
  T.resize(4);
  for (int i = 0; i < 4; ++i) T(i) = t4[i];
  force = Vec3(f[0], f[1], f[2]);
  return true;
}

// The feasible case for any N, by the dual: the minimiser of ½‖T‖² on {W T = τ} ∩ box is
// T(y) = clamp(Wᵀy, lo, hi) for the y ∈ R³ that solves W T(y) = τ (KKT of the QP). That equation is
// piecewise linear; Newton's method with the generalised Jacobian W_F W_Fᵀ (F: components strictly
// inside the box) and a backtracking line search on the concave dual ψ(y) = yᵀτ − Σ h_i((Wᵀy)_i)
// reaches it in a few steps from the unconstrained solution. Returns false where it does not
// converge (τ infeasible: ψ is unbounded; or a singular face), leaving the case to the general method.
// From y = (W Wᵀ)⁻¹ τ, or from `from` (the previous step's y) when given; `converged` (if given)
// receives the y that converged.
template <int R>
bool dual_newton(const Rows<R>& W, const VecR<R>& tau, double lo, double hi, TensionVector& T,
                 const VecR<R>* from = nullptr, VecR<R>* converged = nullptr) {
  const int n = static_cast<int>(W.cols());
  auto primal = [&](const VecR<R>& y, TensionVector& t) { t = (W.transpose() * y).cwiseMax(lo).cwiseMin(hi); };
  auto dual = [&](const VecR<R>& y, const TensionVector& t) {  // ψ(y) = yᵀτ − Σ (s_i t_i − ½ t_i²), s = Wᵀy
    const TensionVector s = W.transpose() * y;
    return y.dot(tau) - (s.cwiseProduct(t) - 0.5 * t.cwiseProduct(t)).sum();
  };
  const SquareR<R> WWt = W * W.transpose();
  VecR<R> y = from ? *from : VecR<R>(WWt.ldlt().solve(tau));
  TensionVector t(n), trial(n);
  primal(y, t);
  const double scale = std::max(1.0, tau.norm());
  for (int iter = 0; iter < 30; ++iter) {
    const VecR<R> g = tau - W * t;  // ∇ψ
    if (g.norm() <= 1e-12 * scale) {
      T = t;
      if (converged) *converged = y;
      return true;
    }
    SquareR<R> J = SquareR<R>::Zero();
    const TensionVector s = W.transpose() * y;
    for (int i = 0; i < n; ++i)
      if (s(i) > lo && s(i) < hi) J += W.col(i) * W.col(i).transpose();
    const Eigen::LDLT<SquareR<R>> ldlt(J);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().array() > 1e-12 * WWt.trace()).all()) return false;
    const VecR<R> step = ldlt.solve(g);
    const double psi = dual(y, t);
    double alpha = 1.0;
    for (int ls = 0; ls < 30; ++ls, alpha *= 0.5) {
      const VecR<R> y2 = y + alpha * step;
      primal(y2, trial);
      if (dual(y2, trial) >= psi + 1e-4 * alpha * g.dot(step)) {
        y = y2;
        t = trial;
        break;
      }
      if (ls == 29) return false;
    }
  }
  return false;
}

// Box-constrained least squares (Stark & Parker's BVLS), for R rows.
template <int R>
double nearest_tensions(const Rows<R>& W, const VecR<R>& tau, double lo, double hi, TensionVector& T) {
  const int n = static_cast<int>(W.cols());
  std::array<Bound, kMaxCables> state{};
  std::array<int, kMaxCables> index{};
  T.setConstant(n, lo);
  for (int i = 0; i < n; ++i) state[i] = Bound::lower;
  const double tol = 1e-12 * std::max(1.0, tau.norm()) * std::max(1.0, W.norm());
  unsigned blocked = 0;  // variables that just failed to move off their bound at this point
  Rows<R> WF;
  FreeVector z;
  for (int outer = 0; outer < 4 * n + 16; ++outer) {
    // Negative gradient of ½‖W T − τ‖²; a bound variable whose gradient points into the box may move.
    const TensionVector g = W.transpose() * (tau - W * T);
    int t = -1;
    double best = tol;
    for (int i = 0; i < n; ++i) {
      const Bound s = state[i];
      if (s == Bound::free || (blocked >> i) & 1u) continue;
      const double push = (s == Bound::lower) ? g(i) : -g(i);
      if (push > best) best = push, t = i;
    }
    if (t < 0) break;  // Kuhn–Tucker conditions hold
    state[t] = Bound::free;
    for (int inner = 0; inner <= n; ++inner) {
      const int f = gather_free<R>(W, state, WF, index);
      if (f == 0) {  // the last step put every variable on a bound: nothing left to solve, T stands
        blocked = 0;  // (a decomposition of the empty W_F is undefined: Eigen asserts, found under -O1)
        break;
      }
      VecR<R> rhs = tau;
      for (int i = 0; i < n; ++i)
        if (state[i] != Bound::free) rhs -= W.col(i) * T(i);
      min_norm_solve(WF, rhs, z);
      bool inside = true;
      double alpha = 1.0;
      for (int j = 0; j < f; ++j) {
        const int i = index[j];
        if (z(j) < lo || z(j) > hi) {
          inside = false;
          const double bound = z(j) < lo ? lo : hi;
          alpha = std::min(alpha, (bound - T(i)) / (z(j) - T(i)));
        }
      }
      if (inside) {
        for (int j = 0; j < f; ++j) T(index[j]) = z(j);
        blocked = 0;
        break;
      }
      alpha = std::max(alpha, 0.0);
      for (int j = 0; j < f; ++j) {
        const int i = index[j];
        T(i) += alpha * (z(j) - T(i));
        if (T(i) <= lo) T(i) = lo, state[i] = Bound::lower;
        else if (T(i) >= hi) T(i) = hi, state[i] = Bound::upper;
      }
      if (alpha == 0.0 && state[t] != Bound::free) {
        blocked |= 1u << t;  // no progress: try another candidate before this one again
        break;
      }
      if (alpha > 0.0) blocked = 0;
    }
  }
  return (W * T - tau).norm();
}

// Minimum-norm T with W T fixed, by a primal active-set method, for R rows.
template <int R>
void least_norm_tensions(const Rows<R>& W, double lo, double hi, TensionVector& T) {
  const int n = static_cast<int>(W.cols());
  std::array<Bound, kMaxCables> state{};
  std::array<int, kMaxCables> index{};
  for (int i = 0; i < n; ++i)
    state[i] = T(i) <= lo ? Bound::lower : T(i) >= hi ? Bound::upper : Bound::free;
  Rows<R> WF;
  FreeVector TF, p, proj;
  VecR<R> y;
  const double tol = 1e-12 * std::max(1.0, T.norm());
  for (int iter = 0; iter < 4 * n + 16; ++iter) {
    const int f = gather_free<R>(W, state, WF, index);
    TF.resize(f);
    for (int j = 0; j < f; ++j) TF(j) = T(index[j]);
    // Step to the minimiser of ½‖T_F‖² on {W_F T_F = const}: p = −(I − W_F⁺ W_F) T_F.
    if (f > 0) {
      min_norm_solve(WF, WF * TF, proj);
      p = proj - TF;
    } else {
      p.resize(0);
    }
    if (p.norm() <= tol) {
      // Stationary on this face: y solves W_Fᵀ y = T_F; bound multipliers μ = ±(T_i − (Wᵀy)_i) ≥ 0.
      if (f > 0) {
        const RowsT<R> WFt = WF.transpose();
        min_norm_solve(WFt, TF, y);
      } else {
        y.setZero();
      }
      int release = -1;
      double worst = -tol;
      for (int i = 0; i < n; ++i) {
        const Bound s = state[i];
        if (s == Bound::free) continue;
        const double g = T(i) - W.col(i).dot(y);
        const double mu = (s == Bound::lower) ? g : -g;
        if (mu < worst) worst = mu, release = i;
      }
      if (release < 0) return;
      state[release] = Bound::free;
      continue;
    }
    double alpha = 1.0;
    int block = -1;
    bool block_lower = true;
    for (int j = 0; j < f; ++j) {
      const int i = index[j];
      if (p(j) < 0 && T(i) + p(j) < lo) {
        const double a = (lo - T(i)) / p(j);
        if (a < alpha) alpha = a, block = i, block_lower = true;
      } else if (p(j) > 0 && T(i) + p(j) > hi) {
        const double a = (hi - T(i)) / p(j);
        if (a < alpha) alpha = a, block = i, block_lower = false;
      }
    }
    for (int j = 0; j < f; ++j) T(index[j]) += alpha * p(j);
    if (block >= 0) {
      T(block) = block_lower ? lo : hi;
      state[block] = block_lower ? Bound::lower : Bound::upper;
    }
  }
}

// τ outside the wrench-feasible set, by the batched rollout's lockstep method on one lane
// (plant/nearest_force.hpp): the same bits, with the same warm start (N ≥ 4: the N = 3 frames, which
// the batched rollout solves one lane at a time, start cold). False where it gives no checked answer.
bool nearest_force(const StructureMatrix& W, const Vec3& tau, double lo, double hi, TensionDistribution& out,
                   DualStart* start) {
  const int n = static_cast<int>(W.cols());
  if (n < 4) start = nullptr;
  NearestForceLanes<1> d;
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) d.w[i][c][0] = W(c, i);
  for (int c = 0; c < 3; ++c) d.tau[c][0] = tau(c);
  d.run[0] = 1.0;
  d.warm[0] = start && start->facet_valid ? 1.0 : 0.0;
  d.pair[0][0] = start ? start->facet[0] : 0.0, d.pair[1][0] = start ? start->facet[1] : 1.0;
  nearest_force_lanes<1>(d, n, lo, hi);
  if (start) start->facet[0] = d.pair[0][0], start->facet[1] = d.pair[1][0], start->facet_valid = d.warm[0] != 0.0;
  if (d.ok[0] == 0.0) return false;
  for (int i = 0; i < n; ++i) out.tensions(i) = d.T[i][0];
  out.force = Vec3(d.F[0][0], d.F[1][0], d.F[2][0]);
  out.feasible = false;
  return true;
}

}  // namespace

double nearest_feasible_tensions(const StructureMatrix& W, const Vec3& tau, double lo, double hi,
                                 TensionVector& T) {
  return nearest_tensions<3>(W, tau, lo, hi, T);
}

void minimum_norm_tensions(const StructureMatrix& W, double lo, double hi, TensionVector& T) {
  least_norm_tensions<3>(W, lo, hi, T);
}

// (GCC 12 reports near.T as maybe uninitialised where nearest_wrench_lanes reads it, though `near` is
// zero-initialised below and every entry read is written before: a false positive of the inlined
// lane loops.)
#if !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
void wrench_distribution(const WrenchMatrix& W, const Vec6& tau, double lo, double hi, double radius,
                         WrenchDistribution& out, WrenchStart* start) {
  const int n = static_cast<int>(W.cols());
  out.tensions.resize(n);
  // The batched platform rollout's methods, in its order, on one lane: the same bits
  // (rollout/platform_rollout.cpp, command()).
  WrenchNewtonLanes<1> d{};  // (every entry defined, as the kernel's lanes are from start_lanes)
  NearestWrenchLanes<1> near{};
  for (int i = 0; i < n; ++i)
    for (int r = 0; r < 6; ++r) d.w[i][r][0] = W(r, i);
  for (int r = 0; r < 6; ++r) d.tau[r][0] = tau(r), d.y[r][0] = start ? start->y(r) : 0.0;
  // The last command proven outside the set: the nearest wrench first, warm from its answer (proven
  // outside again, the dual Newton method could not converge).
  bool outside = false;
  if (start && start->outside) {
    for (int i = 0; i < n; ++i) near.T[i][0] = start->tensions[i], near.bound[i][0] = start->bound[i];
    near.run[0] = 1.0;
    nearest_wrench_lanes<1>(d.w, d.tau, near, n, lo, hi, radius);
    outside = near.ok[0] != 0.0;
  }
  // The dual Newton method, warm from the previous step's y (one or two Newton steps where it moved
  // little); where that does not converge, cold, so that the start never decides feasibility.
  bool solved = false;
  if (!outside) {
    d.warm[0] = start && start->valid ? 1.0 : 0.0;
    d.run[0] = 1.0;
    wrench_newton_lanes<1>(d, n, lo, hi);
    solved = d.ok[0] != 0.0;
  }
  if (!outside && !solved) {  // the nearest wrench from the dual's last clamps
    for (int i = 0; i < n; ++i) {
      const double s = d.s[i][0];
      near.T[i][0] = d.T[i][0], near.bound[i][0] = s <= lo ? -1.0 : (s >= hi ? 1.0 : 0.0);
    }
    near.run[0] = 1.0;
    nearest_wrench_lanes<1>(d.w, d.tau, near, n, lo, hi, radius);
    outside = near.ok[0] != 0.0;
  }
  if (start) {
    for (int r = 0; r < 6; ++r) start->y(r) = solved ? d.y[r][0] : 0.0;
    start->valid = solved;
    start->outside = outside;
    for (int i = 0; i < n && outside; ++i) start->tensions[i] = near.T[i][0], start->bound[i] = near.bound[i][0];
  }
  if (!solved && !outside) return nearest_wrench(W, tau, lo, hi, radius, out);
  for (int i = 0; i < n; ++i) out.tensions(i) = solved ? d.T[i][0] : near.T[i][0];
  out.feasible = solved;
  out.wrench = W * out.tensions;
}
#if !defined(__clang__)
#pragma GCC diagnostic pop
#endif

void nearest_wrench(const WrenchMatrix& W, const Vec6& tau, double lo, double hi, double radius,
                    WrenchDistribution& out) {
  out.tensions.resize(W.cols());
  {
    // §9: the nearest wrench in ‖S (W T − τ)‖, S = diag(1, 1, 1, 1/ℓ, 1/ℓ, 1/ℓ), then the least-norm
    // tensions that give it ({T : W T = w} is the same set whichever rows are scaled).
    Vec6 s = Vec6::Ones();
    s.tail<3>().setConstant(1.0 / radius);
    const WrenchMatrix SW = s.asDiagonal() * W;
    const Vec6 Stau = s.cwiseProduct(tau);
    const double residual = nearest_tensions<6>(SW, Stau, lo, hi, out.tensions);
    out.feasible = residual <= 1e-9 * std::max(1.0, Stau.norm());
    least_norm_tensions<6>(W, lo, hi, out.tensions);
  }
  out.wrench = W * out.tensions;
}

void tension_distribution(const StructureMatrix& W, const Vec3& tau, double lo, double hi,
                          TensionDistribution& out, TensionMethod method, DualStart* start) {
  const int n = static_cast<int>(W.cols());
  out.tensions.resize(n);
  if (method == TensionMethod::automatic && n >= 5) {
    // The batched rollout's method, on one lane (plant/dual_newton.hpp): the same bits.
    DualNewtonLanes<1> d;
    for (int i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) d.w[i][c][0] = W(c, i);
    for (int c = 0; c < 3; ++c) d.tau[c][0] = tau(c), d.y[c][0] = start ? start->y[c] : 0.0;
    d.warm[0] = start && start->valid ? 1.0 : 0.0;
    d.run[0] = 1.0;
    dual_newton_lanes<1>(d, n, lo, hi);
    if (start) {
      for (int c = 0; c < 3; ++c) start->y[c] = d.y[c][0];
      start->valid = d.ok[0] != 0.0;
    }
    if (d.ok[0] != 0.0) {
      for (int i = 0; i < n; ++i) out.tensions(i) = d.T[i][0];
      out.force = Vec3(d.F[0][0], d.F[1][0], d.F[2][0]);
      out.feasible = true;
      return;
    }
    if (nearest_force(W, tau, lo, hi, out, start)) return;  // (start->valid: false, as after the general method)
  }
  if (method == TensionMethod::automatic && n == 4) {
    if (closed_form_four(W, tau, lo, hi, out.tensions, out.force)) {
      out.feasible = true;
      return;
    }
    if (nearest_force(W, tau, lo, hi, out, start)) return;
  }
  if (method == TensionMethod::automatic && (n == 3 || n == 4)) {
    if (n == 3 && closed_form_three(W, tau, lo, hi, out.tensions)) {
      out.feasible = true;
      out.force = W * out.tensions;
      return;
    }
    if (n == 3 && nearest_force(W, tau, lo, hi, out, nullptr)) return;
    // Outside the wrench-feasible set: nearest force, then (N = 4) the least-norm tensions giving it.
    nearest_feasible_tensions(W, tau, lo, hi, out.tensions);
    out.feasible = false;
    out.force = W * out.tensions;
    if (n == 4) {
      TensionVector T4;
      Vec3 f4;
      if (closed_form_four(W, out.force, lo, hi, T4, f4)) out.tensions = T4;
    }
    return;
  }
  if (dual_newton<3>(W, tau, lo, hi, out.tensions)) {
    out.feasible = true;
  } else {
    const double residual = nearest_feasible_tensions(W, tau, lo, hi, out.tensions);
    out.feasible = residual <= 1e-9 * std::max(1.0, tau.norm());
    minimum_norm_tensions(W, lo, hi, out.tensions);
  }
  out.force = W * out.tensions;
  // N ≥ 5: the next step's warm start from this answer (a fully constrained frame's cold start, with
  // every cable below a tension floor at y0, would otherwise come here every step).
  if (start && n >= 5) {
    start->valid = false;
    if (out.feasible) {
      double w[kMaxCables][3][1], T[kMaxCables];
      for (int i = 0; i < n; ++i) {
        T[i] = out.tensions(i);
        for (int c = 0; c < 3; ++c) w[i][c][0] = W(c, i);
      }
      start->valid = recover_dual(w, T, n, lo, hi, start->y);
    }
  }
}

}  // namespace cdpr
