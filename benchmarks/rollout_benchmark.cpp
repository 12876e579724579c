// Issue 2 and 6 benchmarks: one rollout (scalar and batched), a batch of 100 through the parallel
// evaluator on 1 and 2 threads, DA's own update, the paper's full DA job, the core's clock, and what its
// 512-bit instructions cost (BM_Zmm, issue 26 item 5).
// Build and run: cmake --build build --target run-benchmarks
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "job/optimize.hpp"
#include "job/tuning_problem.hpp"
#include "job/workspace_check.hpp"
#include "optimizer/dragonfly.hpp"
#include "rollout/platform_rollout.hpp"
#include "rollout/rollout.hpp"

namespace {

using namespace cdpr;

constexpr const char* kPaper = "{}";  // AFSC, four cables, scenario one, 20 s at 1 kHz
constexpr const char* kSixCables =
    R"({"plant": {"anchors": [[0,0,3],[2,-0.5,3.2],[4,0,3],[4,4,3],[2,4.5,3.2],[0,4,3]]}})";

void steps_counter(benchmark::State& state, double rollouts_per_iteration, int steps) {
  state.counters["rollouts_per_s"] = benchmark::Counter(rollouts_per_iteration * state.iterations(), benchmark::Counter::kIsRate);
  state.counters["steps_per_s"] =
      benchmark::Counter(rollouts_per_iteration * steps * state.iterations(), benchmark::Counter::kIsRate);
}

// One candidate through rollout(): the one-lane closed loop.
void BM_ScalarRollout(benchmark::State& state, const char* document) {
  const JobDocument job = parse_job_text(document);
  const ScenarioTables tables = make_tables(job.model, job.scenarios[0]);
  for (auto _ : state) benchmark::DoNotOptimize(rollout(job.model, tables, job.controller).itae);
  steps_counter(state, 1, job.model.simulation.steps());
}
BENCHMARK_CAPTURE(BM_ScalarRollout, afsc_cables, kPaper)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ScalarRollout, afsc_ideal, R"({"plant": {"actuation": "ideal"}})")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ScalarRollout, synergetic_cables, R"({"controller": {"type": "synergetic"}})")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ScalarRollout, afsc_six_cables, kSixCables)->Unit(benchmark::kMillisecond);

// Metrics::scalar_tension_steps where the build has it (scripts/ab-bench.sh builds older commits
// with this file), else 0.
template <class M>
double scalar_tension_steps(const M& m) {
  if constexpr (requires { m.scalar_tension_steps; }) return m.scalar_tension_steps;
  else return 0.0;
}

// The batched kernel, state.range(0) candidates in lockstep (one thread).
void BM_BatchedRollout(benchmark::State& state, const char* document) {
  const JobDocument job = parse_job_text(document);
  const ScenarioTables tables = make_tables(job.model, job.scenarios[0]);
  const int n = static_cast<int>(state.range(0));
  std::vector<ControllerModel> lanes(n, job.controller);
  std::vector<Metrics> out(n);
  for (auto _ : state) {
    rollout_batch(job.model, tables, lanes, out);
    benchmark::DoNotOptimize(out[0].itae);
  }
  steps_counter(state, n, job.model.simulation.steps());
  // Issue 26: how often a command is infeasible, and how often it still leaves the lanes for the
  // one-lane method (per lane-step).
  double infeasible = 0.0, scalar = 0.0;
  for (const Metrics& m : out) infeasible += m.infeasible_fraction, scalar += scalar_tension_steps(m);
  state.counters["infeasible_fraction"] = infeasible / n;
  state.counters["scalar_tension_fraction"] = scalar / (static_cast<double>(n) * job.model.simulation.steps());
  state.counters["state_bytes"] = static_cast<double>(batch_state_bytes());
  state.counters["table_bytes"] = static_cast<double>((tables.reference.size() + tables.disturbance.size()) * sizeof(double));
}
BENCHMARK_CAPTURE(BM_BatchedRollout, afsc_cables, kPaper)->Arg(1)->Arg(kLanes)->Unit(benchmark::kMillisecond);
// The same for 2 s: its 0.14 MB of tables stay in L2 (the 20 s job's 1.44 MB do not).
BENCHMARK_CAPTURE(BM_BatchedRollout, afsc_cables_2s, R"({"simulation": {"duration": 2.0}})")
    ->Arg(kLanes)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BatchedRollout, afsc_ideal, R"({"plant": {"actuation": "ideal"}})")->Arg(kLanes)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BatchedRollout, synergetic_cables, R"({"controller": {"type": "synergetic"}})")
    ->Arg(kLanes)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BatchedRollout, synergetic_ideal, R"({"controller": {"type": "synergetic"}, "plant": {"actuation": "ideal"}})")
    ->Arg(kLanes)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BatchedRollout, afsc_six_cables, kSixCables)->Arg(kLanes)->Unit(benchmark::kMillisecond);
