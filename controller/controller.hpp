#pragma once
// model.md §3: the digital controllers. A ControllerModel holds gains and options and never changes
// during a rollout; what does (the fuzzy weights φ) lives in the closed loop's lane state, so one
// model serves many rollouts at once. Below: each type's law, one axis on plain doubles (the closed
// loop calls it in every lane), and the registry that says what each type is made of — its name, its
// gain groups, their rules and default search bounds — which the job document and `optimize` read.
//
// Adding a controller type: its enum value, options and law here, its registry entry in
// controller.cpp, its policy and ControlLaws entry in controller/laws.hpp (closed_loop.cpp unchanged).
#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "controller/fuzzy_compensator.hpp"
#include "plant/frame.hpp"

namespace cdpr {

enum class ControllerType { synergetic, afsc, afsmc, pd };

/// How w enters the synergetic law (model.md §3, [decision] gain convention).
/// rate: σ̇ = −w∘σ, τ uses w∘σ (default; the paper's reported gains only make sense this way).
/// time_constant: σ + w∘σ̇ = 0, τ uses σ / w, exactly as eq. 11–14 are printed.
enum class GainConvention { rate, time_constant };

/// AFSMC, the kind of baseline the paper compares with (its ref. [6]): sliding surface
/// s = ė + λ∘e and the reaching law ṡ = −k∘s − η∘sat(s/Φ), i.e.
///   τ = m̂ (P̈_d + λ∘ė + k∘s + η∘sat(s/Φ)) + m̂ g e_z + F̂,
/// with F̂ the same adaptive fuzzy compensator as AFSC, adapted by φ_n ← φ_n + Ts·Γ·s_n·z_n.
/// m̂ ṡ = m̂(ë + λ∘ė) = −m̂(k∘s + η∘sat(s/Φ)) + (D + F̂-error): the boundary layer Φ trades the
/// chattering of sign(s) for a residual |s| ≲ Φ.
struct SlidingModeOptions {
  Vec3 lambda = Vec3(10, 10, 10);         // λ [1/s], surface slope
  Vec3 reaching_gain = Vec3(10, 10, 10);  // k [1/s], linear reaching term
  Vec3 switching_gain = Vec3(1, 1, 1);    // η [m/s²], switching term amplitude
  double boundary_layer = 0.05;           // Φ [m/s], sat(s/Φ) = clamp(s/Φ, −1, 1)
};

/// PD with gravity compensation (a sanity baseline): τ = kp∘e + kd∘ė + m̂ g e_z.
/// Defaults: critically damped at ω_n = 20 rad/s for the 5 kg EE (kp = m̂ω², kd = 2m̂ω).
struct PdOptions {
  Vec3 kp = Vec3(2000, 2000, 2000);  // [N/m]
  Vec3 kd = Vec3(200, 200, 200);     // [N·s/m]
};

struct ControllerModel {
  ControllerType type = ControllerType::afsc;
  GainConvention gain_convention = GainConvention::rate;
  Vec3 v = Vec3(12.4861, 5.8431, 11.6797);  // diag(v) [1/s], σ = ė + v∘e (eq. 10); paper §4.1
  Vec3 w = Vec3(14.6230, 149.4794, 200.0);  // diag(w) [1/s] (rate) or [s] (time_constant); paper §4.1
  FuzzyOptions fuzzy;
  SlidingModeOptions sliding;
  PdOptions pd;
  double nominal_mass = 5.0;  // m̂ [kg]: the controller's model of the EE
  double gravity = 9.81;      // g [m/s²]
  double control_period = 0.001;  // Ts [s]: the adaptation law's time step

  bool adaptive() const { return type == ControllerType::afsc || type == ControllerType::afsmc; }

