// model.md §8 effects, each against an independent truth: quantisation of a known ramp, the
// low-pass and motor-lag step responses in closed form, and the noise stream's statistics.
#include "plant/sensing.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace cdpr {
namespace {

TEST(Sensing, QuantisationOfARampRoundsHalfAwayFromZero) {
  const double q = 1e-4;
  for (int i = -2000; i <= 2000; ++i) {
    const double x = i * 0.37e-5;  // a ramp through many cells, both signs
    const double y = quantise(x, q);
    EXPECT_NEAR(y / q, std::round(y / q), 1e-9) << x;  // a multiple of q
    EXPECT_LE(std::abs(y - x), 0.5 * q * (1 + 1e-9)) << x;
  }
  EXPECT_EQ(quantise(0.5, 1.0), 1.0);  // ties away from zero, not to even
  EXPECT_EQ(quantise(-0.5, 1.0), -1.0);
  EXPECT_EQ(quantise(2.5, 1.0), 3.0);
  EXPECT_EQ(quantise(0.123, 0.0), 0.123);  // q = 0: no quantisation
}

// A unit step through V̂_k = V̂_{k−1} + α (1 − V̂_{k−1}), V̂_{−1} = 0, α = 1 − exp(−2π f_c Ts), is the
// sampled response of the continuous first-order filter: 1 − exp(−2π f_c (k + 1) Ts).
TEST(Sensing, LowPassStepResponseIsTheContinuousFilterSampled) {
  const double fc = 15.0, Ts = 1e-3, alpha = lowpass_alpha(fc, Ts);
  double y = 0.0;
  for (int k = 0; k < 200; ++k) {
    y = first_order_step(y, 1.0, alpha);
    EXPECT_NEAR(y, 1.0 - std::exp(-2 * M_PI * fc * (k + 1) * Ts), 1e-12) << k;
  }
}

// The motor lag (§8.5) with β = 1 − exp(−Ts/τ_m): a command step from T_h to T_c reaches
// T_c + (T_h − T_c)·exp(−(k + 1) Ts/τ_m) after k + 1 steps.
TEST(Sensing, MotorLagStepResponseIsExponential) {
  const double tau = 0.02, Ts = 1e-3, beta = 1.0 - std::exp(-Ts / tau), Th = 30.0, Tc = 80.0;
  double Ta = Th;
  for (int k = 0; k < 300; ++k) {
    Ta = first_order_step(Ta, Tc, beta);
    EXPECT_NEAR(Ta, Tc + (Th - Tc) * std::exp(-(k + 1) * Ts / tau), 1e-10) << k;
  }
}

// 10⁵ steps × 6 channels: every channel has mean 0 and variance 1 within 5 standard errors, no lag-1
// correlation in time nor between channels, and the stream is a function of (seed, k) only.
TEST(Sensing, NoiseStreamIsWhiteStandardNormal) {
  constexpr int kSteps = 100000;
  std::vector<double> z(static_cast<std::size_t>(kSteps) * 6);
  for (int k = 0; k < kSteps; ++k) {
    double n[6];
    sensor_noise(7, k, n);
    for (int c = 0; c < 6; ++c) z[static_cast<std::size_t>(k) * 6 + c] = n[c];
  }
  const double se = 1.0 / std::sqrt(static_cast<double>(kSteps));
  for (int c = 0; c < 6; ++c) {
    double mean = 0, var = 0, lag1 = 0, cross = 0;
    for (int k = 0; k < kSteps; ++k) mean += z[static_cast<std::size_t>(k) * 6 + c];
    mean /= kSteps;
    for (int k = 0; k < kSteps; ++k) {
      const double a = z[static_cast<std::size_t>(k) * 6 + c] - mean;
      var += a * a;
      if (k > 0) lag1 += a * (z[static_cast<std::size_t>(k - 1) * 6 + c] - mean);
      cross += a * z[static_cast<std::size_t>(k) * 6 + (c + 1) % 6];
    }
    var /= kSteps;
    EXPECT_LT(std::abs(mean), 5 * se) << c;
    EXPECT_LT(std::abs(var - 1.0), 5 * std::sqrt(2.0) * se) << c;  // Var(s²) = 2σ⁴/n for a normal
    EXPECT_LT(std::abs(lag1 / (kSteps * var)), 5 * se) << c;
    EXPECT_LT(std::abs(cross / kSteps), 5 * se) << c;
  }
  double a[6], b[6], other[6];
  sensor_noise(7, 12345, a);
  sensor_noise(7, 12345, b);
  sensor_noise(8, 12345, other);
  for (int c = 0; c < 6; ++c) {
    EXPECT_EQ(a[c], b[c]);
    EXPECT_NE(a[c], other[c]);
  }
}

// A platform's stream (§9: the orientation's noise after the position's, from the same stream): the
// documented layout, 16 outputs per step — pairs 0–2 are the point mass's step 2k, pair 4 opens its
// step 2k + 1 — and nine white standard normals.
TEST(Sensing, PlatformNoiseStreamIsTheDocumentedLayoutAndWhite) {
  for (std::int64_t k : {0, 1, 7, 123456}) {
    double p[9], even[6], odd[6];
    platform_sensor_noise(3, k, p);
    sensor_noise(3, 2 * k, even);
    sensor_noise(3, 2 * k + 1, odd);
    for (int c = 0; c < 6; ++c) EXPECT_EQ(p[c], even[c]) << k << " " << c;
    EXPECT_EQ(p[8], odd[0]) << k;
  }
  constexpr int kSteps = 50000;
  const double se = 1.0 / std::sqrt(static_cast<double>(kSteps));
  double mean[9] = {}, sq[9] = {}, cross[9] = {};
  for (int k = 0; k < kSteps; ++k) {
    double z[9];
    platform_sensor_noise(11, k, z);
    for (int c = 0; c < 9; ++c) mean[c] += z[c], sq[c] += z[c] * z[c], cross[c] += z[c] * z[(c + 1) % 9];
  }
  for (int c = 0; c < 9; ++c) {
    EXPECT_LT(std::abs(mean[c] / kSteps), 5 * se) << c;
    EXPECT_LT(std::abs(sq[c] / kSteps - 1.0), 5 * std::sqrt(2.0) * se) << c;
    EXPECT_LT(std::abs(cross[c] / kSteps), 5 * se) << c;
  }
}

}  // namespace
}  // namespace cdpr
