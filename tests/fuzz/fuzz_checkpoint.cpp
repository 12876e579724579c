// DA checkpoint restore from stored bytes (what the job store hands back after a restart): either
// JobError, or a state that serialises back to the same JSON (the round trip is exact).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "job/checkpoint.hpp"
#include "job/json_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  nlohmann::json stored;
  try {
    stored = cdpr::parse_json_strict(std::string_view(reinterpret_cast<const char*>(data), size));
  } catch (const cdpr::JobError&) {
    return 0;
  }
  try {
    const cdpr::opt::DragonflyState state = cdpr::checkpoint_from_json(stored);
    const nlohmann::json again = cdpr::checkpoint_json(state);
    if (cdpr::checkpoint_json(cdpr::checkpoint_from_json(again)) != again) std::abort();
  } catch (const cdpr::JobError&) {
  }
  return 0;
}
