#pragma once
// DA's state as JSON, exactly: every double is stored as its IEEE bit pattern (a hex string), so ±∞
// (Food/Enemy before the first evaluation) and every last bit survive the round trip.
#include <nlohmann/json.hpp>

#include "optimizer/dragonfly.hpp"

namespace cdpr {

nlohmann::json checkpoint_json(const opt::DragonflyState& state);

/// Throws JobError("checkpoint", …) when the JSON is not a checkpoint.
opt::DragonflyState checkpoint_from_json(const nlohmann::json& j);

}  // namespace cdpr