// Issue 14: the 6- and 8-cable presets on their default circles (the dual Newton method's lanes), and
// rollouts whose commands the cables cannot meet on most steps (the nearest-force path): the circle
// run so fast that its centripetal force is more than the cables can give sideways (99.8 % and 53 %
// of the steps infeasible).
BENCHMARK_CAPTURE(BM_BatchedRollout, afsc_rectangle6, R"({"plant": {"preset": "rectangle-6"}})")
    ->Arg(1)->Arg(kLanes)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BatchedRollout, afsc_cube8, R"({"plant": {"preset": "cube-8"}})")
    ->Arg(1)->Arg(kLanes)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BatchedRollout, afsc_four_infeasible, R"({"trajectory": {"angular_rate": 6.0}})")
    ->Arg(kLanes)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BatchedRollout, afsc_six_infeasible, R"({"plant": {"preset": "rectangle-6"}, "trajectory": {"angular_rate": 4.0}})")
    ->Arg(kLanes)->Unit(benchmark::kMillisecond);

// Issue 25: a rigid platform's rollout (model.md §9) through the tuning problem's path, each preset's
// default reference, 20 s at 1 kHz: one candidate (the one-lane kernel, what simulate runs) and a batch
// of state.range(0) in lockstep (what a tuning job's evaluator runs, rollout/platform_rollout.cpp).
// steps_per_s of the batch against BM_BatchedRollout/afsc_cables/8's, per lane, is the speed target's
// ratio (an 8-cable platform at most 3× the 4-cable point mass per lane).
const std::vector<double> kPlatformGains = {12.4861, 5.8431, 11.6797, 12.4861, 5.8431, 11.6797,
                                            14.6230, 100.0,   100.0,   14.6230, 100.0,  100.0};
void BM_PlatformRollout(benchmark::State& state, const char* preset) {
  const JobDocument job = parse_job_text(std::string(R"({"plant": {"preset": ")") + preset + R"("}})");
  const TuningProblem problem(job);
  for (auto _ : state) benchmark::DoNotOptimize(problem.evaluate_term(kPlatformGains, 0));
  steps_counter(state, 1, job.model.simulation.steps());
}
BENCHMARK_CAPTURE(BM_PlatformRollout, cogiro, "cogiro")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlatformRollout, ipanema_2, "ipanema-2")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlatformRollout, ipanema_3, "ipanema-3")->Unit(benchmark::kMillisecond);

void BM_PlatformBatchedRollout(benchmark::State& state, const char* document) {
  const JobDocument job = parse_job_text(document);
  const TuningProblem problem(job);
  const int n = static_cast<int>(state.range(0));
  std::vector<double> xs, costs(static_cast<std::size_t>(n));
  for (int l = 0; l < n; ++l)  // the same gains in every lane: each lane does the same work
    xs.insert(xs.end(), kPlatformGains.begin(), kPlatformGains.end());
  for (auto _ : state) {
    problem.evaluate_term_batch(xs, n, 0, costs);
    benchmark::DoNotOptimize(costs[0]);
  }
  steps_counter(state, n, job.model.simulation.steps());
  // How often the command is infeasible, and how often it still leaves the lanes for the general
  // nearest_wrench() (per lane-step; the one-lane rollout's, which is every lane's here).
  const PlatformMetrics m = problem.platform_metrics(kPlatformGains, 0);
  state.counters["infeasible_fraction"] = m.position.infeasible_fraction;
  state.counters["scalar_tension_fraction"] = scalar_tension_steps(m.position) / static_cast<double>(job.model.simulation.steps());
}
BENCHMARK_CAPTURE(BM_PlatformBatchedRollout, cogiro, R"({"plant": {"preset": "cogiro"}})")
    ->Arg(kLanes)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlatformBatchedRollout, ipanema_2, R"({"plant": {"preset": "ipanema-2"}})")
    ->Arg(kLanes)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlatformBatchedRollout, ipanema_3, R"({"plant": {"preset": "ipanema-3"}})")
    ->Arg(kLanes)->Unit(benchmark::kMillisecond);
