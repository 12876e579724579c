#pragma once
// COCO's noiseless BBOB suite (Hansen, Finck, Ros, Auger 2009, "Real-Parameter Black-Box Optimization
// Benchmarking 2009: Noiseless Functions Definitions"; COCO, github.com/numbbo/coco, suite "bbob"):
// 24 functions f1..f24, each with instances i = 1, 2, … that move the optimum x_opt, rotate the
// search space and shift the value by f_opt. Written here from those definitions and COCO's instance
// generation (its 2009 pseudo-random generator, x_opt, f_opt and rotations), so that the value at any
// point is COCO's own, f_opt included (tests/optimizer/bbob_test.cpp checks it against values COCO
// published). The search box is [−5, 5]^d, as COCO's.
//
// Model data only: an instance's constants are computed once in the constructor; evaluate() is const,
// allocates nothing for d ≤ kBbobMaxDimension and is safe to call from many threads.
#include <array>
#include <span>
#include <string>
#include <vector>

#include "optimizer/problem.hpp"

namespace cdpr::opt {

inline constexpr int kBbobFunctions = 24;
/// COCO's largest bbob dimension; its 2009 rotation generator holds d² < 2000 values.
inline constexpr int kBbobMaxDimension = 40;

/// COCO's short names of f1..f24 ("sphere", "ellipsoid", "rastrigin", "bueche_rastrigin", "linear_slope",
/// "attractive_sector", "step_ellipsoid", "rosenbrock", "rosenbrock_rotated", "ellipsoid_rotated",
/// "discus", "bent_cigar", "sharp_ridge", "different_powers", "rastrigin_rotated", "weierstrass",
/// "schaffers_f7", "schaffers_f7_ill", "griewank_rosenbrock", "schwefel", "gallagher_101",
/// "gallagher_21", "katsuura", "lunacek_bi_rastrigin"); index 0 is f1.
const std::array<const char*, kBbobFunctions>& bbob_function_names();

/// One instance of one bbob function in dimension d: f(x) as COCO computes it, f_opt included.
class BbobFunction {
 public:
  /// function 1..24, instance ≥ 1, dimension 2..kBbobMaxDimension; std::invalid_argument otherwise.
  BbobFunction(int function, int instance, int dimension);

  int function() const { return function_; }
  int instance() const { return instance_; }
  int dimension() const { return dim_; }
  /// f_opt: the value at the optimum (COCO's best_value).
  double optimum_value() const { return fopt_; }
  /// x_opt: where f = f_opt (for f5, the corner the linear slope falls toward).
  const std::vector<double>& optimum() const { return xopt_best_; }

  /// f(x), x of dimension() values.
  double operator()(std::span<const double> x) const;

 private:
  int function_, instance_, dim_;
  double fopt_ = 0;
  std::vector<double> xopt_;       // the shift the function applies (COCO's x_opt, per function)
  std::vector<double> xopt_best_;  // the optimum as reported (equal to xopt_ except where a function scales it)
  std::vector<double> R_, Q_;      // d × d rotations, row-major: R from seed rseed + 10⁶, Q from rseed (COCO's rot1, rot2)
  std::vector<double> M_;          // a composed d × d matrix (e.g. R Λ Q), row-major
  std::vector<double> lambda_;     // per-coordinate constants (a diagonal Λ^α, weights, signs, exponents)
  std::vector<double> aux_;        // further constants (a second per-coordinate vector; Gallagher's peaks)

  // bbob.cpp: f_F is Definition<F>, its set-up of the constants above and its evaluation side by side;
  // entry(F) is its row (name, set-up, evaluate) of the one table that the constructor, operator() and
  // bbob_function_names() read.
  template <int F>
  struct Definition;
  struct Entry;
  static const Entry& entry(int function);  // function 1..kBbobFunctions
  friend const std::array<const char*, kBbobFunctions>& bbob_function_names();
};

/// A bbob instance as an optimizer's problem: the box [−5, 5]^d and f itself as the cost.
class BbobProblem final : public Problem {
 public:
  BbobProblem(int function, int instance, int dimension) : f_(function, instance, dimension) {}
  int dimension() const override { return f_.dimension(); }
  std::vector<double> lower_bounds() const override { return std::vector<double>(f_.dimension(), -5.0); }
  std::vector<double> upper_bounds() const override { return std::vector<double>(f_.dimension(), 5.0); }
  double evaluate_term(std::span<const double> x, int) const override { return f_(x); }
  const BbobFunction& function() const { return f_; }

 private:
  BbobFunction f_;
};

}  // namespace cdpr::opt
