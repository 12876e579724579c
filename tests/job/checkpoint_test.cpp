// DA checkpoints as the store keeps them (job/checkpoint.hpp): damaged words are refused.
#include <gtest/gtest.h>

#include "job/checkpoint.hpp"
#include "job/json_reader.hpp"

namespace {

using nlohmann::json;

// Found by tests/fuzz/fuzz_checkpoint (CI smoke run): a random word past 2^64 escaped as
// std::out_of_range, and strtoull read "3f`b..." as 0x3f and "-1" as 2^64 − 1. A damaged stored
// checkpoint is a JobError, never another exception nor a different state.
TEST(Checkpoint, DamagedWordsAreRefusedNotMisread) {
  cdpr::opt::DragonflyState state;
  state.positions = {1.5, -2.0};
  state.steps = {0.25, 0.0};
  state.food = {1.5, -2.0};
  state.enemy = {0.0, 0.0};
  state.convergence = {{1, 2, 0.5, 0.01}};
  const json good = cdpr::checkpoint_json(state);
  EXPECT_EQ(cdpr::checkpoint_json(cdpr::checkpoint_from_json(good)), good);
  const auto refused = [&](const std::function<void(json&)>& damage) {
    json j = good;
    damage(j);
    try {
      cdpr::checkpoint_from_json(j);
    } catch (const cdpr::JobError&) {
      return true;
    }
    return false;
  };
  EXPECT_TRUE(refused([](json& j) { j["random"][1] = "120971207909155189376"; }));  // > 2^64
  EXPECT_TRUE(refused([](json& j) { j["random"][0] = "-1"; }));
  EXPECT_TRUE(refused([](json& j) { j["random"][0] = " 12"; }));
  EXPECT_TRUE(refused([](json& j) { j["positions"][1] = "3f`b75b3b4dff390"; }));
  EXPECT_TRUE(refused([](json& j) { j["positions"][0] = "3FF8000000000000"; }));  // we write lower case
  EXPECT_TRUE(refused([](json& j) { j["positions"] = "3ff8000000000000"; }));
  EXPECT_TRUE(refused([](json& j) { j["iteration"] = 1e20; }));
  EXPECT_TRUE(refused([](json& j) { j["iteration"] = -1; }));
  EXPECT_TRUE(refused([](json& j) { j["convergence"][0] = json::array({1, 2}); }));
  EXPECT_TRUE(refused([](json& j) { j = json::array(); }));
}


// Early stop's count goes with the state (a resumed run reports the whole run's), and a checkpoint
// written before it existed reads as none stopped.
TEST(Checkpoint, TheEarlyStopCountTravelsWithTheState) {
  cdpr::opt::DragonflyState state;
  state.positions = {1.5};
  state.steps = {0.0};
  state.food = {1.5};
  state.enemy = {0.0};
  state.early_stopped = 7;
  json j = cdpr::checkpoint_json(state);
  EXPECT_EQ(cdpr::checkpoint_from_json(j).early_stopped, 7);
  j.erase("early_stopped");
  EXPECT_EQ(cdpr::checkpoint_from_json(j).early_stopped, 0);
  j["early_stopped"] = -1;
  EXPECT_THROW(cdpr::checkpoint_from_json(j), cdpr::JobError);
}

}  // namespace
