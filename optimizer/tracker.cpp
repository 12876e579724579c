#include "optimizer/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace cdpr::opt {

Tracker::Tracker(const Problem& problem, Evaluator& evaluator, long long budget, const StopOptions& stop,
                 const RunControl& control, long long record_every, TrackerStart start)
    : problem_(problem), evaluator_(evaluator), budget_(budget), stop_(stop), control_(control),
      record_every_(std::max(1LL, record_every)), next_record_(start.evaluations + record_every_),
      evaluations_(start.evaluations), early_stopped_(start.early_stopped), best_x_(std::move(start.best_x)), best_cost_(start.best_cost),
      curve_(std::move(start.curve)), start_(std::chrono::steady_clock::now()), elapsed_before_(start.elapsed_s) {
  if (budget_ < 1) throw std::invalid_argument("budget: expected at least one evaluation");
}

double Tracker::elapsed() const {
  return elapsed_before_ + std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

std::optional<Termination> Tracker::should_stop(long long next_batch) const {
  if (stop_.target_cost && best_cost_ <= *stop_.target_cost) return Termination::target_cost;
  if (remaining() < next_batch) return Termination::max_evaluations;
  if (stop_.max_seconds && elapsed() >= *stop_.max_seconds) return Termination::max_seconds;
  if (control_.cancel && control_.cancel->load()) return Termination::cancelled;
  return std::nullopt;
}

// NaN first, for the whole batch: a failed batch leaves the counts and the best as they were.
void Tracker::count(std::span<const double> xs, std::span<const double> costs, std::span<const char> stopped) {
  const int d = problem_.dimension();
  for (std::size_t i = 0; i < costs.size(); ++i)
    if (std::isnan(costs[i]))
      throw std::runtime_error("the problem returned NaN (evaluation " + std::to_string(evaluations_ + static_cast<long long>(i) + 1) + ")");
  for (std::size_t i = 0; i < costs.size(); ++i)
    if (costs[i] < best_cost_) {
      best_cost_ = costs[i];
      best_x_.assign(xs.begin() + static_cast<std::ptrdiff_t>(i * d), xs.begin() + static_cast<std::ptrdiff_t>((i + 1) * d));
      if (control_.record_improvements) improvements_.push_back({evaluations_ + static_cast<long long>(i) + 1, costs[i]});
    }
  evaluations_ += static_cast<long long>(costs.size());
  early_stopped_ += std::count(stopped.begin(), stopped.end(), char{1});
  if (control_.on_evaluated) control_.on_evaluated(xs, costs, stopped);
}

void Tracker::evaluate_batch(std::span<const double> xs, std::span<double> costs) {
  evaluator_.evaluate(problem_, xs, costs);
  count(xs, costs);
}

void Tracker::evaluate_batch(std::span<const double> xs, std::span<double> costs, std::span<const double> bounds) {
  if (!stop_.early_stop) return evaluate_batch(xs, costs);
  if (bounds.size() != costs.size()) throw std::invalid_argument("early stop: one bound a candidate");
  stopped_.assign(costs.size(), 0);
  evaluator_.evaluate_bounded(problem_, xs, bounds, costs, stopped_);
  count(xs, costs, stopped_);
}

const ConvergencePoint& Tracker::end_iteration(int iteration) {
  curve_.push_back(ConvergencePoint{iteration, evaluations_, best_cost_, elapsed()});
  if (control_.on_iteration) control_.on_iteration(curve_.back());
  return curve_.back();
}

void Tracker::record() {
  curve_.push_back(ConvergencePoint{static_cast<int>(curve_.size()) + 1, evaluations_, best_cost_, elapsed()});
  if (control_.on_iteration) control_.on_iteration(curve_.back());
}

void Tracker::evaluate(std::span<const double> xs, std::span<double> costs) { evaluate_stopping(xs, costs, 1); }

void Tracker::evaluate(std::span<const double> xs, std::span<double> costs, std::span<const double> bounds) {
  evaluate_stopping(xs, costs, 1, bounds);
}

void Tracker::evaluate_objectives(std::span<const double> xs, std::span<double> fs) {
  evaluate_stopping(xs, fs, problem_.objectives());
}

// The library-callback way (evaluate, evaluate_objectives): stop conditions first, then what the
// budget allows of the batch, a curve point every record_every evaluations, StopRun once it must stop.
void Tracker::evaluate_stopping(std::span<const double> xs, std::span<double> out, int M, std::span<const double> bounds) {
  if (control_.cancel && control_.cancel->load()) throw StopRun{Termination::cancelled};
  if (stop_.max_seconds && elapsed() >= *stop_.max_seconds) throw StopRun{Termination::max_seconds};
  const int d = problem_.dimension();
  const long long asked = static_cast<long long>(out.size()) / M;
  const long long allowed = std::min(asked, remaining());
  if (allowed > 0) {
    const auto x = xs.first(static_cast<std::size_t>(allowed * d));
    const auto f = out.first(static_cast<std::size_t>(allowed * M));
    if (M == 1 && !bounds.empty()) evaluate_batch(x, f, bounds.first(static_cast<std::size_t>(allowed)));
    else if (M == 1) evaluate_batch(x, f);
    else count_objectives(x, f, M);
    while (evaluations_ >= next_record_) {
      record();
      next_record_ += record_every_;
    }
  }
  if (allowed < asked) throw StopRun{Termination::max_evaluations};
  if (stop_.target_cost && best_cost_ <= *stop_.target_cost) throw StopRun{Termination::target_cost};
}

// a dominates b: no worse in every objective, better in one.
static bool dominates(std::span<const double> a, std::span<const double> b) {
  bool better = false;
  for (std::size_t j = 0; j < a.size(); ++j) {
    if (a[j] > b[j]) return false;
    better = better || a[j] < b[j];
  }
  return better;
}

void Tracker::archive(std::span<const double> x, std::span<const double> f) {
  for (const ParetoPoint& p : pareto_)
    if (dominates(p.f, f) || p.f == std::vector<double>(f.begin(), f.end())) return;
  std::erase_if(pareto_, [&](const ParetoPoint& p) { return dominates(f, p.f); });
  pareto_.push_back({std::vector<double>(x.begin(), x.end()), std::vector<double>(f.begin(), f.end())});
}

// A multi-objective batch: evaluated, NaN refused, the first objective as the cost, every point
// into the Pareto archive, counted.
void Tracker::count_objectives(std::span<const double> x, std::span<double> f, int M) {
  const int d = problem_.dimension();
  evaluator_.evaluate_objectives(problem_, x, f);
  for (double v : f)
    if (std::isnan(v)) throw std::runtime_error("the problem returned NaN (evaluation " + std::to_string(evaluations_ + 1) + "…)");
  const long long n = static_cast<long long>(f.size()) / M;
  for (long long i = 0; i < n; ++i) {
    const auto fi = f.subspan(static_cast<std::size_t>(i * M), static_cast<std::size_t>(M));
    const auto xi = x.subspan(static_cast<std::size_t>(i * d), static_cast<std::size_t>(d));
    if (fi[0] < best_cost_) {
      best_cost_ = fi[0], best_x_.assign(xi.begin(), xi.end());
      if (control_.record_improvements) improvements_.push_back({evaluations_ + i + 1, fi[0]});
    }
    archive(xi, fi);
  }
  evaluations_ += n;
  if (control_.on_evaluated) {
    std::vector<double> first(static_cast<std::size_t>(n));
    for (long long i = 0; i < n; ++i) first[static_cast<std::size_t>(i)] = f[static_cast<std::size_t>(i * M)];
    control_.on_evaluated(x, first, {});
  }
}

double Tracker::evaluate_one(std::span<const double> x) {
  double cost = 0;
  evaluate(x, std::span<double>(&cost, 1));
  return cost;
}

Summary Tracker::summary(Termination termination, const std::string& algorithm) {
  // A final point for evaluations since the last one (none for a run stopped before its first).
  if (evaluations_ > 0 && (curve_.empty() || curve_.back().evaluations != evaluations_)) record();
  Summary s;
  s.pareto = pareto_;
  std::sort(s.pareto.begin(), s.pareto.end(), [](const ParetoPoint& a, const ParetoPoint& b) { return a.f < b.f; });
  s.best_x = best_x_;
  s.best_cost = best_cost_;
  s.evaluations = evaluations_;
  s.early_stopped = early_stopped_;
  s.iterations = static_cast<int>(curve_.size());
  s.wall_s = elapsed();
  s.termination = termination;
  s.convergence = curve_;
  s.improvements = improvements_;
  s.message = algorithm + " stopped (" + to_string(termination) + ") after " + std::to_string(evaluations_) + " evaluations";
  return s;
}

}  // namespace cdpr::opt
