// Issue 2 and 6 benchmarks: one rollout (scalar and batched), a batch of 100 through the parallel
// evaluator on 1 and 2 threads, DA's own update, the paper's full DA job, and the core's clock.
// Build and run: cmake --build build --target run-benchmarks
#include <benchmark/benchmark.h>

#include <fstream>
#include <iterator>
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

// The core's clock, for turning times into cycles (results/performance.md): a chain of dependent
// integer adds, one cycle each on every x86-64 core of the last decade. The VM does not expose its
// clock otherwise. Pin it (taskset -c N) to measure one core.
void BM_CoreClock(benchmark::State& state) {
  constexpr long kAdds = 100'000'000;
  for (auto _ : state) {
    long x = 0, n = kAdds / 4;
    __asm__ volatile("1: add $1, %0\n add $1, %0\n add $1, %0\n add $1, %0\n sub $1, %1\n jnz 1b"
                     : "+r"(x), "+r"(n));
    benchmark::DoNotOptimize(x);
  }
  state.counters["Gcycles"] = benchmark::Counter(1e-9 * kAdds * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_CoreClock)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
