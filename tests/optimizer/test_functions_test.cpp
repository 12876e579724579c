#include "optimizer/test_functions.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace cdpr::opt {
namespace {

double at(TestFunction f, std::vector<double> z) { return FunctionProblem::unshifted(f, z, 1); }

TEST(TestFunctions, OptimaAndKnownValues) {
  const std::vector<double> zero(10, 0.0), one(10, 1.0), minus_one(10, -1.0);
  for (TestFunction f : {TestFunction::sphere, TestFunction::schwefel_2_22, TestFunction::schwefel_1_2,
                         TestFunction::schwefel_2_21, TestFunction::step, TestFunction::rastrigin,
                         TestFunction::griewank})
    EXPECT_NEAR(at(f, zero), 0.0, 1e-15) << static_cast<int>(f);
  EXPECT_NEAR(at(TestFunction::ackley, zero), 0.0, 1e-14);
  EXPECT_NEAR(at(TestFunction::rosenbrock, one), 0.0, 1e-15);
  EXPECT_NEAR(at(TestFunction::penalized_1, minus_one), 0.0, 1e-15);
  EXPECT_NEAR(at(TestFunction::penalized_2, one), 0.0, 1e-15);
  EXPECT_NEAR(at(TestFunction::schwefel, std::vector<double>(10, 420.968746)), optimum_value(TestFunction::schwefel, 10),
              1e-6);
  // Hand-computed points.
  EXPECT_NEAR(at(TestFunction::rastrigin, one), 10.0, 1e-12);       // 1 − 10 cos 2π + 10 per dim
  EXPECT_DOUBLE_EQ(at(TestFunction::schwefel_1_2, {1, 2, 3}), 1 + 9 + 36);
  EXPECT_DOUBLE_EQ(at(TestFunction::schwefel_2_22, {1, -2, 3}), 6 + 6);
  EXPECT_DOUBLE_EQ(at(TestFunction::schwefel_2_21, {1, -7, 3}), 7);
  EXPECT_DOUBLE_EQ(at(TestFunction::step, {0.4, 0.6, -1.6}), 0 + 1 + 4);
  EXPECT_DOUBLE_EQ(at(TestFunction::rosenbrock, {0, 0}), 1.0);
  EXPECT_NEAR(at(TestFunction::penalized_1, {11, -1}), 100.0 + M_PI / 2 * (10 * std::pow(std::sin(M_PI * 4), 2) + 9 * 1 + 0),
              1e-9);
}

TEST(TestFunctions, ShiftMovesTheOptimum) {
  FunctionProblem sphere(TestFunction::sphere, 3, {1, 2, 3}, -100, 100);
  EXPECT_EQ(sphere.evaluate_term(std::vector<double>{1, 2, 3}, 0), 0.0);
  FunctionProblem rosen(TestFunction::rosenbrock, 4, std::vector<double>(4, 2.0), -30, 30);
  EXPECT_EQ(rosen.evaluate_term(std::vector<double>(4, 3.0), 0), 0.0);  // 1 + shift
}

// The optimum each function is said to have (optimum_coordinate, optimum_value) is where it is: the
// shift rule below rests on it.
TEST(TestFunctions, EachOptimumCoordinateGivesTheOptimumValue) {
  for (const auto& [name, f] : test_function_names()) {
    if (f == TestFunction::quartic) continue;  // its value is the point's noise
    for (int dim : {2, 5, 10}) {
      const std::vector<double> z(dim, optimum_coordinate(f));
      EXPECT_NEAR(FunctionProblem::unshifted(f, z, 1), optimum_value(f, dim), 1e-9 * dim) << name << " in " << dim << "-D";
    }
  }
}

// Issue 27, item 5: a shifted schwefel was evaluated outside [−500, 500], where it keeps falling (with
// shift −300, de reached −7 150.74 in 10-D against the reported optimum −4 189.83); and a shift may
// move any optimum out of the box. Both are refused, naming the coordinate.
TEST(TestFunctions, AShiftThatBreaksTheStatedOptimumIsRefused) {
  const std::vector<double> s300(10, -300.0);
  const auto e = shift_error(TestFunction::schwefel, s300, -500, 500);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->field, "shift");
  EXPECT_NE(e->message.find("bounds within [-800.000000, 200.000000]"), std::string::npos) << e->message;
  EXPECT_FALSE(shift_error(TestFunction::schwefel, s300, -500, 200).has_value());  // inside its domain: fine
  // And what the refusal protects: over [−500, 200] the shifted function never goes below its optimum.
  FunctionProblem shifted(TestFunction::schwefel, 10, s300, -500, 200);
  for (double x = -500; x <= 200; x += 0.5)
    EXPECT_GE(shifted.evaluate_term(std::vector<double>(10, x), 0), optimum_value(TestFunction::schwefel, 10) - 1e-9);
  const std::vector<double> sphere_shift = {0, 150, 0};
  const auto out = shift_error(TestFunction::sphere, sphere_shift, -100, 100);
  ASSERT_TRUE(out.has_value());
  EXPECT_EQ(out->field, "shift[1]");
  EXPECT_FALSE(shift_error(TestFunction::rosenbrock, std::vector<double>(4, 6.0), -30, 30).has_value());
  EXPECT_TRUE(shift_error(TestFunction::rosenbrock, std::vector<double>(4, 29.5), -30, 30).has_value());  // 1 + 29.5 > 30
}

TEST(TestFunctions, QuarticNoiseIsAFunctionOfThePoint) {
  FunctionProblem q(TestFunction::quartic, 4, {}, -1.28, 1.28, 9);
  const std::vector<double> x = {0.1, 0.2, 0.3, 0.4}, y = {0.1, 0.2, 0.3, 0.41};
  const double a = q.evaluate_term(x, 0), b = q.evaluate_term(x, 0);
  EXPECT_EQ(a, b);
  const double clean = 0.1 * 0.1 * 0.1 * 0.1 + 2 * std::pow(0.2, 4) + 3 * std::pow(0.3, 4) + 4 * std::pow(0.4, 4);
  EXPECT_GE(a - clean, 0.0);
  EXPECT_LT(a - clean, 1.0);
  EXPECT_NE(q.evaluate_term(y, 0) - (clean - 4 * std::pow(0.4, 4) + 4 * std::pow(0.41, 4)), a - clean);
}

}  // namespace
}  // namespace cdpr::opt
