// COCO's bbob suite (optimizer/bbob.hpp) against the values COCO itself published for it, and the
// properties every instance must have.
#include "optimizer/bbob.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using cdpr::opt::BbobFunction;

struct CocoValue {
  int function, instance, dimension;
  double value;
  std::vector<double> x;
};

// tests/optimizer/data/bbob_coco_values.csv: points and values from COCO's regression data (its
// first line names the source).
std::vector<CocoValue> coco_values() {
  std::ifstream in(CDPR_BBOB_COCO_VALUES);
  std::vector<CocoValue> rows;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    std::stringstream cells(line);
    std::string f, i, d, v, x;
    std::getline(cells, f, ','), std::getline(cells, i, ','), std::getline(cells, d, ','), std::getline(cells, v, ',');
    std::getline(cells, x);
    CocoValue r{std::stoi(f), std::stoi(i), std::stoi(d), std::stod(v), {}};
    std::stringstream xs(x);
    for (double c; xs >> c;) r.x.push_back(c);
    rows.push_back(std::move(r));
  }
  return rows;
}

// COCO's own comparison (code-experiments/test/regression-test/test_suites.py): equal within 1e-9, or
// of the same sign within 2e-9 relative, or both beyond 1e21.
bool coco_equal(double x, double y) {
  const double ax = std::abs(x), ay = std::abs(y);
  return std::abs(x - y) < 1e-9 || (x * y > 0 && std::abs(x - y) / (ax + ay) < 2e-9) || (x * y > 0 && ax > 1e21 && ay > 1e21);
}

TEST(Bbob, EveryFunctionGivesCocosPublishedValuesOnEveryDimension) {
  const std::vector<CocoValue> rows = coco_values();
  ASSERT_GE(rows.size(), 144u) << "the data file: " << CDPR_BBOB_COCO_VALUES;
  std::map<int, int> per_function, dims_seen;
  for (const CocoValue& r : rows) {
    ASSERT_EQ(static_cast<int>(r.x.size()), r.dimension);
    const BbobFunction f(r.function, r.instance, r.dimension);
    const double ours = f(r.x);
    EXPECT_TRUE(coco_equal(ours, r.value)) << std::setprecision(17) << "f" << r.function << " instance " << r.instance << " in " << r.dimension
                                           << "-D: ours " << ours << ", COCO's " << r.value;
    ++per_function[r.function];
    dims_seen[r.dimension] = 1;
  }
  for (int f = 1; f <= cdpr::opt::kBbobFunctions; ++f) EXPECT_GE(per_function[f], 6) << "f" << f << " has too few values";
  EXPECT_GE(dims_seen.size(), 5u) << "the values cover too few dimensions";
}

// f(x_opt) = f_opt, and no point of the box is below it (random points, and points near the optimum).
TEST(Bbob, TheOptimumIsWhereItIsSaidToBeAndNothingIsBelowIt) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> box(-5.0, 5.0), near(-1e-3, 1e-3);
  for (int fn = 1; fn <= cdpr::opt::kBbobFunctions; ++fn)
    for (int dim : {2, 3, 5, 10, 20, 40})
      for (int instance : {1, 2, 15}) {
        const BbobFunction f(fn, instance, dim);
        const std::vector<double>& xopt = f.optimum();
        ASSERT_EQ(static_cast<int>(xopt.size()), dim);
        const double fopt = f.optimum_value();
        EXPECT_NEAR(f(xopt), fopt, 1e-8 * std::max(1.0, std::abs(fopt))) << "f" << fn << " i" << instance << " " << dim << "-D";
        EXPECT_LE(std::abs(fopt), 1000.0);  // COCO's f_opt is clamped to [−1000, 1000], rounded to 0.01
        EXPECT_EQ(std::round(fopt * 100) / 100, fopt);
        std::vector<double> x(static_cast<std::size_t>(dim));
        for (int k = 0; k < 20; ++k) {
          for (int j = 0; j < dim; ++j) x[j] = box(rng);
          EXPECT_GE(f(x), fopt - 1e-8) << "f" << fn << " i" << instance << " " << dim << "-D";
          for (int j = 0; j < dim; ++j) x[j] = std::clamp(xopt[j] + near(rng), -5.0, 5.0);
          EXPECT_GE(f(x), fopt - 1e-8) << "f" << fn << " i" << instance << " " << dim << "-D, near the optimum";
        }
      }
}

TEST(Bbob, InstancesDifferAndTheSameInstanceIsTheSameFunction) {
  const std::vector<double> x = {0.5, -1.25, 2.0, 3.5, -4.0};
  for (int fn = 1; fn <= cdpr::opt::kBbobFunctions; ++fn) {
    const BbobFunction a(fn, 1, 5), b(fn, 2, 5), a2(fn, 1, 5);
    EXPECT_EQ(a(x), a2(x)) << "f" << fn;
    EXPECT_NE(a.optimum_value(), b.optimum_value()) << "f" << fn;  // instances 1 and 2 of every function differ
  }
}

TEST(Bbob, ConstructionRefusesWhatCocoDoesNotDefine) {
  EXPECT_THROW(BbobFunction(0, 1, 5), std::invalid_argument);
  EXPECT_THROW(BbobFunction(25, 1, 5), std::invalid_argument);
  EXPECT_THROW(BbobFunction(1, 0, 5), std::invalid_argument);
  EXPECT_THROW(BbobFunction(1, 1, 1), std::invalid_argument);
  EXPECT_THROW(BbobFunction(1, 1, cdpr::opt::kBbobMaxDimension + 1), std::invalid_argument);
  EXPECT_EQ(std::string(cdpr::opt::bbob_function_names()[0]), "sphere");
  EXPECT_EQ(std::string(cdpr::opt::bbob_function_names()[23]), "lunacek_bi_rastrigin");
}

}  // namespace
