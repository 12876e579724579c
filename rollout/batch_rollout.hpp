#pragma once
// The fast path (issue 6): up to kLanes rollouts of one scenario in lockstep, structure-of-arrays,
// so the compiler vectorises across candidates. Per job it precomputes what no candidate changes
// (reference samples, the disturbance's share of each step's state update). The straightforward
// rollout() stays the reference. The two evaluate the same formulas in the same IEEE order: the
// tension closed form, the fuzzy axis and the exp are shared headers; the control laws, RK4 and the
// metrics are written in each (issue 11 folds them into one). They agree to the bit (tests hold
// them to 1e-9 relative in every metric, the requirement, and check the bits). All lanes
// must share the controller's structure (type, convention, m̂, fuzzy sets): only gains differ.
//
// Costs, optimize's metrics and simulate's metrics come from this path; rollout() is run where a time
// series is asked for (it records one), and gives the same bits.
#include <span>
#include <vector>

#include "rollout/rollout.hpp"

namespace cdpr {

inline constexpr int kLanes = 8;

/// Immutable per (model, scenario): P_d, Ṗ_d, P̈_d at t_k and D(t) at every RK4 stage time, exactly
/// as Trajectory::at and SinusoidDisturbance::at give them, so the kernel's integration follows
/// integrate_held_force and no sin/cos is left in the hot loop.
struct ScenarioTables {
  int steps = 0;                   // K
  std::vector<double> reference;   // (K+1) × 9: P_d, Ṗ_d, P̈_d
  std::vector<double> disturbance; // K × S × 9: D at t0, t0 + h/2, t0 + h of each substep (empty: none)
  double mass = 0;                 // true mass m
};

ScenarioTables make_tables(const RolloutModel& model, const Scenario& scenario);

/// Bytes of lane state one batch keeps on its thread's stack, beyond the shared tables.
std::size_t batch_state_bytes();

/// Rollouts of controllers[0..n) (n ≤ kLanes, all of one type, bound to the model) under `tables`,
/// metrics into out[0..n). Allocates nothing. Lanes are independent: a lane's result does not depend
/// on the other lanes or on n.
void rollout_batch(const RolloutModel& model, const ScenarioTables& tables, std::span<const ControllerModel> controllers,
                   std::span<Metrics> out);

/// One candidate through the fast path.
Metrics rollout_fast(const RolloutModel& model, const ScenarioTables& tables, const ControllerModel& controller);

}  // namespace cdpr
