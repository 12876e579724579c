#include "plant/sensing.hpp"

#include <string>

namespace cdpr {

std::optional<FieldError> SensingOptions::validate(double control_period) const {
  if (!(position_noise >= 0) || !std::isfinite(position_noise))
    return FieldError{"position_noise", "a number >= 0", {position_noise}, ""};
  if (!(position_resolution >= 0) || !std::isfinite(position_resolution))
    return FieldError{"position_resolution", "a number >= 0", {position_resolution}, ""};
  if (!(velocity_noise >= 0) || !std::isfinite(velocity_noise))
    return FieldError{"velocity_noise", "a number >= 0", {velocity_noise}, ""};
  if (!(orientation_noise >= 0) || !std::isfinite(orientation_noise))
    return FieldError{"orientation_noise", "a number >= 0 (rad)", {orientation_noise}, ""};
  if (velocity == VelocityEstimate::difference && velocity_noise > 0)
    return FieldError{"velocity_noise", "0 with \"velocity\": \"difference\" (the velocity is derived from the position)",
                      {velocity_noise}, ""};
  if (velocity_cutoff) {
    const double nyquist = 0.5 / control_period;
    if (!(*velocity_cutoff > 0) || !(*velocity_cutoff < nyquist))
      return FieldError{"velocity_cutoff",
                        "a cutoff in Hz above 0 and below the Nyquist frequency 1/(2 control_period) = " +
                            std::to_string(nyquist),
                        {*velocity_cutoff}, ""};
  }
  return std::nullopt;
}

namespace {

std::uint64_t splitmix64_output(std::uint64_t seed, std::uint64_t n) {  // the n-th output (n ≥ 1)
  std::uint64_t z = seed + n * 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// Normals 2j and 2j + 1 (j < Pairs) from outputs base + 2j + 1 and base + 2j + 2, by Box–Muller; a
// second normal past Count is not kept.
template <int Pairs, int Count>
void normal_pairs(std::uint64_t seed, std::uint64_t base, double (&normals)[Count]) {
  for (int j = 0; j < Pairs; ++j) {
    const double a = static_cast<double>(splitmix64_output(seed, base + 2 * j + 1) >> 11) * 0x1p-53;
    const double b = static_cast<double>(splitmix64_output(seed, base + 2 * j + 2) >> 11) * 0x1p-53;
    const double radius = std::sqrt(-2.0 * std::log(1.0 - a));  // 1 − a ∈ (0, 1]
    const double angle = 2.0 * 3.14159265358979323846 * b;
    normals[2 * j] = radius * std::cos(angle);
    if (2 * j + 1 < Count) normals[2 * j + 1] = radius * std::sin(angle);
  }
}

}  // namespace

void sensor_noise(std::uint64_t seed, std::int64_t k, double (&normals)[6]) {
  normal_pairs<3>(seed, static_cast<std::uint64_t>(k) * 8, normals);
}

void platform_sensor_noise(std::uint64_t seed, std::int64_t k, double (&normals)[9]) {
  normal_pairs<5>(seed, static_cast<std::uint64_t>(k) * 16, normals);
}

}  // namespace cdpr
