#pragma once
// model.md §8.4–§8.5 on the lanes, shared by the point mass's kernel (rollout/closed_loop.cpp) and the
// platform's (rollout/platform_rollout.cpp): the delay line of commands and the motor lag. T[i][l] is
// entry i (a tension, or a force component under ideal actuation) of lane l's command.
#include <cstddef>
#include <vector>

#include "plant/frame.hpp"
#include "plant/sensing.hpp"

namespace cdpr {

/// The delay line's storage, d + 1 commands of n entries on L lanes: up to kKeptDelayDoubles it is the
/// thread's own buffer, grown once and kept (no allocation after the first rollout); a longer one (long
/// delays on many cables) is the caller's `own`, so no thread keeps megabytes after it. Null for none.
inline constexpr std::size_t kKeptDelayDoubles = 32768;  // 256 KB: d = 255 on 16 cables × 8 lanes
inline thread_local std::vector<double> t_delay_line;

inline double* delay_line(std::size_t doubles, std::vector<double>& own) {
  if (doubles == 0) return nullptr;
  if (doubles > kKeptDelayDoubles) {
    own.resize(doubles);
    return own.data();
  }
  if (t_delay_line.size() < doubles) t_delay_line.resize(kKeptDelayDoubles);
  return t_delay_line.data();
}

/// §8.4: T^c_k goes into the line, T^c_{k−d} comes out into T; before the first, the hover command.
template <int L>
[[gnu::always_inline]] inline void delay_lanes(double (&T)[kMaxCables][L], int n, const double* hover, int d, int k,
                                               double* line) {
  double* slot = &line[static_cast<std::size_t>(k % (d + 1)) * n * L];
  const double* due = &line[static_cast<std::size_t>((k + 1) % (d + 1)) * n * L];  // = (k − d) mod (d + 1)
  for (int i = 0; i < n; ++i) {
    const double h = hover[i];
#pragma omp simd
    for (int l = 0; l < L; ++l) {
      slot[i * L + l] = T[i][l];
      T[i][l] = k >= d ? due[i * L + l] : h;
    }
  }
}

/// §8.5: T^a_k = T^a_{k−1} + β (T^c_{k−d} − T^a_{k−1}), into T (which holds T^c_{k−d}).
template <int L>
[[gnu::always_inline]] inline void motor_lag_lanes(double (&T)[kMaxCables][L], const double (&previous)[kMaxCables][L],
                                                   int n, double beta) {
  for (int i = 0; i < n; ++i)
#pragma omp simd
    for (int l = 0; l < L; ++l) T[i][l] = first_order_step(previous[i][l], T[i][l], beta);
}

}  // namespace cdpr