// CoGiRo measured as examples/realistic-lab-cdpr.json measures (§8: noise, quantisation, a differenced
// and low-passed velocity, a delay, a motor lag) plus §9's orientation noise: the measure stage's cost.
BENCHMARK_CAPTURE(BM_PlatformBatchedRollout, cogiro_realistic,
                  R"({"plant": {"preset": "cogiro", "motor": {"time_constant": 0.005}}, "simulation": {"delay_steps": 2},
                      "sensing": {"position_noise": 2e-05, "position_resolution": 1e-05, "velocity": "difference",
                                  "velocity_cutoff": 50, "orientation_noise": 1e-4}})")
    ->Arg(kLanes)->Unit(benchmark::kMillisecond);
// IPAnema 2 measured so (its orientation noise 20 µm over ℓ, as scripts/platform-tuning.py's realistic
// job): most of its commands leave the wrench-feasible set, the nearest wrench's cost.
BENCHMARK_CAPTURE(BM_PlatformBatchedRollout, ipanema_2_realistic,
                  R"({"plant": {"preset": "ipanema-2", "motor": {"time_constant": 0.005}}, "simulation": {"delay_steps": 2},
                      "sensing": {"position_noise": 2e-05, "position_resolution": 1e-05, "velocity": "difference",
                                  "velocity_cutoff": 50, "orientation_noise": 2.5e-05}})")
    ->Arg(kLanes)->Unit(benchmark::kMillisecond);

