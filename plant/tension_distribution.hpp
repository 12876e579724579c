#pragma once
// model.md §3, "Tension distribution": minimum 2-norm tensions T with W T = τ and
// T_min ≤ T ≤ T_max; where none exists, the feasible force nearest to τ
// (T = argmin ‖W T − τ‖₂ over the box, the minimum-norm such T) and the step is infeasible.
#include <array>

#include "plant/frame.hpp"
#include "plant/platform.hpp"

namespace cdpr {

/// Which method solves the distribution. `automatic` picks the closed form for N = 3 and N = 4 and
/// the lockstep dual Newton method of plant/dual_newton.hpp for N ≥ 5 (what the batched rollout
/// runs), each falling back to the general method where it finds no answer; `general` forces the
/// general method (dual Newton with a line search, BVLS and an active-set method: a slow reference
/// path that tests compare the others against).
enum class TensionMethod { automatic, general };

/// A warm start for the automatic method: at N ≥ 5 the previous step's dual solution y (T = clamp(Wᵀy));
/// valid = false starts from the unconstrained y0. At N ≥ 4, for a command outside the set, the facet
/// (cables i < j) of the last nearest force (plant/nearest_force.hpp), tried first where facet_valid.
/// A rollout keeps one and passes it every step, as the batched rollout keeps them per lane.
struct DualStart {
  double y[3] = {0, 0, 0};
  bool valid = false;
  double facet[2] = {0, 1};
  bool facet_valid = false;
};

struct TensionDistribution {
  TensionVector tensions;  // T [N]
  Vec3 force;              // F = W T, the force the cables actually apply [N]
  bool feasible = true;    // false: τ is outside the wrench-feasible set and F is its nearest point
};

/// Solves the distribution for W (3 × N, N ≤ kMaxCables) and command τ into `out`. Allocates nothing.
/// `start` (automatic, N ≥ 5): in, the warm start; out, this step's y (valid where it converged).
void tension_distribution(const StructureMatrix& W, const Vec3& tau, double t_min, double t_max,
                          TensionDistribution& out, TensionMethod method = TensionMethod::automatic,
                          DualStart* start = nullptr);

/// Box-constrained least squares, argmin ‖W T − τ‖₂ over [t_min, t_max]^N (Stark & Parker's BVLS;
/// free-set subproblems solved in the minimum-norm sense). Returns the residual ‖W T − τ‖₂.
double nearest_feasible_tensions(const StructureMatrix& W, const Vec3& tau, double t_min, double t_max,
                                 TensionVector& T);

/// Minimum 2-norm T over {T : W T = W T_start, t_min ≤ T ≤ t_max} by a primal active-set method,
/// starting from the feasible T_start (overwritten with the answer).
void minimum_norm_tensions(const StructureMatrix& W, double t_min, double t_max, TensionVector& T);

/// model.md §9: a platform's tensions for the 6-D wrench command τ (W 6 × N): the minimum 2-norm T in
/// the box with W T = τ (dual Newton with a line search); where none exists, the wrench nearest to τ in
/// ‖S (W T − τ)‖₂, S = diag(1, 1, 1, 1/ℓ, 1/ℓ, 1/ℓ) with ℓ = `radius` (BVLS), applied by the minimum-norm
/// tensions that give it (active set), and the step is infeasible.
struct WrenchDistribution {
  TensionVector tensions;  // T [N]
  Vec6 wrench;             // W T: the force [N] and moment about the CoM [N·m] the cables apply
  bool feasible = true;
};
/// A step's warm start for the next, as DualStart for 3 rows: the dual variable y that converged, or
/// the last answer proven outside the set (plant/nearest_wrench.hpp: its tensions and bound pattern,
/// −1 at t_min, 0 free, +1 at t_max), with which the next step tries the nearest wrench first.
struct WrenchStart {
  Vec6 y = Vec6::Zero();
  bool valid = false;
  std::array<double, kMaxCables> tensions{}, bound{};
  bool outside = false;
};
void wrench_distribution(const WrenchMatrix& W, const Vec6& tau, double t_min, double t_max, double radius,
                         WrenchDistribution& out, WrenchStart* start = nullptr);
/// The general method for the step's answer where neither the dual Newton method
/// (plant/wrench_newton.hpp) nor the lockstep nearest wrench (plant/nearest_wrench.hpp) gives one: the
/// nearest wrench in ‖S (W T − τ)‖₂ (BVLS), the minimum-norm tensions that give it (active set);
/// feasible when that wrench is τ to rounding.
void nearest_wrench(const WrenchMatrix& W, const Vec6& tau, double t_min, double t_max, double radius,
                    WrenchDistribution& out);

}  // namespace cdpr
