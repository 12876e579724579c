#include "optimizer/dragonfly.hpp"

#include "optimizer/tracker.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cdpr::opt {

const char* to_string(Termination t) {
  switch (t) {
    case Termination::iterations: return "iterations";
    case Termination::max_evaluations: return "max_evaluations";
    case Termination::target_cost: return "target_cost";
    case Termination::max_seconds: return "max_seconds";
    case Termination::cancelled: return "cancelled";
    case Termination::converged: return "converged";
  }
  return "iterations";
}

namespace {

// Lévy flight scale of DA.m's Levy.m: σ = (Γ(1+β) sin(πβ/2) / (Γ((1+β)/2) β 2^((β−1)/2)))^(1/β), β = 3/2.
const double kBeta = 1.5;
const double kLevySigma = std::pow(std::tgamma(1 + kBeta) * std::sin(M_PI * kBeta / 2) /
                                       (std::tgamma((1 + kBeta) / 2) * kBeta * std::pow(2.0, (kBeta - 1) / 2)),
                                   1 / kBeta);

}  // namespace

Dragonfly::Dragonfly(const Problem& problem, DragonflyOptions options)
    : problem_(problem), options_(options), q_(problem.dimension()), lb_(problem.lower_bounds()),
      ub_(problem.upper_bounds()), random_(options.seed) {
  if (const auto err = options_.validate()) throw std::invalid_argument(err->field + ": " + err->message);
  if (q_ < 1 || static_cast<int>(lb_.size()) != q_ || static_cast<int>(ub_.size()) != q_)
    throw std::invalid_argument("bounds: expected " + std::to_string(q_) + " lower and upper bounds");
  for (int j = 0; j < q_; ++j)
    if (!std::isfinite(lb_[j]) || !std::isfinite(ub_[j]) || !(lb_[j] < ub_[j]))
      throw std::invalid_argument("bounds[" + std::to_string(j) + "]: expected finite lb < ub, found [" +
                                  std::to_string(lb_[j]) + ", " + std::to_string(ub_[j]) + "]");
  const int n = options_.population;
  for (int j = 0; j < q_; ++j) delta_max_.push_back((ub_[j] - lb_[j]) / 10.0);
  // Initialisation: X ~ U[lb, ub]; ΔX ~ U[lb, ub] as DA.m draws it (clamped to ±Δmax at first use).
  state_.positions.resize(static_cast<std::size_t>(n) * q_);
  state_.steps.resize(state_.positions.size());
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < q_; ++j) state_.positions[i * q_ + j] = random_.uniform(lb_[j], ub_[j]);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < q_; ++j) state_.steps[i * q_ + j] = random_.uniform(lb_[j], ub_[j]);
  state_.food.assign(q_, 0.0);
  state_.enemy.assign(q_, 0.0);
  state_.food_cost = std::numeric_limits<double>::infinity();
  state_.enemy_cost = -std::numeric_limits<double>::infinity();
  state_.random = random_.state();
  state_.convergence.reserve(options_.iterations);
  fitness_.resize(n);
  for (auto* v : {&radius_, &sum_x_, &sum_dx_, &separation_, &alignment_, &cohesion_, &food_term_, &enemy_term_, &levy_})
    v->resize(q_);
}

void Dragonfly::restore(DragonflyState state) {
  const std::size_t size = static_cast<std::size_t>(options_.population) * q_;
  if (state.positions.size() != size || state.steps.size() != size || state.food.size() != static_cast<std::size_t>(q_) ||
      state.enemy.size() != static_cast<std::size_t>(q_) || state.stale_neighbours.size() % q_ != 0 ||
      state.iteration < 0 || state.iteration > options_.iterations)
    throw std::invalid_argument("state: does not fit this problem (dimension " + std::to_string(q_) +
                                ") and population " + std::to_string(options_.population));
  state_ = std::move(state);
  random_.set_state(state_.random);
}

void Dragonfly::levy(std::vector<double>& out) {
  // step = 0.01 · u / |v|^(1/β), u ~ N(0, σ²), v ~ N(0, 1); DA.m draws all of u, then all of v.
  for (int j = 0; j < q_; ++j) out[j] = random_.normal() * kLevySigma;
  for (int j = 0; j < q_; ++j) out[j] = 0.01 * out[j] / std::pow(std::abs(random_.normal()), 1.0 / kBeta);
}

