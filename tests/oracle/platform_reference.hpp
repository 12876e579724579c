#pragma once
// The slow reference path of model.md §9's closed loop, for tests only: one candidate in Eigen vectors,
// written independently of the batched kernel (rollout/platform_rollout.cpp) — the errors, the laws per
// axis, the wrench command, the metrics, the loop — with the tensions by wrench_distribution() and the
// plant by platform_rk4_step(). Tests hold the kernel to it to the bit: both sum every product left to
// right (plant/platform.hpp's rotate, cross, norm3) and share the tension method's one-lane instance.
// Nothing outside tests/ links it.
#include <vector>

#include "rollout/platform_rollout.hpp"

namespace cdpr::oracle {

PlatformMetrics platform_reference_rollout(const PlatformModel& model, const ControllerModel& controller,
                                           const PlatformGains& gains, const Scenario& scenario = Scenario{},
                                           std::vector<PlatformSample>* series = nullptr);

}  // namespace cdpr::oracle