  /// The first broken rule: every gain group of the registry (below) under its value rule (> 0, or
  /// ≥ 0 where zero is allowed), whatever the type; then the fuzzy options. Fields as in the job
  /// document ("v[1]", "sliding.boundary_layer", "fuzzy.width").
  std::optional<FieldError> validate() const;
};

/// Reference at the sample time: P_d, Ṗ_d, P̈_d.
struct Reference {
  Vec3 position = Vec3::Zero();
  Vec3 velocity = Vec3::Zero();
  Vec3 acceleration = Vec3::Zero();
};


// ---- model.md §3: the control laws, one axis at a time on plain doubles. rollout/closed_loop.cpp
// calls these in every lane; nothing else computes τ. Each returns τ_n before the fuzzy term F̂_n and
// writes the quantity the adaptation follows (σ_n or s_n). Parenthesisation is the evaluation order:
// it fixes the bits (no FMA contraction, CMakeLists.txt).
// e = P_d − P, ė = Ṗ_d − Ṗ, `acc` = P̈_d, `grav` = m̂ g on z and 0 on x, y.
/// eq. 10–14. σ = ė + v e; τ = m̂ (w σ + P̈_d + v ė) + m̂ g e_z with the rate convention, σ / w in
/// place of w σ with the time-constant one (eq. 11–14 as printed).
[[gnu::always_inline]] inline double synergetic_law(double v, double w, bool rate, double mhat, double e,
                                                    double e_dot, double acc, double grav, double& sigma) {
  sigma = e_dot + v * e;  // eq. 10
  const double reaching = rate ? w * sigma : sigma / w;
  return mhat * ((reaching + acc) + v * e_dot) + grav;  // eq. 14
}

/// The AFSMC baseline (controller.hpp): s = ė + λ e, τ = m̂ (P̈_d + λ ė + k s + η sat(s/Φ)) + m̂ g e_z.
[[gnu::always_inline]] inline double sliding_mode_law(double lambda, double reaching_gain, double switching_gain,
                                                      double boundary_layer, double mhat, double e, double e_dot,
                                                      double acc, double grav, double& s) {
  s = e_dot + lambda * e;
  double sat = s / boundary_layer;  // sat(s/Φ)
  sat = sat < -1.0 ? -1.0 : (sat > 1.0 ? 1.0 : sat);
  return mhat * (((acc + lambda * e_dot) + reaching_gain * s) + switching_gain * sat) + grav;
}

/// PD with gravity compensation: τ = kp e + kd ė + m̂ g e_z.
[[gnu::always_inline]] inline double pd_law(double kp, double kd, double e, double e_dot, double grav) {
  return (kp * e + kd * e_dot) + grav;
}

// ---- The registry.

/// One group of tunable gains of a controller type: the document key (also the key of
/// optimizer.bounds), where it sits in the document, the rule its values obey, its default search
/// bounds, and where it lives in ControllerModel. Per-axis groups are the parameters <name>1..3 and
/// are reported as diagonal gain matrices; scalar groups are one parameter named <name>.
struct GainGroup {
  const char* name;     // "v", "lambda", "boundary_layer", …
  const char* section;  // the object of `controller` holding the key: "" (top level), "sliding", "pd", "fuzzy"
  bool per_axis;
  bool zero_allowed;    // the value's rule: >= 0 if true, else > 0; tuned bounds obey the same rule
  double lower, upper;  // default search bounds
  bool tuned_by_default;  // searched when optimizer.parameters names none
  double* (*slot)(ControllerModel&, int axis);  // axis 0..2 for per-axis groups, ignored for scalars

  /// The value rule, the one place it is written: values and tuned bounds both obey it.
  bool accepts(double x) const { return zero_allowed ? x >= 0 : x > 0; }
  const char* rule() const { return zero_allowed ? ">= 0" : "> 0"; }
};

struct ControllerInfo {
  ControllerType type;
  const char* name;  // controller.type in the document
  std::vector<GainGroup> groups;

  /// Parameter names in order: per-axis groups expand to <name>1..axes (3, or 6 on a platform, §9).
  std::vector<std::string> parameter_names(int axes = 3) const;
  std::vector<std::string> default_parameters(int axes = 3) const;
};

/// One entry per ControllerType, in enum order.
const std::vector<ControllerInfo>& controller_registry();
const ControllerInfo& controller_info(ControllerType type);
/// The entry named `name`, or nullptr.
const ControllerInfo* find_controller(std::string_view name);

/// A parameter name of `info` ("v2", "boundary_layer") resolved to its group and axis (−1 for a
/// scalar); group nullptr if the type has no such parameter. A platform (§9) has axes 1..6.
struct ParameterRef {
  const GainGroup* group = nullptr;
  int axis = -1;
};
ParameterRef find_parameter(const ControllerInfo& info, std::string_view name, int axes = 3);

/// Every distinct group of every type (one per document key), for parsing the document.
const std::vector<GainGroup>& all_gain_groups();

}  // namespace cdpr
