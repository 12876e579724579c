#pragma once
// The one adapter between a job document and the optimizer's Problem: a candidate x sets the
// controller parameters named in optimizer.parameters; its cost is the document's metric per
// scenario (model.md §6, diverged rollouts at their finite penalty), aggregated over scenarios.
#include <memory>

#include "job/job_document.hpp"
#include "optimizer/problem.hpp"

namespace cdpr {

class TuningProblem : public opt::Problem {
 public:
  explicit TuningProblem(const JobDocument& job);

  int dimension() const override { return static_cast<int>(parameters_.size()); }
  std::vector<double> lower_bounds() const override;
  std::vector<double> upper_bounds() const override;
  int terms() const override { return static_cast<int>(scenarios_.size()); }
  /// One rollout of scenario `term` with the candidate's gains. Allocates nothing.
  double evaluate_term(std::span<const double> x, int term) const override;
  double combine(std::span<const double> costs) const override { return aggregate_costs(costs, cost_.aggregate); }

  /// The controller with the candidate's gains.
  ControllerModel controller_at(std::span<const double> x) const;

 private:
  RolloutModel model_;
  ControllerModel controller_;
  std::vector<Scenario> scenarios_;
  CostOptions cost_;
  std::vector<TunedParameter> parameters_;
};

/// The problem a document describes: its test function, or the tuning problem.
std::unique_ptr<opt::Problem> make_problem(const JobDocument& job);

}  // namespace cdpr