void Dragonfly::move_agent(int i, double w, double s, double a, double c, double f, double e,
                           const std::vector<double>& r) {
  const int n = options_.population;
  double* X = state_.positions.data();
  double* dX = state_.steps.data();
  double* xi = X + i * q_;
  double* dxi = dX + i * q_;
  const bool reference = options_.variant == DragonflyVariant::reference_code;

  // Neighbours: |X_j − X_i| ≤ r and X_j ≠ X_i in every dimension (in place: j < i have moved).
  std::fill(separation_.begin(), separation_.end(), 0.0);
  std::fill(sum_x_.begin(), sum_x_.end(), 0.0);
  std::fill(sum_dx_.begin(), sum_dx_.end(), 0.0);
  int count = 0;
  for (int jdx = 0; jdx < n; ++jdx) {
    const double* xj = X + jdx * q_;
    bool near = true;
    for (int d = 0; d < q_ && near; ++d) {
      const double dist = std::abs(xi[d] - xj[d]);
      near = dist <= r[d] && dist != 0.0;
    }
    if (!near) continue;
    for (int d = 0; d < q_; ++d) {
      separation_[d] += xj[d] - xi[d];
      sum_x_[d] += xj[d];
      sum_dx_[d] += dX[jdx * q_ + d];
    }
    if (reference) {  // DA.m: Neighbours_X(:, index) = X(:, j), a buffer that only ever grows
      const std::size_t at = static_cast<std::size_t>(count) * q_;
      if (state_.stale_neighbours.size() < at + q_) state_.stale_neighbours.resize(at + q_);
      std::copy(xj, xj + q_, state_.stale_neighbours.begin() + static_cast<std::ptrdiff_t>(at));
    }
    ++count;
  }
  const bool flock = count > 1;  // DA.m needs two neighbours (the paper says one)
  if (flock && reference) {
    // Cohesion over every column of the buffer, stale ones of earlier agents included, / count.
    const int columns = static_cast<int>(state_.stale_neighbours.size()) / q_;
    if (columns > count && state_.first_stale_iteration == 0) state_.first_stale_iteration = state_.iteration + 1;
    std::fill(sum_x_.begin(), sum_x_.end(), 0.0);
    for (int col = 0; col < columns; ++col)
      for (int d = 0; d < q_; ++d) sum_x_[d] += state_.stale_neighbours[col * q_ + d];
  }
  bool food_near = true, enemy_near = true;
  for (int d = 0; d < q_; ++d) {
    separation_[d] = flock ? -separation_[d] : 0.0;                 // S, eq. 3.1
    alignment_[d] = flock ? sum_dx_[d] / count : dxi[d];            // A, eq. 3.2
    cohesion_[d] = flock ? sum_x_[d] / count - xi[d] : 0.0;         // C, eq. 3.3
    food_near = food_near && std::abs(xi[d] - state_.food[d]) <= r[d];
    enemy_near = enemy_near && std::abs(xi[d] - state_.enemy[d]) <= r[d];
  }
  for (int d = 0; d < q_; ++d) {
    food_term_[d] = food_near ? state_.food[d] - xi[d] : 0.0;       // F, eq. 3.4
    enemy_term_[d] = enemy_near ? state_.enemy[d] + xi[d] : 0.0;    // E, eq. 3.5 (the paper's sign)
  }
  if (!food_near) {
    if (flock) {
      for (int d = 0; d < q_; ++d) {
        const double ra = random_.uniform(), rc = random_.uniform(), rs = random_.uniform();
        dxi[d] = std::clamp(w * dxi[d] + ra * alignment_[d] + rc * cohesion_[d] + rs * separation_[d], -delta_max_[d],
                            delta_max_[d]);
        xi[d] += dxi[d];
      }
    } else {
      levy(levy_);  // eq. 3.8: X ← X + Levy(q)∘X, ΔX ← 0
      for (int d = 0; d < q_; ++d) {
        xi[d] += levy_[d] * xi[d];
        dxi[d] = 0.0;
      }
    }
  } else {
    for (int d = 0; d < q_; ++d) {  // eq. 3.6, in DA.m's order of terms
      const double step = (a * alignment_[d] + c * cohesion_[d] + s * separation_[d] + f * food_term_[d] +
                           e * enemy_term_[d]) + w * dxi[d];
      dxi[d] = std::clamp(step, -delta_max_[d], delta_max_[d]);
      xi[d] += dxi[d];
    }
  }
  for (int d = 0; d < q_; ++d) xi[d] = std::clamp(xi[d], lb_[d], ub_[d]);  // ΔX is left as it is
}

bool Dragonfly::inside(const double* x) const {
  for (int d = 0; d < q_; ++d)
    if (!(x[d] < ub_[d] && x[d] > lb_[d])) return false;
  return true;
}

