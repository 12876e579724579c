#pragma once
// model.md §3: each controller type's law as a compile-time policy of the closed loop
// (rollout/closed_loop.cpp): which gains it keeps in the lanes (`load`), its per-axis force command
// (`tau`, on the laws of controller.hpp), whether the fuzzy compensator follows it (`adaptive`) and
// whether τ_n is a force rather than m̂ times an acceleration (`force_law`: a platform's wrench, §9).
// The closed loops (rollout/closed_loop.cpp, rollout/platform_rollout.cpp) walk ControlLaws to find the running type's policy and knows none by name, so a
// new controller type is its enum value and options in controller.hpp, its registry entry in
// controller.cpp, and its policy and list entry here.
#include <stdexcept>

#include "controller/controller.hpp"

namespace cdpr {

/// Gain slots per axis a law keeps in each lane (the lane state's `gains[slot][axis][lane]`).
inline constexpr int kLawGainSlots = 4;

/// What every law reads besides its gains: m̂ and the gain convention (model.md §3).
struct LawConstants {
  double nominal_mass;
  bool rate;
};

/// eq. 10–14 (SynergeticLaw) and eq. 21 (AfscLaw: the same law followed by the fuzzy F̂).
struct SynergeticLaw {
  static constexpr ControllerType type = ControllerType::synergetic;
  static constexpr bool adaptive = false;
  static constexpr bool force_law = false;  // τ_n / m̂ is an acceleration command (model.md §9)
  static constexpr int slots = 2;  // v, w
  static double gain(const ControllerModel& c, int slot, int ax) { return slot == 0 ? c.v(ax) : c.w(ax); }
  template <int L>
  [[gnu::always_inline]] static double tau(const double (&g)[kLawGainSlots][3][L], int ax, int l,
                                           const LawConstants& k, double e, double e_dot, double acc, double grav,
                                           double& sigma) {
    return synergetic_law(g[0][ax][l], g[1][ax][l], k.rate, k.nominal_mass, e, e_dot, acc, grav, sigma);
  }
};

struct AfscLaw : SynergeticLaw {
  static constexpr ControllerType type = ControllerType::afsc;
  static constexpr bool adaptive = true;
};

/// The AFSMC baseline: λ, k, η per axis and the boundary layer Φ (kept in every axis' slot 3).
struct AfsmcLaw {
  static constexpr ControllerType type = ControllerType::afsmc;
  static constexpr bool adaptive = true;
  static constexpr bool force_law = false;
  static constexpr int slots = 4;  // λ, k, η, Φ
  static double gain(const ControllerModel& c, int slot, int ax) {
    const SlidingModeOptions& o = c.sliding;
    return slot == 0 ? o.lambda(ax) : slot == 1 ? o.reaching_gain(ax) : slot == 2 ? o.switching_gain(ax)
                                                                                  : o.boundary_layer;
  }
  template <int L>
  [[gnu::always_inline]] static double tau(const double (&g)[kLawGainSlots][3][L], int ax, int l,
                                           const LawConstants& k, double e, double e_dot, double acc, double grav,
                                           double& s) {
    return sliding_mode_law(g[0][ax][l], g[1][ax][l], g[2][ax][l], g[3][ax][l], k.nominal_mass, e, e_dot, acc, grav,
                            s);
  }
};

/// PD with gravity compensation (writes no adaptation variable).
struct PdLaw {
  static constexpr ControllerType type = ControllerType::pd;
  static constexpr bool adaptive = false;
  static constexpr bool force_law = true;  // τ_n is a force (a moment on a platform's rotational axes), no m̂
  static constexpr int slots = 2;  // kp, kd
  static double gain(const ControllerModel& c, int slot, int ax) { return slot == 0 ? c.pd.kp(ax) : c.pd.kd(ax); }
  template <int L>
  [[gnu::always_inline]] static double tau(const double (&g)[kLawGainSlots][3][L], int ax, int l,
                                           const LawConstants&, double e, double e_dot, double, double grav,
                                           double&) {
    return pd_law(g[0][ax][l], g[1][ax][l], e, e_dot, grav);
  }
};

template <class... Laws>
struct LawList {};
/// Every controller type's policy, one per ControllerType.
using ControlLaws = LawList<SynergeticLaw, AfscLaw, AfsmcLaw, PdLaw>;

/// Calls f.template operator()<Law>() with the policy of `type` among `laws`.
template <class F, class... Laws>
[[gnu::always_inline]] inline void with_control_law(ControllerType type, F&& f, LawList<Laws...> laws) {
  static_assert(((Laws::slots <= kLawGainSlots) && ...), "a law keeps more gains than kLawGainSlots");
  (void)laws;
  const bool found = ((Laws::type == type ? (f.template operator()<Laws>(), true) : false) || ...);
  if (!found) throw std::logic_error("with_control_law: a controller type without a policy in ControlLaws");
}

/// The same among every controller type's policy.
template <class F>
[[gnu::always_inline]] inline void with_control_law(ControllerType type, F&& f) {
  with_control_law(type, static_cast<F&&>(f), ControlLaws{});
}

}  // namespace cdpr
