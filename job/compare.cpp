#include "job/compare.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <span>
#include <sstream>
#include <thread>

#include "job/optimize.hpp"
#include "job/svg_plot.hpp"
#include "job/tuning_problem.hpp"
#include "job/workspace_check.hpp"
#include "optimizer/algorithms.hpp"
#include "optimizer/statistics.hpp"
#include "optimizer/tracker.hpp"

namespace cdpr {

using nlohmann::json;

namespace {

// Final costs within 1e-9 relative of each other count as ties in the rank test: two optimizers
// that converge to the same optimum differ there only in the rounding of their last steps, which is
// no evidence for either (the README says so; the fast and reference paths now agree to the bit).
constexpr double kTieRelative = 1e-9;

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// First evaluation count at which the run's best cost reached the target (−1: never).
long long evaluations_to(const opt::Summary& s, double target) {
  for (const auto& p : s.convergence)
    if (p.best_cost <= target) return p.evaluations;
  return -1;
}

}  // namespace

json describe_problem(const JobDocument& job) {
  if (const auto& b = job.problem.bbob) {
    const opt::BbobFunction f(b->function, b->instance, job.problem.dim);
    return {{"type", "bbob"}, {"function", b->function}, {"name", opt::bbob_function_names()[b->function - 1]},
            {"instance", b->instance}, {"dim", job.problem.dim}, {"bounds", {-5.0, 5.0}}, {"f_opt", f.optimum_value()}};
  }
  if (job.problem.function) {
    std::string name;
    for (const auto& [n, f] : opt::test_function_names())
      if (f == job.problem.name) name = n;
    return {{"type", "function"}, {"name", name}, {"dim", job.problem.dim}, {"shift", job.problem.shift},
            {"bounds", {job.problem.lower, job.problem.upper}}};
  }
  json params = json::array(), scen = json::array();
  for (const auto& p : job.optimizer.parameters) params.push_back({{"name", p.name}, {"bounds", {p.lower, p.upper}}});
  for (const auto& s : job.scenarios) scen.push_back(s.name);
  return {{"type", "tuning"}, {"parameters", params}, {"scenarios", scen},
          {"metric", to_string(job.cost.metric)},
          {"aggregate", job.cost.aggregate == Aggregate::mean ? "mean" : "max"}};
}

namespace {

// Median and quartiles over seeds of each run's best cost so far, on a grid of kCurvePoints evaluation
// counts up to the budget (null where no run has a finite best yet): what the dashboard and
// `compare --out`'s convergence.svg draw.
constexpr int kCurvePoints = 100;

json median_curve(const std::vector<CompareRun>& runs, const std::string& algorithm, long long budget) {
  json evaluations = json::array(), median = json::array(), q1 = json::array(), q3 = json::array();
  for (int g = 1; g <= kCurvePoints; ++g) {
    const double e = static_cast<double>(budget) * g / kCurvePoints;
    std::vector<double> at;
    for (const auto& r : runs) {
      if (r.algorithm != algorithm || !r.ok) continue;
      double best = NAN;
      for (const auto& p : r.summary.convergence)
        if (p.evaluations <= e) best = p.best_cost;
      if (std::isfinite(best)) at.push_back(best);
    }
    evaluations.push_back(e);
    median.push_back(at.empty() ? json(nullptr) : json(opt::quantile(at, 0.5)));
    q1.push_back(at.empty() ? json(nullptr) : json(opt::quantile(at, 0.25)));
    q3.push_back(at.empty() ? json(nullptr) : json(opt::quantile(at, 0.75)));
  }
  return {{"evaluations", evaluations}, {"median", median}, {"q1", q1}, {"q3", q3}};
}

}  // namespace

json run_compare(const JobDocument& job, const CompareOptions& options, std::vector<CompareRun>* runs_out,
                 const std::function<void(const CompareRun&)>& progress, opt::EvaluationBroker* broker,
                 opt::RemoteEvaluator* remote) {
  const json checks = run_checks(job);  // before the budget is spent: under "error" this throws
  const auto problem = make_problem(job);
  std::optional<opt::EvaluationBroker> own;
  if (!broker) broker = &own.emplace(job.optimizer.threads, std::function<void()>{}, remote);
  const opt::Publication published(broker->remote(), *problem, problem_description(job));
  json out = compare_on(*problem, opt::AlgorithmOptions{"da", job.optimizer.run, job.optimizer.dragonfly}, *broker, describe_problem(job),
                        options, runs_out, progress);
  out["checks"] = checks;
  return out;
}

std::optional<FieldError> CompareOptions::validate() const {
  if (algorithms.empty()) return FieldError{"algorithms", "at least one algorithm (" + opt::algorithm_list() + ")", {}, "none"};
  const auto& names = opt::algorithm_names();
  for (std::size_t i = 0; i < algorithms.size(); ++i)
    if (std::find(names.begin(), names.end(), algorithms[i]) == names.end())
      return FieldError{"algorithms[" + std::to_string(i) + "]", "an algorithm name (" + opt::algorithm_list() + ")", {},
                        "\"" + algorithms[i] + "\""};
  if (seeds < 1) return FieldError{"seeds", "an integer >= 1", {static_cast<double>(seeds)}, {}};
  if (concurrency < 0) return FieldError{"concurrency", "an integer >= 0 (0: fill the lanes)", {static_cast<double>(concurrency)}, {}};
  return std::nullopt;
}

std::optional<FieldError> CompareOptions::validate_early_stop(bool early_stop) const {
  if (!early_stop) return std::nullopt;
  for (std::size_t i = 0; i < algorithms.size(); ++i)
    if (const opt::AlgorithmInfo* a = opt::find_algorithm(algorithms[i]); a && a->early_stop == opt::EarlyStopKind::none)
      return FieldError{"algorithms[" + std::to_string(i) + "]",
                        "an algorithm that takes optimizer.early_stop (" + opt::early_stop_list() + ")", {}, "\"" + algorithms[i] + "\""};
  return std::nullopt;
}

namespace {

// One run of `run.algorithm` with its seed through its own broker client, the whole budget; a run
// that throws (or uses more than the budget, or ends on NaN) is a failed row, not a failed compare.
// Returns whether it was cancelled.
bool run_one(const opt::Problem& problem, opt::EvaluationBroker& broker, const opt::AlgorithmOptions& base,
             long long budget, bool record, std::atomic<bool>& stop, opt::EvaluationBroker::Account& lanes, CompareRun& run) {
  opt::AlgorithmOptions o = base;
  o.algorithm = run.algorithm;
  o.run.seed = run.seed;
  try {
    opt::EvaluationBroker::Client client(broker, &stop, &lanes, &problem);
    opt::RunControl control;
    control.cancel = &stop;
    long long evaluated = 0;
    double best = std::numeric_limits<double>::infinity();
    if (record)
      control.on_evaluated = [&](std::span<const double> xs, std::span<const double> costs, std::span<const char>) {
        const std::size_t d = xs.size() / std::max<std::size_t>(1, costs.size());
        for (std::size_t i = 0; i < costs.size(); ++i, ++evaluated)
          if (costs[i] < best) {
            best = costs[i];
            run.improvements.push_back({evaluated + 1, costs[i], std::vector<double>(xs.begin() + static_cast<std::ptrdiff_t>(i * d),
                                                                                    xs.begin() + static_cast<std::ptrdiff_t>((i + 1) * d))});
          }
      };
    run.summary = opt::run_algorithm(problem, client, o, control);
    if (stop.load()) return true;
    if (std::isnan(run.summary.best_cost)) throw std::runtime_error("the best cost is NaN");
    if (run.summary.evaluations > budget)
      throw std::runtime_error("used " + std::to_string(run.summary.evaluations) + " evaluations of a budget of " +
                               std::to_string(budget));
  } catch (const opt::StopRun&) {
    return true;
  } catch (const std::exception& e) {
    run.ok = false;
    run.reason = e.what();
  } catch (...) {
    run.ok = false;
    run.reason = "an unknown exception";
  }
  return false;
}

// `concurrency` threads take the runs in order; each run evaluates through its own broker client,
// so a serial optimizer's one point waits in the broker for others to share its chunk. The
// caller's thread reports each finished run and watches the cancel flag; a cancel (or a throwing
// `progress`) stops the rest and is rethrown once every thread has joined.
void execute_runs(const opt::Problem& problem, opt::EvaluationBroker& broker, const opt::AlgorithmOptions& base,
                  long long budget, int concurrency, bool record, const std::atomic<bool>* cancel,
                  opt::EvaluationBroker::Account& lanes, std::vector<CompareRun>& runs,
                  const std::function<void(const CompareRun&)>& progress) {
  const int total = static_cast<int>(runs.size());
  std::atomic<bool> stop{false};
  std::atomic<int> next{0};
  std::mutex mutex;
  std::condition_variable finished_cv;
  std::deque<int> finished;  // run indices; −1 − i: run i was cancelled
  auto work = [&] {
    for (int i = next++; i < total && !stop; i = next++) {
      const bool cancelled = run_one(problem, broker, base, budget, record, stop, lanes, runs[static_cast<std::size_t>(i)]);
      {
        std::lock_guard lock(mutex);
        finished.push_back(cancelled ? -1 - i : i);
      }
      finished_cv.notify_one();
    }
  };
  std::vector<std::thread> threads;
  threads.reserve(static_cast<std::size_t>(concurrency));
  try {
    for (int t = 0; t < concurrency; ++t) threads.emplace_back(work);
  } catch (...) {  // no thread to be had (a limit of the system): stop and join the ones started
    stop = true;
    for (auto& t : threads) t.join();
    throw;
  }
  std::exception_ptr failure;
  bool cancelled = false;
  for (int reported = 0; reported < total && !stop;) {
    std::unique_lock lock(mutex);
    finished_cv.wait_for(lock, std::chrono::milliseconds(20), [&] { return !finished.empty(); });
    if (cancel && cancel->load()) stop = true;
    while (!finished.empty() && !stop) {
      const int i = finished.front();
      finished.pop_front();
      ++reported;
      if (i < 0) {
        cancelled = stop = true;
        break;
      }
      lock.unlock();
      try {
        if (progress) progress(runs[static_cast<std::size_t>(i)]);
      } catch (...) {
        failure = std::current_exception();
        stop = true;
      }
      lock.lock();
    }
  }
  for (auto& t : threads) t.join();
  if (failure) std::rethrow_exception(failure);
  if (cancelled || (cancel && cancel->load())) throw opt::StopRun{opt::Termination::cancelled};
}

// One algorithm's row: its final costs, evaluations and wall times per seed (null for a failed run),
// their median, IQR and range, the success rate and median evaluations to `target`, the p-value
// against DA's final costs, the failures and the median curve.
json algorithm_row(const std::string& algorithm, const std::vector<CompareRun>& runs, const std::vector<double>& da_costs,
                   std::optional<double> target, int seeds, long long budget) {
  json finals = json::array(), evals = json::array(), walls = json::array(), failures = json::array();
  std::vector<double> ok_costs, to_target;
  int successes = 0;
  for (const auto& r : runs) {
    if (r.algorithm != algorithm) continue;
    if (!r.ok) {
      finals.push_back(nullptr), evals.push_back(nullptr), walls.push_back(nullptr);
      failures.push_back({{"seed", r.seed}, {"reason", r.reason}});
      continue;
    }
    finals.push_back(r.summary.best_cost);
    evals.push_back(r.summary.evaluations);
    walls.push_back(r.summary.wall_s);
    ok_costs.push_back(r.summary.best_cost);
    if (target) {
      const long long e = evaluations_to(r.summary, *target);
      if (e >= 0) ++successes, to_target.push_back(static_cast<double>(e));
    }
  }
  json row = {{"algorithm", algorithm}, {"final_costs", finals}, {"evaluations", evals}, {"wall_s", walls}};
  if (!ok_costs.empty()) {
    row["median"] = opt::quantile(ok_costs, 0.5);
    row["iqr"] = opt::quantile(ok_costs, 0.75) - opt::quantile(ok_costs, 0.25);
    row["min"] = *std::min_element(ok_costs.begin(), ok_costs.end());
    row["max"] = *std::max_element(ok_costs.begin(), ok_costs.end());
  } else {
    row["median"] = row["iqr"] = row["min"] = row["max"] = nullptr;
  }
  row["success_rate"] = target ? json(static_cast<double>(successes) / seeds) : json(nullptr);
  row["median_evaluations_to_target"] = to_target.empty() ? json(nullptr) : json(opt::quantile(to_target, 0.5));
  row["p_value_vs_da"] = algorithm == "da" || da_costs.empty() || ok_costs.empty()
                             ? json(nullptr)
                             : number_or_null(opt::mann_whitney_u(ok_costs, da_costs, kTieRelative).p_value);
  row["failures"] = failures;
  row["curve"] = median_curve(runs, algorithm, budget);
  return row;
}

}  // namespace

json compare_on(const opt::Problem& problem, const opt::AlgorithmOptions& base_options, opt::EvaluationBroker& broker,
                const json& description, const CompareOptions& options, std::vector<CompareRun>* runs_out,
                const std::function<void(const CompareRun&)>& progress) {
  check_field(options.validate());
  check_field(options.validate_early_stop(base_options.run.stop.early_stop));
  const auto started = std::chrono::steady_clock::now();
  opt::AlgorithmOptions base = base_options;
  const auto target = base.run.stop.target_cost;
  base.run.stop.target_cost.reset();  // run the whole budget; the target only scores the runs
  const long long budget = base.run.budget();
  std::vector<CompareRun> runs;  // algorithm by algorithm, seed by seed
  json seeds = json::array();
  for (int k = 0; k < options.seeds; ++k) seeds.push_back(base.run.seed + static_cast<std::uint64_t>(k));
  for (const auto& algorithm : options.algorithms)
    for (int k = 0; k < options.seeds; ++k) {
      CompareRun run;
      run.index = static_cast<int>(runs.size());
      run.algorithm = algorithm;
      run.seed = base.run.seed + static_cast<std::uint64_t>(k);
      runs.push_back(std::move(run));
    }
  const int total = static_cast<int>(runs.size());
  const int concurrency = std::min(total, options.concurrency > 0
                                             ? options.concurrency
                                             : std::min(256, 4 * std::max(1, problem.batch_width()) *
                                                                      (broker.threads() + broker.remote_threads())));
  opt::EvaluationBroker::Account lanes;
  const std::vector<opt::RankWork> ranks_before = broker.remote() ? broker.remote()->rank_work() : std::vector<opt::RankWork>{};
  const std::vector<opt::BatchEvaluator::ThreadWork> threads_before = broker.thread_work();
  execute_runs(problem, broker, base, budget, concurrency, options.record_improvements, options.cancel, lanes, runs, progress);

  std::vector<double> da_costs;
  for (const auto& r : runs)
    if (r.algorithm == "da" && r.ok) da_costs.push_back(r.summary.best_cost);
  json rows = json::array();
  for (const auto& algorithm : options.algorithms)
    rows.push_back(algorithm_row(algorithm, runs, da_costs, target, options.seeds, budget));
  if (runs_out) *runs_out = std::move(runs);
  const opt::LaneCounts counts = lanes.counts();
  const std::vector<opt::BatchEvaluator::ThreadWork> per_thread = thread_work_since(broker, threads_before);
  return {{"problem", description}, {"budget", budget}, {"seeds", seeds}, {"target_cost", target ? json(*target) : json(nullptr)},
          {"threads", broker.threads()}, {"concurrency", concurrency},
          {"per_rank", per_rank_json(per_rank_since(broker.remote(), ranks_before, broker.threads(), per_thread))},
          {"lanes", {{"evaluations", counts.evaluations}, {"chunks", counts.chunks}, {"occupancy", counts.occupancy()}}},
          {"wall_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count()},
          {"tie_relative", kTieRelative}, {"algorithms", rows}};
}

void write_compare_outputs(const std::string& dir, const json& result, const std::vector<CompareRun>& runs) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  auto open = [&](const char* name) {
    std::ofstream f(fs::path(dir) / name);
    if (!f) throw std::runtime_error("cannot write " + (fs::path(dir) / name).string());
    f << std::setprecision(10);
    return f;
  };
  auto cell = [](const json& v, const char* fmt = "%.4g") {
    if (v.is_null()) return std::string("—");
    char b[64];
    std::snprintf(b, sizeof b, fmt, v.get<double>());
    return std::string(b);
  };
  {
    std::ofstream md = open("table.md");
    md << "Budget: " << result["budget"] << " evaluations per run; seeds: " << result["seeds"].size()
       << "; problem: `" << result["problem"].dump() << "`.\n\n"
       << "| algorithm | median | IQR | min | max | success rate | median evals to target | p vs DA | failed runs |\n"
       << "|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& r : result["algorithms"])
      md << "| " << r["algorithm"].get<std::string>() << " | " << cell(r["median"]) << " | " << cell(r["iqr"]) << " | "
         << cell(r["min"]) << " | " << cell(r["max"]) << " | " << cell(r["success_rate"], "%.2f") << " | "
         << cell(r["median_evaluations_to_target"], "%.0f") << " | " << cell(r["p_value_vs_da"], "%.3g") << " | "
         << r["failures"].size() << " |\n";
  }
  {
    std::ofstream csv = open("table.csv");
    csv << "algorithm,median,iqr,min,max,success_rate,median_evaluations_to_target,p_value_vs_da,failed_runs\n";
    auto raw = [](const json& v) { return v.is_null() ? std::string() : v.dump(); };
    for (const auto& r : result["algorithms"])
      csv << r["algorithm"].get<std::string>() << ',' << raw(r["median"]) << ',' << raw(r["iqr"]) << ',' << raw(r["min"])
          << ',' << raw(r["max"]) << ',' << raw(r["success_rate"]) << ',' << raw(r["median_evaluations_to_target"]) << ','
          << raw(r["p_value_vs_da"]) << ',' << r["failures"].size() << '\n';
  }
  {
    std::ofstream csv = open("curves.csv");
    csv << "algorithm,seed,evaluations,best_cost\n";
    for (const auto& r : runs)
      for (const auto& p : r.summary.convergence)
        csv << r.algorithm << ',' << r.seed << ',' << p.evaluations << ',' << std::setprecision(17) << p.best_cost << '\n';
  }
  // The result's median curves (median_curve): median and IQR band over seeds per algorithm.
  bool positive = true;
  for (const auto& r : runs)
    for (const auto& p : r.summary.convergence) positive = positive && p.best_cost > 0;
  std::vector<PlotSeries> series;
  const auto values = [](const json& a) {
    std::vector<double> v;
    for (const auto& x : a) v.push_back(x.is_number() ? x.get<double>() : NAN);
    return v;
  };
  for (const auto& row : result["algorithms"]) {
    const json& c = row["curve"];
    series.push_back(PlotSeries{row["algorithm"], values(c["evaluations"]), values(c["median"]), values(c["q1"]),
                                values(c["q3"])});
  }
  std::ofstream svg = open("convergence.svg");
  svg << svg_line_plot(series, "median best cost over " + std::to_string(result["seeds"].size()) + " seeds (band: IQR)",
                       "evaluations", positive ? "best cost (log)" : "best cost", positive);
}

}  // namespace cdpr
