#include "optimizer/tracker.hpp"

#include <cmath>
#include <limits>
#include <string>

namespace cdpr::opt {

Tracker::Tracker(const Problem& problem, BatchEvaluator& evaluator, long long budget, const StopOptions& stop,
                 const RunControl& control, long long record_every)
    : problem_(problem), evaluator_(evaluator), budget_(budget), stop_(stop), control_(control),
      record_every_(std::max(1LL, record_every)), next_record_(record_every_),
      best_cost_(std::numeric_limits<double>::infinity()), start_(std::chrono::steady_clock::now()) {
  if (budget_ < 1) throw std::invalid_argument("budget: expected at least one evaluation");
}

double Tracker::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Tracker::record() {
  curve_.push_back(ConvergencePoint{static_cast<int>(curve_.size()) + 1, evaluations_, best_cost_, elapsed()});
  if (control_.on_iteration) control_.on_iteration(curve_.back());
}

void Tracker::evaluate(std::span<const double> xs, std::span<double> costs) {
  if (control_.cancel && control_.cancel->load()) throw StopRun{Termination::cancelled};
  if (stop_.max_seconds && elapsed() >= *stop_.max_seconds) throw StopRun{Termination::max_seconds};
  const int d = problem_.dimension();
  const long long asked = static_cast<long long>(costs.size());
  const long long allowed = std::min(asked, remaining());
  if (allowed > 0) {
    evaluator_.evaluate(problem_, xs.first(static_cast<std::size_t>(allowed * d)), costs.first(static_cast<std::size_t>(allowed)));
    for (long long i = 0; i < allowed; ++i) {
      const double c = costs[static_cast<std::size_t>(i)];
      if (std::isnan(c)) throw std::runtime_error("the problem returned NaN (evaluation " + std::to_string(evaluations_ + i + 1) + ")");
      if (c < best_cost_) {
        best_cost_ = c;
        best_x_.assign(xs.begin() + i * d, xs.begin() + (i + 1) * d);
      }
    }
    evaluations_ += allowed;
    while (evaluations_ >= next_record_) {
      record();
      next_record_ += record_every_;
    }
  }
  if (allowed < asked) throw StopRun{Termination::max_evaluations};
  if (stop_.target_cost && best_cost_ <= *stop_.target_cost) throw StopRun{Termination::target_cost};
}

double Tracker::evaluate_one(std::span<const double> x) {
  double cost = 0;
  evaluate(x, std::span<double>(&cost, 1));
  return cost;
}

Summary Tracker::summary(Termination termination, const std::string& algorithm) {
  if (curve_.empty() || curve_.back().evaluations != evaluations_) record();
  Summary s;
  s.best_x = best_x_;
  s.best_cost = best_cost_;
  s.evaluations = evaluations_;
  s.iterations = static_cast<int>(curve_.size());
  s.wall_s = elapsed();
  s.termination = termination;
  s.convergence = curve_;
  s.message = algorithm + " stopped (" + to_string(termination) + ") after " + std::to_string(evaluations_) + " evaluations";
  return s;
}

}  // namespace cdpr::opt
