#include "job/tuning_problem.hpp"

#include <algorithm>
#include <cmath>
#include <array>
#include <limits>

namespace cdpr {

TuningProblem::TuningProblem(const JobDocument& job)
    : model_(job.model), controller_(job.controller), scenarios_(job.scenarios), cost_(job.cost),
      parameters_(job.optimizer.parameters), objectives_(job.optimizer.objectives),
      limit_(penalty_limit(job)) {
  if (job.platform) {
    platform_ = platform_model(job);
    rotation_ = job.platform->rotation;
    orientation_weight_ = job.platform->orientation_weight;
    return;  // the platform loop reads the model itself (no tables)
  }
  for (const Scenario& s : scenarios_) tables_.push_back(make_tables(model_, s));
}

std::vector<double> TuningProblem::lower_bounds() const {
  std::vector<double> lb;
  for (const auto& p : parameters_) lb.push_back(p.lower);
  return lb;
}

std::vector<double> TuningProblem::upper_bounds() const {
  std::vector<double> ub;
  for (const auto& p : parameters_) ub.push_back(p.upper);
  return ub;
}

ControllerModel TuningProblem::controller_at(std::span<const double> x) const {
  ControllerModel c = controller_;
  if (!platform_) {  // a point mass has no rotational axes (parameter axes 0..2 only)
    apply_parameters(parameters_, x, c);
    return c;
  }
  ControllerModel r = rotation_;
  apply_parameters(parameters_, x, c, &r);
  return c;
}

ControllerModel TuningProblem::rotation_at(std::span<const double> x) const {
  ControllerModel c = controller_, r = rotation_;
  apply_parameters(parameters_, x, c, &r);
  return r;
}

Metrics TuningProblem::metrics(std::span<const double> x, int term) const {
  if (platform_) return platform_metrics(x, term).position;
  return rollout(model_, tables_[static_cast<std::size_t>(term)], controller_at(x));
}

PlatformMetrics TuningProblem::platform_metrics(std::span<const double> x, int term) const {
  ControllerModel c = controller_, r = rotation_;
  apply_parameters(parameters_, x, c, &r);
  return platform_rollout(*platform_, c, platform_gains(c, r), scenarios_[static_cast<std::size_t>(term)]);
}

double TuningProblem::term_cost(const Metrics& m) const {
  return constrained_cost(m, cost_.metric, limit_, model_.simulation.duration, cost_.constraints);
}

// §9: each tracking metric + λ·its orientation counterpart (ise has none: refused for a platform).
Metrics TuningProblem::combined(const PlatformMetrics& m) const {
  Metrics c = m.position;
  const double l = orientation_weight_;
  c.itae += l * m.itae_orientation, c.iae += l * m.iae_orientation;
  c.rmse += l * m.rmse_orientation, c.mae += l * m.mae_orientation;
  return c;
}

double TuningProblem::term_cost(const PlatformMetrics& m) const { return term_cost(combined(m)); }

void TuningProblem::platform_batch(std::span<const double> xs, int count, int term,
                                   std::span<PlatformMetrics> metrics, const EarlyStop& stop) const {
  const int d = dimension();
  std::array<ControllerModel, kLanes> controllers;
  std::array<PlatformGains, kLanes> gains;
  for (int i = 0; i < count; ++i) {
    ControllerModel r = rotation_;
    controllers[i] = controller_;
    apply_parameters(parameters_, xs.subspan(static_cast<std::size_t>(i) * d, d), controllers[i], &r);
    gains[i] = platform_gains(controllers[i], r);
  }
  platform_rollout_batch(*platform_, std::span(controllers).first(count), std::span(gains).first(count),
                         scenarios_[static_cast<std::size_t>(term)], metrics.first(count), stop);
}

double TuningProblem::combine(std::span<const double> costs) const {
  if (!cost_.constraints.any()) return aggregate_costs(costs, cost_.aggregate);
  return aggregate_constrained(costs, cost_.aggregate, metric_bound(cost_.metric, limit_, model_.simulation.duration));
}

double TuningProblem::evaluate_term(std::span<const double> x, int term) const {
  if (platform_) return term_cost(platform_metrics(x, term));
  return term_cost(metrics(x, term));
}

void TuningProblem::evaluate_term_batch(std::span<const double> xs, int count, int term, std::span<double> out) const {
  costs_batch(xs, count, term, out, {});
}

double TuningProblem::term_bound(double bound) const {
  const double inf = std::numeric_limits<double>::infinity();
  const double S = cost_.aggregate == Aggregate::mean ? static_cast<double>(terms()) : 1.0;
  const double b = S * bound * (1.0 + 1e-12);
  const double ceiling = (1.0 - 1e-9) * metric_bound(cost_.metric, limit_, model_.simulation.duration);
  return b < ceiling ? b : inf;  // (a NaN bound: never)
}

void TuningProblem::evaluate_term_batch_bounded(std::span<const double> xs, int count, int term,
                                                std::span<const double> bounds, std::span<double> out) const {
  std::array<double, kLanes> lanes;
  bool any = false;
  for (int i = 0; i < count; ++i) {
    lanes[static_cast<std::size_t>(i)] = term_bound(bounds[static_cast<std::size_t>(i)]);
    any = any || lanes[static_cast<std::size_t>(i)] < std::numeric_limits<double>::infinity();
  }
  if (!any) return costs_batch(xs, count, term, out, {});  // nothing can stop: the plain lanes
  costs_batch(xs, count, term, out, EarlyStop{cost_.metric, orientation_weight_, std::span(lanes).first(count)});
}

void TuningProblem::costs_batch(std::span<const double> xs, int count, int term, std::span<double> out,
                                const EarlyStop& stop) const {
  const double stopped = std::numeric_limits<double>::infinity();  // Problem's mark of a stopped term
  const int d = dimension();
  if (platform_) {  // §9's closed loop, the candidates in lockstep
    std::array<PlatformMetrics, kLanes> metrics;
    platform_batch(xs, count, term, metrics, stop);
    for (int i = 0; i < count; ++i) out[i] = metrics[i].position.stopped ? stopped : term_cost(metrics[i]);
    return;
  }
  std::array<ControllerModel, kLanes> controllers;
  std::array<Metrics, kLanes> metrics;
  for (int i = 0; i < count; ++i) controllers[i] = controller_at(xs.subspan(static_cast<std::size_t>(i) * d, d));
  rollout_batch(model_, tables_[static_cast<std::size_t>(term)], std::span(controllers).first(count),
                std::span(metrics).first(count), stop);
  for (int i = 0; i < count; ++i) out[i] = metrics[i].stopped ? stopped : term_cost(metrics[i]);
}

void TuningProblem::evaluate_term_objectives_batch(std::span<const double> xs, int count, int term,
                                                   std::span<double> out) const {
  if (objectives_.empty()) return evaluate_term_batch(xs, count, term, out);
  std::array<Metrics, kLanes> metrics;
  const int d = dimension(), M = objectives();
  if (platform_) {  // §9: each tracking objective with λ × its orientation counterpart, as the cost
    std::array<PlatformMetrics, kLanes> platform;
    platform_batch(xs, count, term, platform);
    for (int i = 0; i < count; ++i) metrics[i] = combined(platform[i]);
  } else {
    std::array<ControllerModel, kLanes> controllers;
    for (int i = 0; i < count; ++i) controllers[i] = controller_at(xs.subspan(static_cast<std::size_t>(i) * d, d));
    rollout_batch(model_, tables_[static_cast<std::size_t>(term)], std::span(controllers).first(count),
                  std::span(metrics).first(count));
  }
  const SimulationOptions& sim = model_.simulation;
  const Frame& f = model_.frame;
  for (int i = 0; i < count; ++i)
    for (int j = 0; j < M; ++j)
      out[static_cast<std::size_t>(i * M + j)] =
          objective_value(metrics[i], objectives_[static_cast<std::size_t>(j)], limit_, sim.duration,
                          sim.control_period, f.tension_min, f.tension_max, f.actuation == Actuation::cables);
}

void TuningProblem::combine_objectives(std::span<const double> term_values, std::span<double> out) const {
  const int M = objectives(), S = terms();
  for (int j = 0; j < M; ++j) {
    double sum = 0.0, max = -std::numeric_limits<double>::infinity();
    for (int t = 0; t < S; ++t) {
      const double v = term_values[static_cast<std::size_t>(t * M + j)];
      sum += v;
      max = std::max(max, v);
    }
    out[static_cast<std::size_t>(j)] = cost_.aggregate == Aggregate::max ? max : sum / S;
  }
}

std::unique_ptr<opt::Problem> make_problem(const JobDocument& job) {
  if (const auto& b = job.problem.bbob) return std::make_unique<opt::BbobProblem>(b->function, b->instance, job.problem.dim);
  if (job.problem.function)
    return std::make_unique<opt::FunctionProblem>(job.problem.name, job.problem.dim, job.problem.shift,
                                                  job.problem.lower, job.problem.upper, job.optimizer.run.seed);
  return std::make_unique<TuningProblem>(job);
}

}  // namespace cdpr
