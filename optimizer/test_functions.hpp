#pragma once
// The DA paper's benchmark functions TF1–TF13 (Mirjalili 2016, Table 1 and its Get_Functions_details),
// shifted: f is evaluated at x − shift, so the optimum moves by `shift`.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "optimizer/problem.hpp"
#include "optimizer/run.hpp"

namespace cdpr::opt {

enum class TestFunction {
  sphere, schwefel_2_22, schwefel_1_2, schwefel_2_21, rosenbrock, step, quartic,
  schwefel, rastrigin, ackley, griewank, penalized_1, penalized_2,
};

/// Name ↔ function, in TF1..TF13 order.
const std::vector<std::pair<std::string, TestFunction>>& test_function_names();

/// The DA paper's default search range [lb, ub] (every dimension).
std::pair<double, double> default_bounds(TestFunction f);

/// The value at the (shifted) optimum: 0 for all but schwefel (−418.9829·dim).
double optimum_value(TestFunction f, int dim);

/// Each coordinate of the unshifted optimum z*: 0, but 1 (rosenbrock, penalized_2), −1 (penalized_1)
/// and 420.9687 (schwefel). The shifted optimum is z* + shift.
double optimum_coordinate(TestFunction f);

/// Whether `shift` keeps the function what optimum_value says on the box [lb, ub]^dim: the shifted
/// optimum z* + shift_i inside [lb, ub] for every i, and, for schwefel, x − shift inside its domain
/// [−500, 500] wherever x is in the box (beyond it Σ −z sin √|z| keeps falling, below the stated
/// optimum). The first coordinate that breaks it, as field "shift" or "shift[i]" and a message.
std::optional<OptionError> shift_error(TestFunction f, std::span<const double> shift, double lb, double ub);

class FunctionProblem : public Problem {
 public:
  /// shift: dim values (or empty = no shift). quartic's noise is a hash of (seed, x): the same point
  /// always gets the same noise, whatever the order or thread of evaluation.
  FunctionProblem(TestFunction f, int dim, std::vector<double> shift, double lb, double ub, std::uint64_t seed = 1);

  int dimension() const override { return dim_; }
  std::vector<double> lower_bounds() const override { return std::vector<double>(dim_, lb_); }
  std::vector<double> upper_bounds() const override { return std::vector<double>(dim_, ub_); }
  double evaluate_term(std::span<const double> x, int term) const override;

  /// f at x (no shift applied): the unshifted definitions.
  static double unshifted(TestFunction f, std::span<const double> z, std::uint64_t noise_seed);

 private:
  TestFunction f_;
  int dim_;
  std::vector<double> shift_;
  double lb_, ub_;
  std::uint64_t seed_;
};

}  // namespace cdpr::opt
