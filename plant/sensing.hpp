#pragma once
// model.md §8.1–§8.2: what the controller measures — position with noise and quantisation, velocity
// exact-plus-noise or by differencing, optionally low-passed — and the noise stream behind it.
// Per-axis formulas on plain doubles: the closed loop (rollout/closed_loop.cpp) calls them in every
// lane, and the reference path (tests/oracle/) writes them again.
#include <cmath>
#include <cstdint>
#include <optional>

#include "plant/frame.hpp"

namespace cdpr {

enum class VelocityEstimate { exact, difference };

struct SensingOptions {
  double position_noise = 0.0;       // σ_p [m], n_k ~ N(0, σ_p² I)
  double position_resolution = 0.0;  // q [m]: Q(x) = q·round(x/q); 0: no quantisation
  VelocityEstimate velocity = VelocityEstimate::exact;
  double velocity_noise = 0.0;              // σ_v [m/s] ("exact" only)
  std::optional<double> velocity_cutoff;    // f_c [Hz] of the first-order low-pass; none: no filter
  double orientation_noise = 0.0;           // σ_θ [rad], a platform's only (§9): R̃ = Exp(n) R, n ~ N(0, σ_θ² I)

  /// Whether the controller sees anything but the exact state.
  bool active() const {
    return position_noise > 0 || position_resolution > 0 || velocity == VelocityEstimate::difference ||
           velocity_noise > 0 || velocity_cutoff.has_value() || orientation_noise > 0;
  }
  /// Whether the scenario needs a noise table (a stream of normals per step).
  bool noisy() const {
    return position_noise > 0 || (velocity == VelocityEstimate::exact && velocity_noise > 0) || orientation_noise > 0;
  }

  /// The first broken rule: σ_p, q, σ_v, σ_θ ≥ 0 (finite); 0 < f_c < 1/(2 Ts) (below Nyquist);
  /// velocity_noise only with "exact" (differencing has no velocity sensor to be noisy).
  std::optional<FieldError> validate(double control_period) const;
};

/// Q(x) = q·round(x/q), round half away from zero (§8.1); q = 0 leaves x as it is.
[[gnu::always_inline]] inline double quantise(double x, double q) { return q > 0 ? q * std::round(x / q) : x; }

/// α = 1 − exp(−2π f_c Ts) of the low-pass V̂_k = V̂_{k−1} + α (Ṽ_k − V̂_{k−1}) (§8.2).
inline double lowpass_alpha(double cutoff_hz, double control_period) {
  return 1.0 - std::exp(-2.0 * 3.14159265358979323846 * cutoff_hz * control_period);
}

/// One step of a first-order filter toward `input` (the low-pass of §8.2, the motor lag of §8.5).
[[gnu::always_inline]] inline double first_order_step(double previous, double input, double gain) {
  return previous + gain * (input - previous);
}

/// The noise of step k of a scenario seeded `seed`: six standard normals (position x, y, z, then
/// velocity x, y, z). A counter-based stream, so step k's noise depends on (seed, k) only. Pair j of
/// step k (j = 0, 1, 2: normals 2j, 2j + 1) comes from outputs 8k + 2j + 1 and 8k + 2j + 2 of
/// SplitMix64 (Steele, Lea & Flood 2014; output n = mix(seed + n·0x9E3779B97F4A7C15)), as
/// a, b = (z >> 11)·2⁻⁵³, by Box–Muller: √(−2 ln(1 − a))·cos(2π b), √(−2 ln(1 − a))·sin(2π b).
void sensor_noise(std::uint64_t seed, std::int64_t k, double (&normals)[6]);

/// A platform's noise of step k (§9, Sensing): nine standard normals, position x, y, z, then the
/// orientation's x, y, z (§9: "after the position noise from the same stream"), then velocity x, y, z.
/// The same stream and pairing as sensor_noise(), with 16 outputs per step instead of 8 (nine normals
/// need five pairs, more than a point mass's 8 outputs hold): pair j (j = 0..4) of step k comes from
/// outputs 16k + 2j + 1 and 16k + 2j + 2; the pair's second normal of j = 4 is not used.
void platform_sensor_noise(std::uint64_t seed, std::int64_t k, double (&normals)[9]);

}  // namespace cdpr
