#include "optimizer/test_functions.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>

namespace cdpr::opt {

const std::vector<std::pair<std::string, TestFunction>>& test_function_names() {
  static const std::vector<std::pair<std::string, TestFunction>> names = {
      {"sphere", TestFunction::sphere},           {"schwefel_2_22", TestFunction::schwefel_2_22},
      {"schwefel_1_2", TestFunction::schwefel_1_2}, {"schwefel_2_21", TestFunction::schwefel_2_21},
      {"rosenbrock", TestFunction::rosenbrock},   {"step", TestFunction::step},
      {"quartic", TestFunction::quartic},         {"schwefel", TestFunction::schwefel},
      {"rastrigin", TestFunction::rastrigin},     {"ackley", TestFunction::ackley},
      {"griewank", TestFunction::griewank},       {"penalized_1", TestFunction::penalized_1},
      {"penalized_2", TestFunction::penalized_2}};
  return names;
}

std::pair<double, double> default_bounds(TestFunction f) {
  switch (f) {
    case TestFunction::sphere: case TestFunction::schwefel_1_2: case TestFunction::schwefel_2_21:
    case TestFunction::step: return {-100, 100};
    case TestFunction::schwefel_2_22: return {-10, 10};
    case TestFunction::rosenbrock: return {-30, 30};
    case TestFunction::quartic: return {-1.28, 1.28};
    case TestFunction::schwefel: return {-500, 500};
    case TestFunction::rastrigin: return {-5.12, 5.12};
    case TestFunction::ackley: return {-32, 32};
    case TestFunction::griewank: return {-600, 600};
    case TestFunction::penalized_1: case TestFunction::penalized_2: return {-50, 50};
  }
  return {-100, 100};
}

double optimum_value(TestFunction f, int dim) { return f == TestFunction::schwefel ? -418.9828872724338 * dim : 0.0; }

double optimum_coordinate(TestFunction f) {
  switch (f) {
    case TestFunction::rosenbrock: case TestFunction::penalized_2: return 1.0;
    case TestFunction::penalized_1: return -1.0;
    case TestFunction::schwefel: return 420.9687462275036;
    default: return 0.0;
  }
}

std::optional<OptionError> shift_error(TestFunction f, std::span<const double> shift, double lb, double ub) {
  // (Messages appended piece by piece: GCC 12 misreads "…" + std::to_string as an overflow.)
  const auto text = [](double v) { return std::to_string(v); };
  const bool one = std::adjacent_find(shift.begin(), shift.end(), std::not_equal_to<>()) == shift.end();
  for (std::size_t i = 0; i < shift.size(); ++i) {
    std::string field = "shift";
    if (!one) field.append("[").append(std::to_string(i)).append("]");
    const double at = optimum_coordinate(f) + shift[i];
    if (!(at >= lb && at <= ub)) {
      std::string m = "a shift that keeps the optimum (";
      m.append(text(optimum_coordinate(f))).append(" + shift) inside the bounds [").append(text(lb)).append(", ");
      return OptionError{field, m.append(text(ub)).append("], found ").append(text(shift[i]))};
    }
    if (f == TestFunction::schwefel && (lb - shift[i] < -500.0 || ub - shift[i] > 500.0)) {
      std::string m = "a shift with x - shift inside schwefel's domain [-500, 500] for every x in the bounds (beyond "
                      "it the function falls below its optimum, -418.98 per dimension): with shift ";
      m.append(text(shift[i])).append(", bounds within [").append(text(-500.0 + shift[i])).append(", ");
      return OptionError{field, m.append(text(500.0 + shift[i])).append("]")};
    }
  }
  return std::nullopt;
}

namespace {

// u(x, a, k, m) of the penalized functions.
double penalty(double x, double a, double k, double m) {
  if (x > a) return k * std::pow(x - a, m);
  if (x < -a) return k * std::pow(-x - a, m);
  return 0.0;
}

double sq(double x) { return x * x; }

// A uniform [0, 1) from the point's bits and the seed (splitmix64 over the words).
double point_noise(std::span<const double> z, std::uint64_t seed) {
  std::uint64_t h = seed ^ 0x9e3779b97f4a7c15ULL;
  for (double v : z) {
    h ^= std::bit_cast<std::uint64_t>(v) + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
    h = (h ^ (h >> 30)) * 0xbf58476d1ce4e5b9ULL;
    h = (h ^ (h >> 27)) * 0x94d049bb133111ebULL;
    h ^= h >> 31;
  }
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

}  // namespace

double FunctionProblem::unshifted(TestFunction f, std::span<const double> z, std::uint64_t noise_seed) {
  const int n = static_cast<int>(z.size());
  double sum = 0.0;
  switch (f) {
    case TestFunction::sphere:
      for (double v : z) sum += v * v;
      return sum;
    case TestFunction::schwefel_2_22: {
      double prod = 1.0;
      for (double v : z) sum += std::abs(v), prod *= std::abs(v);
      return sum + prod;
    }
    case TestFunction::schwefel_1_2: {
      double partial = 0.0;
      for (double v : z) partial += v, sum += partial * partial;
      return sum;
    }
    case TestFunction::schwefel_2_21: {
      double m = 0.0;
      for (double v : z) m = std::max(m, std::abs(v));
      return m;
    }
    case TestFunction::rosenbrock:
      for (int i = 0; i + 1 < n; ++i) sum += 100 * sq(z[i + 1] - z[i] * z[i]) + sq(z[i] - 1);
      return sum;
    case TestFunction::step:
      for (double v : z) sum += sq(std::floor(v + 0.5));
      return sum;
    case TestFunction::quartic:
      for (int i = 0; i < n; ++i) sum += (i + 1) * std::pow(z[i], 4);
      return sum + point_noise(z, noise_seed);
    case TestFunction::schwefel:
      for (double v : z) sum += -v * std::sin(std::sqrt(std::abs(v)));
      return sum;
    case TestFunction::rastrigin:
      for (double v : z) sum += v * v - 10 * std::cos(2 * M_PI * v) + 10;
      return sum;
    case TestFunction::ackley: {
      double s2 = 0.0, sc = 0.0;
      for (double v : z) s2 += v * v, sc += std::cos(2 * M_PI * v);
      return -20 * std::exp(-0.2 * std::sqrt(s2 / n)) - std::exp(sc / n) + 20 + M_E;
    }
    case TestFunction::griewank: {
      double prod = 1.0;
      for (int i = 0; i < n; ++i) sum += z[i] * z[i] / 4000, prod *= std::cos(z[i] / std::sqrt(i + 1.0));
      return sum - prod + 1;
    }
    case TestFunction::penalized_1: {
      auto y = [&](int i) { return 1 + (z[i] + 1) / 4; };
      sum = 10 * sq(std::sin(M_PI * y(0)));
      for (int i = 0; i + 1 < n; ++i) sum += sq(y(i) - 1) * (1 + 10 * sq(std::sin(M_PI * y(i + 1))));
      sum += sq(y(n - 1) - 1);
      double u = 0.0;
      for (double v : z) u += penalty(v, 10, 100, 4);
      return M_PI / n * sum + u;
    }
    case TestFunction::penalized_2: {
      sum = sq(std::sin(3 * M_PI * z[0]));
      for (int i = 0; i + 1 < n; ++i) sum += sq(z[i] - 1) * (1 + sq(std::sin(3 * M_PI * z[i + 1])));
      sum += sq(z[n - 1] - 1) * (1 + sq(std::sin(2 * M_PI * z[n - 1])));
      double u = 0.0;
      for (double v : z) u += penalty(v, 5, 100, 4);
      return 0.1 * sum + u;
    }
  }
  return sum;
}

FunctionProblem::FunctionProblem(TestFunction f, int dim, std::vector<double> shift, double lb, double ub,
                                 std::uint64_t seed)
    : f_(f), dim_(dim), shift_(std::move(shift)), lb_(lb), ub_(ub), seed_(seed) {
  if (dim_ < 1) throw std::invalid_argument("dim: expected an integer >= 1");
  if (shift_.empty()) shift_.assign(dim_, 0.0);
  if (static_cast<int>(shift_.size()) != dim_) throw std::invalid_argument("shift: expected dim values");
}

double FunctionProblem::evaluate_term(std::span<const double> x, int) const {
  double z[64];
  std::vector<double> big;
  double* p = z;
  if (dim_ > 64) big.resize(dim_), p = big.data();
  for (int i = 0; i < dim_; ++i) p[i] = x[i] - shift_[i];
  return unshifted(f_, std::span<const double>(p, dim_), seed_);
}

}  // namespace cdpr::opt
