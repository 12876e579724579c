#include "controller/exp_series.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "optimizer/random.hpp"

namespace cdpr {
namespace {

// exp_series against the C library's exp: within 2 ulp over the whole clamped range.
TEST(ExpSeries, WithinTwoUlpOfStdExp) {
  opt::Random rng(5);
  double worst = 0;
  for (int i = 0; i < 200000; ++i) {
    const double x = i < 1000 ? -708.0 + 1416.0 * i / 999.0 : rng.uniform(-708.0, 708.0);
    const double ref = std::exp(x), got = exp_series(x);
    const double ulp = std::nextafter(ref, INFINITY) - ref;
    worst = std::max(worst, std::abs(got - ref) / ulp);
  }
  for (double x : {0.0, 1.0, -1.0, 0.5 * M_LN2, -0.5 * M_LN2, 1e-300, -1e-300, 700.0, -700.0}) {
    const double ref = std::exp(x);
    EXPECT_LE(std::abs(exp_series(x) - ref), 2 * (std::nextafter(ref, INFINITY) - ref)) << x;
  }
  EXPECT_LE(worst, 2.0);
  EXPECT_EQ(exp_series(0.0), 1.0);
  EXPECT_EQ(exp_series(-1000.0), exp_series(-708.0));  // clamped, never 0 or denormal
}

}  // namespace
}  // namespace cdpr