// The workspace check a platform job passes before it runs (model.md §9: the 6-D capacity margin at
// every control period of the reference, 20 000 poses for the default 20 s): what POST /v1/simulate
// and every submitted job pay before the first rollout.
void BM_PlatformWorkspaceCheck(benchmark::State& state, const char* preset) {
  const JobDocument job = parse_job_text(std::string(R"({"plant": {"preset": ")") + preset + R"("}})");
  for (auto _ : state) benchmark::DoNotOptimize(run_checks(job));
  state.counters["poses_per_s"] = benchmark::Counter(static_cast<double>(job.model.simulation.steps() + 1),
                                                     benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(BM_PlatformWorkspaceCheck, cogiro, "cogiro")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlatformWorkspaceCheck, ipanema_2, "ipanema-2")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlatformWorkspaceCheck, ipanema_3, "ipanema-3")->Unit(benchmark::kMillisecond);

// The realistic example (examples/realistic-lab-cdpr.json: noise, quantisation, differencing with a
// low-pass, 2 ms delay, 5 ms motor lag, a 5 N tension floor), its first scenario at the paper's gains.
std::string realistic_example() {
  std::ifstream f(CDPR_EXAMPLES_DIR "/realistic-lab-cdpr.json");
  return std::string(std::istreambuf_iterator<char>(f), {});
}
void BM_RealisticRollout(benchmark::State& state) {
  static const std::string doc = realistic_example();
  BM_BatchedRollout(state, doc.c_str());
}
BENCHMARK(BM_RealisticRollout)->Arg(1)->Arg(kLanes)->Unit(benchmark::kMillisecond);

// One DA batch: 100 candidates (random gains in the default bounds) through the parallel evaluator.
void BM_BatchOf100(benchmark::State& state) {
  const JobDocument job = parse_job_text(kPaper);
  const TuningProblem problem(job);
  opt::BatchEvaluator evaluator(static_cast<int>(state.range(0)));
  opt::Random rng(7);
  std::vector<double> xs(100 * 6), costs(100);
  for (double& x : xs) x = rng.uniform(0.1, 100);
  for (auto _ : state) {
    evaluator.evaluate(problem, xs, costs);
    benchmark::DoNotOptimize(costs[0]);
  }
  steps_counter(state, 100, job.model.simulation.steps());
  state.counters["threads"] = evaluator.threads();
}
BENCHMARK(BM_BatchOf100)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// DA's own sequential update (schedules, food/enemy, neighbourhoods, moves) for 100 agents in 6-D:
// the problem costs nothing, so this is the optimizer's overhead per iteration.
class Free : public opt::Problem {
 public:
  int dimension() const override { return 6; }
  std::vector<double> lower_bounds() const override { return std::vector<double>(6, 0.1); }
  std::vector<double> upper_bounds() const override { return std::vector<double>(6, 100.0); }
  double evaluate_term(std::span<const double> x, int) const override { return x[0] + x[1]; }
};
void BM_DragonflyIteration(benchmark::State& state) {
  Free problem;
  opt::BatchEvaluator evaluator(1);
  opt::DragonflyOptions o;
  o.population = 100;
  o.iterations = 250;
  for (auto _ : state) {
    opt::Dragonfly da(problem, o);
    benchmark::DoNotOptimize(da.run(evaluator).best_cost);
  }
  state.counters["iteration_us"] =
      benchmark::Counter(250.0 * state.iterations(), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_DragonflyIteration)->Unit(benchmark::kMillisecond);

// The paper's full DA job through the same path as `cdpr-tune optimize`: 100 agents × 250
// iterations, AFSC with cables, one 20 s scenario at 1 kHz (25 000 rollouts).
void BM_PaperJob(benchmark::State& state) {
  const std::string doc = R"({"optimizer": {"threads": )" + std::to_string(state.range(0)) + "}}";
  const JobDocument job = parse_job_text(doc);
  for (auto _ : state) benchmark::DoNotOptimize(run_optimize(job)["best_cost"].get<double>());
  state.counters["threads"] = static_cast<double>(state.range(0));
}
BENCHMARK(BM_PaperJob)->Arg(1)->Arg(2)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

// Issue 26: a DA search as a new user tries one, 40 agents × 10 iterations on one thread, per rollout
// (candidate × scenario): the paper job, the realistic example (effects, a tension floor: many
// commands outside the set), and the paper frame on a circle that leaves its workspace, with the
// workspace check off (most commands outside the set).
void BM_DaSearch(benchmark::State& state, const char* which) {
  nlohmann::json doc = nlohmann::json::object();
  if (std::string(which) == "realistic") doc = nlohmann::json::parse(realistic_example());
  if (std::string(which) == "outside_workspace")
    doc = {{"initial_state", {{"position", {3.9, 2.0, 1.5}}}}, {"trajectory", {{"radius", 2.5}}},
           {"checks", {{"workspace", "off"}}}};  // a circle of 2.5 m in a 4 m square: 88 % infeasible at the paper's gains
  doc["optimizer"] = {{"population", 40}, {"iterations", 10}, {"seed", 1}, {"threads", 1}};
  const JobDocument job = parse_job_text(doc.dump());
  double rollouts = 0.0, infeasible = 0.0;
  for (auto _ : state) {
    const nlohmann::json r = run_optimize(job);
    rollouts += r["evaluations"].get<double>() * static_cast<double>(job.scenarios.size());
    infeasible = r["metrics"][0]["metrics"].value("infeasible_fraction", 0.0);  // the best gains', scenario one
  }
  state.counters["rollouts_per_s"] = benchmark::Counter(rollouts, benchmark::Counter::kIsRate);
  state.counters["best_infeasible_fraction"] = infeasible;
}
BENCHMARK_CAPTURE(BM_DaSearch, paper, "paper")->Iterations(3)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_DaSearch, realistic, "realistic")->Iterations(3)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_DaSearch, outside_workspace, "outside_workspace")->Iterations(3)->Unit(benchmark::kSecond)
    ->UseRealTime();

// A chain of `adds` dependent integer adds (a multiple of 4), one cycle each on every x86-64 core of
// the last decade.
void add_chain(long adds) {
  long x = 0, n = adds / 4;
  __asm__ volatile("1: add $1, %0\n add $1, %0\n add $1, %0\n add $1, %0\n sub $1, %1\n jnz 1b" : "+r"(x), "+r"(n));
  benchmark::DoNotOptimize(x);
}

