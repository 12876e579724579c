// Issue 13's benchmark: the rollouts per second of a `compare` of every single-objective algorithm
// on the paper's problem against DA's own `optimize` rate, measured in one run of one binary.
// Target: a ratio of at least 0.8 (before the evaluation broker: about 0.1, the serial optimizers
// running the one-lane path one point at a time).
//   cmake --build build --target run-compare-benchmark
// BM_CompareAgainstDa/K: first the paper's DA job (100 × 250, all threads), then a compare of the 16
// algorithms × K seeds with budget 100 × 25 each on the same threads, one after the other; counters:
// da_rollouts_per_s, compare_rollouts_per_s, ratio, lane occupancy and the compare's runs at a time.
#include <benchmark/benchmark.h>

#include <chrono>
#include <string>
#include <vector>

#include "job/compare.hpp"
#include "job/optimize.hpp"
#include "optimizer/algorithms.hpp"

namespace {

using namespace cdpr;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void BM_CompareAgainstDa(benchmark::State& state) {
  const JobDocument da = parse_job_text("{}");
  const JobDocument small = parse_job_text(R"({"optimizer": {"iterations": 25}})");
  CompareOptions options;
  options.algorithms.clear();
  for (const auto& info : opt::algorithm_registry())
    if (!info.multi_objective) options.algorithms.push_back(info.name);
  options.seeds = static_cast<int>(state.range(0));
  double da_rate = 0, compare_rate = 0, occupancy = 0, concurrency = 0;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    const auto d = run_optimize(da);
    da_rate = d["evaluations"].get<double>() / seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    const auto c = run_compare(small, options);
    compare_rate = c["lanes"]["evaluations"].get<double>() / seconds_since(t0);
    occupancy = c["lanes"]["occupancy"].get<double>();
    concurrency = c["concurrency"].get<double>();
  }
  state.counters["da_rollouts_per_s"] = da_rate;
  state.counters["compare_rollouts_per_s"] = compare_rate;
  state.counters["ratio"] = compare_rate / da_rate;
  state.counters["occupancy"] = occupancy;
  state.counters["concurrency"] = concurrency;
  state.counters["algorithms"] = static_cast<double>(options.algorithms.size());
}
BENCHMARK(BM_CompareAgainstDa)->Arg(4)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