// Early stop (approximate for DA): an agent's cost matters only if it beats Food or, strictly inside
// the bounds, if it is worse than the Enemy. One on a bound is stopped above Food (exact); one inside
// above the Enemy's cost, where it still becomes the Enemy, but the first such agent of the batch
// rather than the worst, at stopped_cost(Enemy): the run differs from the one without from there on.
// Before any Enemy (its cost −∞) nothing stops.
std::span<const double> Dragonfly::early_stop_bounds() {
  const int n = static_cast<int>(state_.positions.size()) / q_;
  bounds_.resize(static_cast<std::size_t>(n));
  const bool enemy = state_.enemy_cost > -std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i)
    bounds_[static_cast<std::size_t>(i)] = !inside(state_.positions.data() + static_cast<std::size_t>(i) * q_) ? state_.food_cost
                                           : enemy ? state_.enemy_cost
                                                   : std::numeric_limits<double>::infinity();
  return bounds_;
}

void Dragonfly::iterate(Tracker& tracker) {
  const int n = options_.population;
  const int k = state_.iteration + 1;
  const double T = options_.iterations;
  // Schedules (dragonfly.md step 1), drawn once per iteration.
  for (int d = 0; d < q_; ++d) radius_[d] = (ub_[d] - lb_[d]) * (0.25 + 2.0 * k / T);
  const double w = 0.9 - 0.5 * k / T;
  const double mc = std::max(0.0, 0.1 - 0.2 * k / T);
  const double s = 2 * random_.uniform() * mc;
  const double a = 2 * random_.uniform() * mc;
  const double c = 2 * random_.uniform() * mc;
  const double f = 2 * random_.uniform();
  const double e = mc;

  // Step 2: one batch, all agents, counted by the tracker like every algorithm's (a NaN cost is an
  // error there, before Food or Enemy could miss it; the state is left as it was).
  if (tracker.early_stop()) tracker.evaluate_batch(state_.positions, fitness_, early_stop_bounds());
  else tracker.evaluate_batch(state_.positions, fitness_);
  state_.evaluations = tracker.evaluations();
  state_.early_stopped = tracker.early_stopped();
  for (int i = 0; i < n; ++i) {
    const double* xi = state_.positions.data() + i * q_;
    if (fitness_[i] < state_.food_cost) {
      state_.food_cost = fitness_[i];
      std::copy(xi, xi + q_, state_.food.begin());
    }
    if (fitness_[i] > state_.enemy_cost) {
      if (inside(xi)) {
        state_.enemy_cost = fitness_[i];
        std::copy(xi, xi + q_, state_.enemy.begin());
      }
    }
  }
  for (int i = 0; i < n; ++i) move_agent(i, w, s, a, c, f, e, radius_);  // step 3, in place
  state_.iteration = k;
  state_.random = random_.state();
}

Summary Dragonfly::run(Evaluator& evaluator, const RunControl& control) {
  const StopOptions& stop = options_.stop;
  const long long budget = stop.max_evaluations.value_or(static_cast<long long>(options_.population) * options_.iterations);
  // The tracker continues from the state's counts (a restored run); its iteration callback keeps the
  // state complete first, so a checkpoint taken in the caller's callback is the state after it.
  RunControl tracked = control;
  tracked.on_iteration = [this, &control](const ConvergencePoint& p) {
    state_.convergence.push_back(p);
    state_.elapsed_s = p.elapsed_s;
    if (control.on_iteration) control.on_iteration(p);
  };
  TrackerStart start{state_.evaluations, {}, state_.food_cost, state_.convergence, state_.elapsed_s, state_.early_stopped};
  if (state_.evaluations > 0) start.best_x = state_.food;
  Tracker tracker(problem_, evaluator, budget, stop, tracked, options_.population, std::move(start));
  Termination termination = Termination::iterations;
  while (state_.iteration < options_.iterations) {
    if (const auto reason = tracker.should_stop(options_.population)) {
      termination = *reason;
      break;
    }
    try {
      iterate(tracker);
    } catch (const StopRun& stop) {  // cancelled while its batch waited in an evaluation broker:
      termination = stop.reason;     // nothing of the iteration was counted or kept
      break;
    }
    tracker.end_iteration(state_.iteration);
  }
  if (termination == Termination::iterations && stop.target_cost && tracker.best_cost() <= *stop.target_cost)
    termination = Termination::target_cost;
  Summary summary = tracker.summary(termination, "DA");
  state_.elapsed_s = summary.wall_s;
  summary.iterations = state_.iteration;
  summary.message = std::string("DA stopped (") + to_string(termination) + ") after " +
                    std::to_string(state_.iteration) + " iterations, " + std::to_string(state_.evaluations) +
                    " evaluations";
  return summary;
}

}  // namespace cdpr::opt
