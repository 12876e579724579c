// Issue 16: what evaluating on other MPI ranks costs (results/distributed.md). Run under mpirun,
// rank 0 runs the benchmarks and the other ranks serve:
//   mpirun -np 2 build/benchmarks/cdpr_mpi_benchmark --benchmark_counters_tabular=true
// (scripts/distributed.py runs it and writes the page).
//   BM_Request/here|there   one chunk (8 candidates) of the paper's problem on a 20 ms simulation
//                           (its rollout costs next to nothing): here on this thread, there on rank
//                           1 through one slot. there − here is a request's round trip.
//   BM_Batch/here|ranks     a batch of 100 such candidates (the paper's population) through
//                           BatchEvaluator on this thread, and on this thread with the other ranks:
//                           the per-batch overhead, with the bytes a batch sends and receives.
//   BM_PaperBatch/here|ranks the same on the paper's real 20 s rollout: the per-batch time of
//                           1 rank × 1 thread against K ranks × 1 thread.
#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

#include "distributed/mpi_ranks.hpp"
#include "job/optimize.hpp"
#include "job/tuning_problem.hpp"
#include "optimizer/problem.hpp"
#include "optimizer/remote.hpp"

namespace {

using namespace cdpr;

opt::RemoteEvaluator* ranks = nullptr;
constexpr const char* kShort = R"({"simulation": {"duration": 0.02}})";
constexpr const char* kPaper = "{}";

std::vector<double> candidates(const opt::Problem& p, int count) {
  std::mt19937 rng(7);
  const auto lo = p.lower_bounds(), hi = p.upper_bounds();
  std::vector<double> xs;
  for (int i = 0; i < count; ++i)
    for (int k = 0; k < p.dimension(); ++k) xs.push_back(std::uniform_real_distribution<double>(lo[k], hi[k])(rng));
  return xs;
}

// Bytes to and from the other ranks, and their requests, per benchmark iteration.
struct Traffic {
  std::vector<opt::RankWork> before = ranks ? ranks->rank_work() : std::vector<opt::RankWork>{};
  void report(benchmark::State& state) const {
    if (!ranks) return;
    long long sent = 0, received = 0, requests = 0;
    const auto after = ranks->rank_work();
    for (std::size_t r = 0; r < after.size(); ++r) {
      sent += after[r].bytes_sent - before[r].bytes_sent;
      received += after[r].bytes_received - before[r].bytes_received;
      requests += after[r].requests - before[r].requests;
    }
    const double n = static_cast<double>(state.iterations());
    state.counters["bytes_sent"] = static_cast<double>(sent) / n;
    state.counters["bytes_received"] = static_cast<double>(received) / n;
    state.counters["requests"] = static_cast<double>(requests) / n;
  }
};

void BM_Request(benchmark::State& state, bool there) {
  if (there && !ranks) return state.SkipWithError("run under mpirun with 2 ranks or more");
  const JobDocument job = parse_job_text(kShort);
  const auto problem = make_problem(job);
  const opt::Publication published(there ? ranks : nullptr, *problem, problem_description(job));
  const auto xs = candidates(*problem, problem->batch_width());
  std::vector<double> values(static_cast<std::size_t>(problem->batch_width()));
  opt::RemoteEvaluator::Request request;
  request.problem = problem.get();
  request.xs = xs;
  request.values = values;
  const Traffic traffic;
  for (auto _ : state) {
    if (there) ranks->evaluate(0, request);
    else problem->evaluate_term_batch(xs, problem->batch_width(), 0, values);
    benchmark::DoNotOptimize(values.data());
  }
  if (there) traffic.report(state);
}
BENCHMARK_CAPTURE(BM_Request, here, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Request, there, true)->Unit(benchmark::kMicrosecond);

void batch(benchmark::State& state, const char* document, bool spread) {
  if (spread && !ranks) return state.SkipWithError("run under mpirun with 2 ranks or more");
  const JobDocument job = parse_job_text(document);
  const auto problem = make_problem(job);
  const opt::Publication published(spread ? ranks : nullptr, *problem, problem_description(job));
  const auto xs = candidates(*problem, 100);
  std::vector<double> costs(100);
  opt::BatchEvaluator evaluator(1, spread ? ranks : nullptr);
  evaluator.evaluate(*problem, xs, costs);  // warm: the takers exist, the ranks know the rate
  const Traffic traffic;
  for (auto _ : state) {
    evaluator.evaluate(*problem, xs, costs);
    benchmark::DoNotOptimize(costs.data());
  }
  traffic.report(state);
}
void BM_Batch(benchmark::State& state, bool spread) { batch(state, kShort, spread); }
BENCHMARK_CAPTURE(BM_Batch, here, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Batch, ranks, true)->Unit(benchmark::kMicrosecond);
void BM_PaperBatch(benchmark::State& state, bool spread) { batch(state, kPaper, spread); }
BENCHMARK_CAPTURE(BM_PaperBatch, here, false)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_PaperBatch, ranks, true)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

int main(int argc, char** argv) {
  mpi::Session session(argc, argv);
  if (session.rank() != 0)
    return session.serve([](const std::string& document) { return make_problem(parse_job_text(document)); });
  ranks = session.ranks();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return session.end(1);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return session.end(0);
}