// The core's clock, for turning times into cycles (results/performance.md): add_chain. The VM does
// not expose its clock otherwise. Pin it (taskset -c N) to measure one core.
void BM_CoreClock(benchmark::State& state) {
  constexpr long kAdds = 100'000'000;
  for (auto _ : state) add_chain(kAdds);
  state.counters["Gcycles"] = benchmark::Counter(1e-9 * kAdds * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_CoreClock)->Unit(benchmark::kMillisecond);

// ---- What one 512-bit instruction costs on this core (results/performance.md, "Issue 26, item 5:
// what holds the step"; scripts/step-mix.py reads these): blocks of 12 instructions (or pairs,
// triples) of one kind on 12 registers, so that no chain limits the throughput (a multiply-add
// accumulates into its own register once a block), in cycles of BM_CoreClock's chain of adds timed
// in the same call, so the figures are this machine's rather than a vendor's table. "phi" is the fuzzy compensator's φ
// pass per weight (controller/fuzzy_axis.hpp): one load, two multiply-adds, one store, its row sums
// spread over eight accumulators so that no chain limits it; it stores beside what it loads, as the
// kernel's next load of a weight comes a step later. The plain stores write zmm30, set before the
// loop, so that they wait for nothing.
#define CDPR_X12(op) op(0) op(1) op(2) op(3) op(4) op(5) op(6) op(7) op(8) op(9) op(10) op(11)
#define CDPR_X12P(op) \
  op(0, 20) op(1, 21) op(2, 22) op(3, 23) op(4, 24) op(5, 25) op(6, 26) op(7, 27) op(8, 20) op(9, 21) op(10, 22) op(11, 23)
#define CDPR_FMA(i) "vfmadd231pd %%zmm30, %%zmm31, %%zmm" #i "\n"
#define CDPR_MUL(i) "vmulpd %%zmm30, %%zmm31, %%zmm" #i "\n"
#define CDPR_ADD(i) "vaddpd %%zmm30, %%zmm31, %%zmm" #i "\n"
#define CDPR_MOVE(i) "vmovapd %%zmm30, %%zmm" #i "\n"
#define CDPR_BLEND(i) "vblendmpd %%zmm30, %%zmm31, %%zmm" #i "%{%%k1%}\n"
#define CDPR_COMPARE(i) "vcmppd $1, %%zmm30, %%zmm31, %%k2\n"
#define CDPR_LOAD(i) "vmovupd " #i "*64(%1), %%zmm" #i "\n"
#define CDPR_STORE(i) "vmovupd %%zmm30, 768 + " #i "*64(%1)\n"
#define CDPR_STORE_YMM(i) "vmovupd %%ymm30, 768 + " #i "*32(%1)\n"
#define CDPR_DIV(i) "vdivpd %%zmm30, %%zmm31, %%zmm" #i "\n"
#define CDPR_SQRT(i) "vsqrtpd %%zmm30, %%zmm" #i "\n"
#define CDPR_FMA_ADD(i, r) CDPR_FMA(i) "vaddpd %%zmm30, %%zmm31, %%zmm" #r "\n"
#define CDPR_FMA_MUL(i, r) CDPR_FMA(i) "vmulpd %%zmm30, %%zmm31, %%zmm" #r "\n"
#define CDPR_FMA_COMPARE(i) CDPR_FMA(i) CDPR_COMPARE(i)
#define CDPR_FMA_LOAD(i) "vfmadd231pd " #i "*64(%1), %%zmm31, %%zmm" #i "\n"
#define CDPR_ADD_STORE(i) CDPR_ADD(i) CDPR_STORE(i)
#define CDPR_FMA_STORE(i) CDPR_FMA(i) CDPR_STORE(i)
#define CDPR_FMA_STORE_YMM(i) CDPR_FMA(i) CDPR_STORE_YMM(i)
#define CDPR_FMA_FMA_STORE(i, r) CDPR_FMA(i) "vfmadd231pd %%zmm30, %%zmm31, %%zmm" #r "\n" CDPR_STORE(i)
#define CDPR_PHI(i, r)                               \
  "vmovupd " #i "*64(%1), %%zmm" #i "\n"             \
  "vfmadd231pd %%zmm" #i ", %%zmm31, %%zmm" #r "\n"  \
  "vfmadd231pd %%zmm30, %%zmm31, %%zmm" #i "\n"      \
  "vmovupd %%zmm" #i ", 768 + " #i "*64(%1)\n"
#define CDPR_ZMM_BLOCKS(body)                                                                                    \
  __asm__ volatile("vbroadcastsd (%2), %%zmm30\n vbroadcastsd 8(%2), %%zmm31\n kxnorw %%k1, %%k1, %%k1\n"       \
                   "1:\n" body "dec %0\n jnz 1b\n vzeroupper"                                                  \
                   : "+r"(n)                                                                                    \
                   : "r"(buf), "r"(operands)                                                                    \
                   : "memory", "cc", "k1", "k2", "xmm0", "xmm1", "xmm2", "xmm3", "xmm4", "xmm5", "xmm6", "xmm7", \
                     "xmm8", "xmm9", "xmm10", "xmm11", "xmm20", "xmm21", "xmm22", "xmm23", "xmm24", "xmm25",       \
                     "xmm26", "xmm27", "xmm30", "xmm31")

enum class Zmm {
  fma, mul, add, move, blend, compare, load, store, store_ymm, div, sqrt,
  fma_add, fma_mul, fma_compare, fma_load, add_store, fma_store, fma_store_ymm, fma_fma_store, phi
};

// n blocks of `op` on buf (2 × 768 bytes, 64-byte aligned).
[[gnu::target("avx512f")]] void zmm_blocks(Zmm op, long n, double* buf) {
  static const double operands[2] = {1.1, 0.7};  // no trivial operands for the divider
  switch (op) {
    case Zmm::fma: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_FMA)); break;
    case Zmm::mul: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_MUL)); break;
    case Zmm::add: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_ADD)); break;
    case Zmm::move: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_MOVE)); break;
    case Zmm::blend: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_BLEND)); break;
    case Zmm::compare: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_COMPARE)); break;
    case Zmm::load: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_LOAD)); break;
    case Zmm::store: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_STORE)); break;
    case Zmm::store_ymm: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_STORE_YMM)); break;
    case Zmm::div: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_DIV)); break;
    case Zmm::sqrt: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_SQRT)); break;
    case Zmm::fma_add: CDPR_ZMM_BLOCKS(CDPR_X12P(CDPR_FMA_ADD)); break;
    case Zmm::fma_mul: CDPR_ZMM_BLOCKS(CDPR_X12P(CDPR_FMA_MUL)); break;
    case Zmm::fma_compare: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_FMA_COMPARE)); break;
    case Zmm::fma_load: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_FMA_LOAD)); break;
    case Zmm::add_store: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_ADD_STORE)); break;
    case Zmm::fma_store: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_FMA_STORE)); break;
    case Zmm::fma_store_ymm: CDPR_ZMM_BLOCKS(CDPR_X12(CDPR_FMA_STORE_YMM)); break;
    case Zmm::fma_fma_store: CDPR_ZMM_BLOCKS(CDPR_X12P(CDPR_FMA_FMA_STORE)); break;
    case Zmm::phi: CDPR_ZMM_BLOCKS(CDPR_X12P(CDPR_PHI)); break;
  }
}

