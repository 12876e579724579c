#pragma once
// The Dragonfly Algorithm (shared/spec/dragonfly.md; Mirjalili 2016 and the author's DA.m).
#include <optional>
#include <vector>

#include "optimizer/problem.hpp"
#include "optimizer/random.hpp"
#include "optimizer/run.hpp"

namespace cdpr::opt {

class Tracker;

enum class DragonflyVariant {
  standard,        // dragonfly.md's default: the stale-cohesion defect of DA.m fixed
  reference_code,  // DA.m exactly, defect included: cohesion sums a neighbour buffer never cleared
};

/// DA's own options, beside the run's (RunOptions: population n, iterations T over which the
/// schedules of dragonfly.md run, seed, stop).
struct DragonflyOwnOptions {
  DragonflyVariant variant = DragonflyVariant::standard;
};

/// What one DA run takes: the run's options and DA's own. validate() is RunOptions'.
struct DragonflyOptions : RunOptions, DragonflyOwnOptions {};

/// Everything a run carries from one iteration to the next. Saving it after an iteration and
/// restoring it later continues the run bit-identically.
struct DragonflyState {
  int iteration = 0;                 // iterations completed
  long long evaluations = 0;
  long long early_stopped = 0;       // of them, cut by early stop (StopOptions::early_stop)
  std::vector<double> positions;     // X, n × q row-major
  std::vector<double> steps;         // ΔX, n × q
  std::vector<double> food;          // best position ever evaluated
  double food_cost = 0;              // +∞ before the first evaluation
  std::vector<double> enemy;         // worst position strictly inside the bounds
  double enemy_cost = 0;             // −∞ until one qualifies
  Random::State random{};
  std::vector<double> stale_neighbours;  // reference_code only: DA.m's Neighbours_X buffer (columns × q)
  int first_stale_iteration = 0;         // iteration of the first cohesion that read a stale column (0: none)
  std::vector<ConvergencePoint> convergence;
  double elapsed_s = 0;              // wall time spent before this state was saved
};

class Dragonfly {
 public:
  /// Throws std::invalid_argument for invalid options or bounds (lb < ub, finite), naming the field.
  Dragonfly(const Problem& problem, DragonflyOptions options);

  /// Runs from the current state (fresh, or restored) until a stop condition.
  Summary run(Evaluator& evaluator, const RunControl& control = {});

  const DragonflyState& state() const { return state_; }
  /// Throws std::invalid_argument when the state does not fit this problem and population.
  void restore(DragonflyState state);

  const DragonflyOptions& options() const { return options_; }

 private:
  void iterate(Tracker& tracker);
  void move_agent(int i, double w, double s, double a, double c, double f, double e, const std::vector<double>& r);
  void levy(std::vector<double>& out);
  bool inside(const double* x) const;  // strictly inside the bounds: may become the Enemy
  std::span<const double> early_stop_bounds();

  const Problem& problem_;
  DragonflyOptions options_;
  int q_;
  std::vector<double> lb_, ub_, delta_max_;
  DragonflyState state_;
  Random random_;
  // Work buffers, allocated once.
  std::vector<double> fitness_, bounds_, radius_, sum_x_, sum_dx_, separation_, alignment_, cohesion_, food_term_, enemy_term_, levy_;
};

}  // namespace cdpr::opt
