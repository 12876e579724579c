// Speed of one closed-loop rollout (issue 2): 20 s at 1 kHz, the paper's setup.
#include <benchmark/benchmark.h>

#include "job/job_document.hpp"

namespace {

void run_rollout(benchmark::State& state, const char* document) {
  const cdpr::JobDocument job = cdpr::parse_job_text(document);
  cdpr::RolloutWorkspace ws;
  const int steps = job.model.simulation.steps();
  for (auto _ : state) {
    const cdpr::Metrics m = cdpr::rollout(job.model, job.controller, job.scenarios[0], ws);
    benchmark::DoNotOptimize(m.itae);
  }
  state.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(steps) * state.iterations(),
                                                     benchmark::Counter::kIsRate);
}

void BM_RolloutAfscCables(benchmark::State& s) { run_rollout(s, "{}"); }
void BM_RolloutAfscIdeal(benchmark::State& s) { run_rollout(s, R"({"plant": {"actuation": "ideal"}})"); }
void BM_RolloutSynergeticCables(benchmark::State& s) { run_rollout(s, R"({"controller": {"type": "synergetic"}})"); }
void BM_RolloutAfscSixCables(benchmark::State& s) {
  run_rollout(s, R"({"plant": {"anchors": [[0,0,3],[2,-0.5,3.2],[4,0,3],[4,4,3],[2,4.5,3.2],[0,4,3]]}})");
}

BENCHMARK(BM_RolloutAfscCables)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RolloutAfscIdeal)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RolloutSynergeticCables)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RolloutAfscSixCables)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
