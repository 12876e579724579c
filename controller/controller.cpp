#include "controller/controller.hpp"

#include <stdexcept>

namespace cdpr {
namespace {

using T = ControllerType;

// The groups, each written once; a type lists the ones it uses. Default bounds: the paper searches
// v, w in [0.1, 100] (§4.1); the others span an order of magnitude either side of their defaults.
const GainGroup kV{"v", "", true, false, 0.1, 100, true, [](ControllerModel& c, int a) { return &c.v(a); }};
const GainGroup kW{"w", "", true, false, 0.1, 100, true, [](ControllerModel& c, int a) { return &c.w(a); }};
const GainGroup kAdaptation{"adaptation_rate", "fuzzy", false, true, 0, 1e5, false,
                            [](ControllerModel& c, int) { return &c.fuzzy.adaptation_rate; }};
const GainGroup kLambda{"lambda", "sliding", true, false, 0.1, 100, true,
                        [](ControllerModel& c, int a) { return &c.sliding.lambda(a); }};
const GainGroup kReaching{"reaching_gain", "sliding", true, true, 0, 100, true,
                          [](ControllerModel& c, int a) { return &c.sliding.reaching_gain(a); }};
const GainGroup kSwitching{"switching_gain", "sliding", true, true, 0, 10, false,
                           [](ControllerModel& c, int a) { return &c.sliding.switching_gain(a); }};
const GainGroup kLayer{"boundary_layer", "sliding", false, false, 1e-3, 1, false,
                       [](ControllerModel& c, int) { return &c.sliding.boundary_layer; }};
const GainGroup kKp{"kp", "pd", true, true, 0, 20000, true, [](ControllerModel& c, int a) { return &c.pd.kp(a); }};
const GainGroup kKd{"kd", "pd", true, true, 0, 2000, true, [](ControllerModel& c, int a) { return &c.pd.kd(a); }};

}  // namespace

const std::vector<ControllerInfo>& controller_registry() {
  static const std::vector<ControllerInfo> registry = {
      {T::synergetic, "synergetic", {kV, kW}},
      {T::afsc, "afsc", {kV, kW, kAdaptation}},
      {T::afsmc, "afsmc", {kLambda, kReaching, kSwitching, kLayer, kAdaptation}},
      {T::pd, "pd", {kKp, kKd}},
  };
  return registry;
}

const ControllerInfo& controller_info(ControllerType type) {
  for (const ControllerInfo& c : controller_registry())
    if (c.type == type) return c;
  throw std::logic_error("controller type without a registry entry");
}

const ControllerInfo* find_controller(std::string_view name) {
  for (const ControllerInfo& c : controller_registry())
    if (name == c.name) return &c;
  return nullptr;
}

namespace {

template <class Keep>
std::vector<std::string> names_of(const ControllerInfo& info, int axes, Keep keep) {
  std::vector<std::string> out;
  for (const GainGroup& g : info.groups) {
    if (!keep(g)) continue;
    if (!g.per_axis) out.emplace_back(g.name);
    else
      for (int a = 1; a <= axes; ++a) out.push_back(g.name + std::to_string(a));
  }
  return out;
}

}  // namespace

std::vector<std::string> ControllerInfo::parameter_names(int axes) const {
  return names_of(*this, axes, [](const GainGroup&) { return true; });
}

std::vector<std::string> ControllerInfo::default_parameters(int axes) const {
  return names_of(*this, axes, [](const GainGroup& g) { return g.tuned_by_default; });
}

ParameterRef find_parameter(const ControllerInfo& info, std::string_view name, int axes) {
  for (const GainGroup& g : info.groups) {
    const std::string_view group = g.name;
    if (!g.per_axis) {
      if (name == group) return {&g, -1};
    } else if (name.size() == group.size() + 1 && name.substr(0, group.size()) == group && name.back() >= '1' &&
               name.back() < '1' + axes) {
      return {&g, name.back() - '1'};
    }
  }
  return {};
}

std::optional<FieldError> ControllerModel::validate() const {
  ControllerModel& self = const_cast<ControllerModel&>(*this);  // slots give pointers; nothing is written
  for (const GainGroup& g : all_gain_groups()) {
    const std::string field = std::string(g.section).empty() ? g.name : std::string(g.section) + "." + g.name;
    for (int a = 0; a < (g.per_axis ? 3 : 1); ++a) {
      const double x = *g.slot(self, g.per_axis ? a : -1);
      if (!g.accepts(x))
        return FieldError{g.per_axis ? field + "[" + std::to_string(a) + "]" : field, std::string("a number ") + g.rule(),
                          {x}, ""};
    }
  }
  if (auto e = fuzzy.validate()) return e->within("fuzzy");
  return std::nullopt;
}

const std::vector<GainGroup>& all_gain_groups() {
  static const std::vector<GainGroup> all = [] {
    std::vector<GainGroup> out;
    for (const ControllerInfo& c : controller_registry())
      for (const GainGroup& g : c.groups) {
        bool seen = false;
        for (const GainGroup& o : out) seen |= std::string_view(o.name) == g.name;
        if (!seen) out.push_back(g);
      }
    return out;
  }();
  return all;
}

}  // namespace cdpr
