#include "job/optimize.hpp"

#include <algorithm>
#include <span>
#include <iomanip>
#include <ostream>

#include "job/report.hpp"
#include "job/tuning_problem.hpp"
#include "job/workspace_check.hpp"
#include "optimizer/algorithms.hpp"

namespace cdpr {

using nlohmann::json;

namespace {

// diag(d) as rows: 3 × 3, or 6 × 6 on a platform (model.md §9).
json diagonal(const std::vector<double>& d) {
  json rows = json::array();
  for (std::size_t i = 0; i < d.size(); ++i) {
    json row = json::array();
    for (std::size_t j = 0; j < d.size(); ++j) row.push_back(i == j ? d[i] : 0.0);
    rows.push_back(row);
  }
  return rows;
}

// A per-axis group's entries: the three of `c`, then (a platform) the three of `rotation`.
std::vector<double> axis_values(const GainGroup& g, ControllerModel& c, ControllerModel* rotation) {
  std::vector<double> v = {*g.slot(c, 0), *g.slot(c, 1), *g.slot(c, 2)};
  if (rotation)
    for (int a = 0; a < 3; ++a) v.push_back(*g.slot(*rotation, a));
  return v;
}

// What each thread did (timing only: which thread ran what depends on the schedule).
json per_thread_json(const std::vector<opt::BatchEvaluator::ThreadWork>& work) {
  json out = json::array();
  for (const auto& w : work)
    out.push_back({{"term_evaluations", w.term_evaluations}, {"evaluation_s", w.seconds}});
  return out;
}

// The document's `controller` with x's values written in: put it in the job document to run
// (simulate) that loop. Every tuned group is written whole (all three axes).
json controller_at(const JobDocument& job, const TuningProblem& problem, std::span<const double> x) {
  ControllerModel at = problem.controller_at(x), rotation = problem.rotation_at(x);
  ControllerModel* const rot = problem.platform() ? &rotation : nullptr;
  json controller = job.source.is_object() && job.source.contains("controller") && job.source["controller"].is_object()
                        ? job.source["controller"]
                        : json::object();
  for (const GainGroup& g : controller_info(at.type).groups) {
    const bool tuned = std::any_of(job.optimizer.parameters.begin(), job.optimizer.parameters.end(),
                                   [&](const TunedParameter& t) { return t.group == &g; });
    if (!tuned) continue;
    json& section = *g.section ? controller[g.section] : controller;
    section[g.name] = g.per_axis ? json(axis_values(g, at, rot)) : json(*g.slot(at, 0));
  }
  return controller;
}

// Each scenario's metrics at x (and its constraints: holds, and by what margin).
json metrics_at(const JobDocument& job, const TuningProblem& problem, std::span<const double> x) {
  json metrics = json::array();
  for (std::size_t i = 0; i < job.scenarios.size(); ++i) {
    const PlatformMetrics pm = problem.platform() ? problem.platform_metrics(x, static_cast<int>(i)) : PlatformMetrics{};
    const Metrics m = problem.platform() ? pm.position : problem.metrics(x, static_cast<int>(i));
    json entry = {{"name", job.scenarios[i].name}, {"metrics", problem.platform() ? metrics_json(pm) : metrics_json(m)}};
    if (job.cost.constraints.any()) {
      json checks = json::array();
      for (const ConstraintCheck& c : check_constraints(m, job.cost.constraints))
        checks.push_back({{"name", c.name}, {"value", c.value}, {"limit", c.limit}, {"margin", c.margin}, {"holds", c.holds()}});
      entry["constraints"] = checks;
    }
    metrics.push_back(entry);
  }
  return metrics;
}

}  // namespace

json candidate_json(const JobDocument& job, std::span<const double> x) {
  if (job.problem.function) return {{"controller", nullptr}, {"metrics", json::array()}};
  const TuningProblem problem(job);
  return {{"controller", controller_at(job, problem, x)}, {"metrics", metrics_at(job, problem, x)}};
}

std::vector<opt::BatchEvaluator::ThreadWork> thread_work_since(const opt::EvaluationBroker& broker,
                                                               const std::vector<opt::BatchEvaluator::ThreadWork>& before) {
  std::vector<opt::BatchEvaluator::ThreadWork> work = broker.thread_work();
  for (std::size_t t = 0; t < work.size() && t < before.size(); ++t)
    work[t].term_evaluations -= before[t].term_evaluations, work[t].seconds -= before[t].seconds;
  return work;
}

std::vector<opt::RankWork> per_rank_since(const opt::RemoteEvaluator* remote, const std::vector<opt::RankWork>& before,
                                          int threads, const std::vector<opt::BatchEvaluator::ThreadWork>& per_thread) {
  opt::RankWork self;
  self.threads = threads;
  for (const auto& t : per_thread) self.term_evaluations += t.term_evaluations, self.seconds += t.seconds;
  std::vector<opt::RankWork> out = {self};
  if (!remote) return out;
  for (opt::RankWork w : remote->rank_work()) {
    for (const opt::RankWork& b : before)
      if (b.rank == w.rank) {
        w.term_evaluations -= b.term_evaluations, w.seconds -= b.seconds, w.requests -= b.requests;
        w.bytes_sent -= b.bytes_sent, w.bytes_received -= b.bytes_received;
      }
    out.push_back(w);
  }
  return out;
}

json per_rank_json(const std::vector<opt::RankWork>& ranks) {
  json out = json::array();
  for (const auto& r : ranks) {
    json entry = {{"rank", r.rank}, {"threads", r.threads}, {"term_evaluations", r.term_evaluations}, {"evaluation_s", r.seconds}};
    if (r.rank > 0) {
      entry["requests"] = r.requests;
      entry["bytes_sent"] = r.bytes_sent;
      entry["bytes_received"] = r.bytes_received;
      entry["alive"] = r.alive;
      entry["host"] = r.host;
      entry["pid"] = r.pid;
      if (!r.alive) entry["lost"] = r.lost;
    }
    out.push_back(entry);
  }
  return out;
}

std::string problem_description(const JobDocument& job) { return job.source.is_null() ? std::string() : job.source.dump(); }

json convergence_json(const std::vector<opt::ConvergencePoint>& curve) {
  json points = json::array();
  for (const auto& p : curve)
    points.push_back({{"iteration", p.iteration}, {"evaluations", p.evaluations}, {"best_cost", p.best_cost},
                      {"elapsed_s", p.elapsed_s}});
  return points;
}

void write_curve_csv(std::ostream& out, const std::vector<opt::ConvergencePoint>& curve) {
  out << "iteration,evaluations,best_cost,elapsed_s\n" << std::setprecision(17);
  for (const auto& p : curve) out << p.iteration << ',' << p.evaluations << ',' << p.best_cost << ',' << p.elapsed_s << '\n';
}

json optimize_json(const JobDocument& job, const opt::Summary& s, const Execution& execution) {
  json out = {{"algorithm", job.optimizer.algorithm},
              {"best_cost", s.best_cost},
              {"evaluations", s.evaluations},
              {"early_stopped", s.early_stopped},
              {"iterations", s.iterations},
              {"wall_s", s.wall_s},
              {"threads", execution.threads},
              {"per_thread", per_thread_json(execution.per_thread)},
              {"per_rank", per_rank_json(execution.per_rank)},
              {"termination", opt::to_string(s.termination)},
              {"message", s.message}};
  if (const auto& l = execution.lanes)
    out["lanes"] = {{"evaluations", l->evaluations}, {"chunks", l->chunks}, {"occupancy", l->occupancy()}};
  if (job.problem.function) {
    out["best_x"] = s.best_x;
    if (const auto& b = job.problem.bbob) {  // COCO's precision Δf = f − f_opt, what its targets are on
      const double fopt = opt::BbobFunction(b->function, b->instance, job.problem.dim).optimum_value();
      out["f_opt"] = fopt;
      out["best_precision"] = s.evaluations > 0 ? json(s.best_cost - fopt) : json(nullptr);
    }
  } else if (!job.optimizer.objectives.empty()) {
    // Multi-objective: the Pareto front (every non-dominated point evaluated) instead of one best
    // point, each with its gains and objective values, in order of the first objective.
    json names = json::array(), front = json::array();
    for (Objective o : job.optimizer.objectives) names.push_back(to_string(o));
    for (const opt::ParetoPoint& p : s.pareto) {
      json objectives = json::object();
      for (std::size_t j = 0; j < p.f.size(); ++j) objectives[to_string(job.optimizer.objectives[j])] = p.f[j];
      json gains = json::object();
      for (std::size_t i = 0; i < job.optimizer.parameters.size(); ++i) gains[job.optimizer.parameters[i].name] = p.x[i];
      front.push_back({{"objectives", objectives}, {"parameters", gains}});
    }
    out["objectives"] = names;
    out["pareto_front"] = front;
    out["gains"] = nullptr;
    out["metrics"] = json::array();
  } else if (s.evaluations == 0 || s.best_x.size() != job.optimizer.parameters.size()) {
    // Stopped before its first evaluation (cancelled, or the service stopping): there is no best
    // point to report (DA's Food is still its zero initial value, the others have none). Reading
    // gains from an empty best_x was undefined behaviour: UBSan found it when a service was
    // stopped right after a random-search job started.
    out["gains"] = nullptr;
    out["metrics"] = json::array();
  } else {
    const TuningProblem problem(job);
    const ControllerModel best = problem.controller_at(s.best_x);
    // The controller's gain matrices (its per-axis groups, diagonal) and the scalar parameters tuned.
    json gains = json::object();
    ControllerModel at = best, rotation = problem.rotation_at(s.best_x);
    ControllerModel* const rot = problem.platform() ? &rotation : nullptr;
    for (const GainGroup& g : controller_info(best.type).groups)
      if (g.per_axis) gains[g.name] = diagonal(axis_values(g, at, rot));
    for (std::size_t i = 0; i < job.optimizer.parameters.size(); ++i) {
      const TunedParameter& t = job.optimizer.parameters[i];
      if (!t.group->per_axis) gains[t.name] = s.best_x[i];
    }
    out["gains"] = gains;
    out["best_controller"] = controller_at(job, problem, s.best_x);
    out["metrics"] = metrics_at(job, problem, s.best_x);
    // A tuned parameter that ends on its bound (within 1e-6 of the box's width) is a finding: the
    // optimum may lie outside the box the user gave.
    json at_bounds = json::array();
    for (std::size_t i = 0; i < job.optimizer.parameters.size(); ++i) {
      const TunedParameter& t = job.optimizer.parameters[i];
      const double tol = 1e-6 * (t.upper - t.lower), x = s.best_x[i];
      if (x - t.lower <= tol) at_bounds.push_back({{"parameter", t.name}, {"bound", "lower"}, {"value", x}});
      else if (t.upper - x <= tol) at_bounds.push_back({{"parameter", t.name}, {"bound", "upper"}, {"value", x}});
    }
    out["at_bounds"] = at_bounds;
  }
  out["convergence"] = convergence_json(s.convergence);
  return out;
}

json run_optimize(const JobDocument& job, const OptimizeHooks& hooks, opt::Summary* summary_out) {
  const json checks = run_checks(job);  // before the budget is spent: under "error" this throws
  const auto problem = make_problem(job);
  const auto algorithm = opt::make_algorithm(*problem, job.optimizer.algorithm_options());
  if (hooks.resume) algorithm->restore(*hooks.resume);
  opt::RunControl control = hooks.control;
  if (hooks.checkpoint && algorithm->checkpoints()) {
    control.on_iteration = [&](const opt::ConvergencePoint& p) {
      if (hooks.control.on_iteration) hooks.control.on_iteration(p);
      hooks.checkpoint(algorithm->state());
    };
  }
  opt::Summary summary;
  Execution execution;
  opt::RemoteEvaluator* const remote = hooks.broker ? hooks.broker->remote() : hooks.remote;
  const opt::Publication published(remote, *problem, problem_description(job));
  const auto ranks_before = remote ? remote->rank_work() : std::vector<opt::RankWork>{};
  if (hooks.broker) {
    // On a shared broker: per_thread is what its threads did while this run was live (other jobs'
    // chunks included), lanes are this run's own.
    opt::EvaluationBroker::Account lanes;
    const auto before = hooks.broker->thread_work();
    {
      opt::EvaluationBroker::Client client(*hooks.broker, control.cancel, &lanes, problem.get());
      summary = algorithm->run(client, control);
    }
    execution.threads = hooks.broker->threads();
    execution.per_thread = thread_work_since(*hooks.broker, before);
    execution.lanes = lanes.counts();
  } else {
    opt::BatchEvaluator evaluator(job.optimizer.threads, remote);
    summary = algorithm->run(evaluator, control);
    execution.threads = evaluator.threads();
    execution.per_thread = evaluator.thread_work();
  }
  execution.per_rank = per_rank_since(remote, ranks_before, execution.threads, execution.per_thread);
  if (summary_out) *summary_out = summary;
  json out = optimize_json(job, summary, execution);
  out["checks"] = checks;
  return out;
}

}  // namespace cdpr