// Nanoseconds a cycle of this core now: BM_CoreClock's chain, 2·10⁷ adds, the fastest of 5 (a chain
// the VM interrupts takes longer, never shorter).
double ns_per_cycle() {
  constexpr long kAdds = 20'000'000;
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 5; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    add_chain(kAdds);
    const auto t1 = std::chrono::steady_clock::now();
    best = std::min(best, std::chrono::duration<double, std::nano>(t1 - t0).count());
  }
  return best / static_cast<double>(kAdds);
}

// "cycles": per block element (one instruction, pair or triple).
void BM_Zmm(benchmark::State& state, Zmm op) {
  if (!__builtin_cpu_supports("avx512f")) {
    state.SkipWithError("no AVX-512 on this core");
    return;
  }
  alignas(64) static double buf[2 * 12 * 8];
  for (double& b : buf) b = 1.0;
  constexpr long kBlocks = 100'000;
  const double cycle = ns_per_cycle();
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) zmm_blocks(op, kBlocks, buf);
  const auto t1 = std::chrono::steady_clock::now();
  const double ns = std::chrono::duration<double, std::nano>(t1 - t0).count();
  state.counters["cycles"] = ns / (12.0 * kBlocks * static_cast<double>(state.iterations())) / cycle;
}
#define CDPR_BM_ZMM(op) BENCHMARK_CAPTURE(BM_Zmm, op, Zmm::op)
CDPR_BM_ZMM(fma);
CDPR_BM_ZMM(mul);
CDPR_BM_ZMM(add);
CDPR_BM_ZMM(move);
CDPR_BM_ZMM(blend);
CDPR_BM_ZMM(compare);
CDPR_BM_ZMM(load);
CDPR_BM_ZMM(store);
CDPR_BM_ZMM(store_ymm);
CDPR_BM_ZMM(div);
CDPR_BM_ZMM(sqrt);
CDPR_BM_ZMM(fma_add);
CDPR_BM_ZMM(fma_mul);
CDPR_BM_ZMM(fma_compare);
CDPR_BM_ZMM(fma_load);
CDPR_BM_ZMM(add_store);
CDPR_BM_ZMM(fma_store);
CDPR_BM_ZMM(fma_store_ymm);
CDPR_BM_ZMM(fma_fma_store);
CDPR_BM_ZMM(phi);

}  // namespace

BENCHMARK_MAIN();
