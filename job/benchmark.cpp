#include "job/benchmark.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <exception>
#include <mutex>
#include <sstream>
#include <thread>

#include "job/coco_data.hpp"
#include "job/json_reader.hpp"
#include "job/svg_plot.hpp"
#include "optimizer/algorithms.hpp"
#include "optimizer/bbob.hpp"

namespace cdpr {

using nlohmann::json;

std::array<double, kBbobTargets> bbob_targets() {
  std::array<double, kBbobTargets> t{};
  for (int k = 0; k < kBbobTargets; ++k) t[k] = std::pow(10.0, 2.0 - 0.2 * k);
  return t;
}

const std::array<BbobGroup, 5>& bbob_groups() {
  static const std::array<BbobGroup, 5> groups = {{{"separable", 1, 5},
                                                   {"moderate", 6, 9},
                                                   {"ill-conditioned", 10, 14},
                                                   {"multi-modal", 15, 19},
                                                   {"weakly-structured", 20, 24}}};
  return groups;
}

namespace {

std::optional<opt::OptionError> list_error(const char* flag, const std::vector<int>& values, int lo, int hi) {
  for (int v : values)
    if (v < lo || v > hi) {
      std::string m = "values from ";
      m.append(std::to_string(lo)).append(" to ").append(hi == std::numeric_limits<int>::max() ? "any" : std::to_string(hi));
      return opt::OptionError{flag, m.append(", found ").append(std::to_string(v))};
    }
  return std::nullopt;
}

std::vector<int> range(int first, int last) {
  std::vector<int> v;
  for (int i = first; i <= last; ++i) v.push_back(i);
  return v;
}

std::uint64_t seed_of(int function, int dim, int instance) {
  return static_cast<std::uint64_t>(instance) + 100u * static_cast<std::uint64_t>(function) + 10000u * static_cast<std::uint64_t>(dim);
}

// One run of `r.algorithm` on its bbob instance; its improvements turned into precisions.
void run_one(const BenchmarkOptions& o, BenchmarkRun& r, const std::atomic<bool>* cancel) {
  const opt::BbobProblem problem(r.function, r.instance, r.dim);
  const long long budget = o.budget_per_dim * r.dim;
  opt::AlgorithmOptions a;
  a.algorithm = r.algorithm;
  a.run.population = o.population;
  a.run.iterations = static_cast<int>(std::min<long long>((budget + o.population - 1) / o.population, 1'000'000'000));
  a.run.seed = r.seed;
  a.run.stop.max_evaluations = budget;
  opt::RunControl control;
  control.cancel = cancel;
  control.record_improvements = true;
  opt::BatchEvaluator evaluator(1);  // the runs are the parallelism
  try {
    const opt::Summary s = opt::run_algorithm(problem, evaluator, a, control);
    if (s.termination == opt::Termination::cancelled) {  // not a run to its end: no runtime to count
      r.failure = "cancelled";
      return;
    }
    r.evaluations = s.evaluations;
    const double fopt = problem.function().optimum_value();
    for (opt::Improvement i : s.improvements) r.improvements.push_back({i.evaluation, i.cost - fopt});
  } catch (const std::exception& e) {
    r.failure = e.what();
  }
}

}  // namespace

std::optional<opt::OptionError> BenchmarkOptions::validate() {
  if (algorithms.empty()) return opt::OptionError{"--algorithms", "at least one algorithm"};
  for (const std::string& a : algorithms) {
    const opt::AlgorithmInfo* info = opt::find_algorithm(a);
    if (!info) return opt::OptionError{"--algorithms", "one of " + opt::algorithm_list() + ", found \"" + a + "\""};
    if (info->multi_objective) return opt::OptionError{"--algorithms", "single-objective algorithms, found \"" + a + "\""};
  }
  if (functions.empty()) functions = range(1, opt::kBbobFunctions);
  if (instances.empty()) instances = range(1, 15);
  if (dims.empty()) return opt::OptionError{"--dims", "at least one dimension"};
  if (auto e = list_error("--functions", functions, 1, opt::kBbobFunctions)) return e;
  if (auto e = list_error("--dims", dims, 2, opt::kBbobMaxDimension)) return e;
  if (auto e = list_error("--instances", instances, 1, std::numeric_limits<int>::max())) return e;
  if (budget_per_dim < 1 || budget_per_dim > 10'000'000)
    return opt::OptionError{"--budget-per-dim", "an integer from 1 to 10000000, found " + std::to_string(budget_per_dim)};
  if (population < 2 || population > 100'000)
    return opt::OptionError{"--population", "an integer from 2 to 100000, found " + std::to_string(population)};
  if (threads < 0 || threads > 1024) return opt::OptionError{"--threads", "an integer from 0 to 1024 (0: all cores)"};
  for (auto [flag, values] : {std::pair{"--functions", &functions}, std::pair{"--dims", &dims}, std::pair{"--instances", &instances}}) {
    std::vector<int> sorted = *values;
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
      return opt::OptionError{flag, "each value once, found " + std::to_string(*std::adjacent_find(sorted.begin(), sorted.end())) + " twice"};
  }
  for (std::size_t i = 0; i < algorithms.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (algorithms[i] == algorithms[j]) return opt::OptionError{"--algorithms", "each algorithm once, found \"" + algorithms[i] + "\" twice"};
  const double runs = static_cast<double>(algorithms.size()) * functions.size() * dims.size() * instances.size();
  double evaluations = 0;
  for (int d : dims) evaluations += static_cast<double>(algorithms.size()) * functions.size() * instances.size() * budget_per_dim * d;
  // Named by the lists and budget together: any of them may be what to shrink.
  if (runs > 1e5)
    return opt::OptionError{"--algorithms, --functions, --dims, --instances",
                            "at most 100000 runs in all, found " + std::to_string(static_cast<long long>(runs))};
  if (evaluations > 1e10)
    return opt::OptionError{"--budget-per-dim, --dims", "at most 1e10 evaluations in all (runs x budget), found " +
                                                            std::to_string(static_cast<long long>(evaluations))};
  return std::nullopt;
}

Work benchmark_work(const BenchmarkOptions& o) {
  Work w;
  w.budget_field = "budget_per_dim";
  w.population_field = "population";
  const long long per_dim = saturating_mul(static_cast<long long>(o.functions.size()), static_cast<long long>(o.instances.size()));
  w.runs = saturating_mul(saturating_mul(per_dim, static_cast<long long>(o.dims.size())), static_cast<long long>(o.algorithms.size()));
  for (const std::string& name : o.algorithms) {
    const opt::AlgorithmInfo* a = opt::find_algorithm(name);
    for (int d : o.dims) {
      const long long budget = saturating_mul(o.budget_per_dim, d);
      w.evaluations = saturating_add(w.evaluations, saturating_mul(budget, per_dim));
      if (!a) continue;
      const opt::OwnCost cost = a->own_cost(opt::RunShape{o.population, d, budget, 1});
      w.algorithm_ns = saturating_add(w.algorithm_ns, saturating_mul(cost.run_ns, per_dim));
      if (cost.state_values > w.state_values) w.state_values = cost.state_values, w.state_algorithm = name;
      if (cost.generation_ns > w.generation_ns) w.generation_ns = cost.generation_ns, w.generation_algorithm = name;
    }
  }
  return w;
}

long long runtime_to(const BenchmarkRun& run, double target) {
  for (const opt::Improvement& i : run.improvements)
    if (i.cost <= target) return i.evaluation;
  return -1;
}

double expected_running_time(const std::vector<const BenchmarkRun*>& runs, double target) {
  double spent = 0;
  int successes = 0;
  for (const BenchmarkRun* r : runs) {
    const long long t = runtime_to(*r, target);
    spent += static_cast<double>(t >= 0 ? t : r->evaluations);
    successes += t >= 0 ? 1 : 0;
  }
  return successes > 0 ? spent / successes : std::numeric_limits<double>::infinity();
}

std::vector<BenchmarkRun> run_benchmark(const BenchmarkOptions& o,
                                        const std::function<void(const BenchmarkRun&, int, int)>& progress,
                                        const std::atomic<bool>* cancel) {
  std::vector<BenchmarkRun> runs;
  for (const std::string& a : o.algorithms)
    for (int f : o.functions)
      for (int d : o.dims)
        for (int i : o.instances) runs.push_back(BenchmarkRun{a, f, d, i, seed_of(f, d, i), 0, {}, {}});
  const int total = static_cast<int>(runs.size());
  const int threads = std::max(1, std::min(total, o.threads > 0 ? o.threads : static_cast<int>(std::thread::hardware_concurrency())));
  std::atomic<int> next{0};
  std::atomic<bool> stop{false};
  std::mutex report;
  std::exception_ptr failed;  // the first progress callback that threw: rethrown after every thread joined
  int done = 0;
  auto worker = [&] {
    for (int k; !stop && (k = next++) < total;) {
      if (cancel && cancel->load()) break;
      run_one(o, runs[static_cast<std::size_t>(k)], cancel);
      const std::lock_guard lock(report);
      ++done;
      try {
        if (progress) progress(runs[static_cast<std::size_t>(k)], done, total);
      } catch (...) {
        if (!failed) failed = std::current_exception();
        stop = true;
      }
    }
  };
  {
    std::vector<std::jthread> pool;  // joined on the way out, also when starting one more throws
    for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
  }
  if (failed) std::rethrow_exception(failed);
  // Cancelled: the runs that did not start, and those stopped on the way, are not results.
  if (cancel && cancel->load())
    std::erase_if(runs, [](const BenchmarkRun& r) { return r.failure == "cancelled" || (r.evaluations == 0 && r.failure.empty()); });
  return runs;
}

namespace {

// The runs of one algorithm on (function, dim), in instance order.
std::vector<const BenchmarkRun*> select(const std::vector<BenchmarkRun>& runs, const std::string& algorithm, int f, int d) {
  std::vector<const BenchmarkRun*> out;
  for (const BenchmarkRun& r : runs)
    if (r.algorithm == algorithm && r.function == f && r.dim == d && r.failure.empty()) out.push_back(&r);
  return out;
}

// The ECDF of runtimes / d over every (function in [first, last], instance, target) of one algorithm in
// dimension d, on x = log10(evaluations / d) from 0 to log10(budget_per_dim) in steps of 0.1.
json ecdf(const std::vector<BenchmarkRun>& runs, const std::string& algorithm, int d, int first, int last, long long budget_per_dim) {
  std::vector<double> scaled;  // log10(runtime / d), +∞ where not reached
  int pairs = 0;
  for (const BenchmarkRun& r : runs) {
    if (r.algorithm != algorithm || r.dim != d || r.function < first || r.function > last || !r.failure.empty()) continue;
    for (double t : bbob_targets()) {
      const long long e = runtime_to(r, t);
      scaled.push_back(e >= 0 ? std::log10(static_cast<double>(e) / d) : std::numeric_limits<double>::infinity());
      ++pairs;
    }
  }
  std::sort(scaled.begin(), scaled.end());
  json xs = json::array(), ys = json::array();
  const double top = std::log10(static_cast<double>(budget_per_dim));
  for (int k = 0;; ++k) {
    const double x = std::min(top, 0.1 * k);  // from d evaluations, as COCO's plots
    const auto reached = std::upper_bound(scaled.begin(), scaled.end(), x + 1e-12) - scaled.begin();
    xs.push_back(x);
    ys.push_back(pairs > 0 ? static_cast<double>(reached) / pairs : 0.0);
    if (x >= top) break;
  }
  return {{"x", xs}, {"y", ys}, {"pairs", pairs}};
}

std::string format_ert(double ert, int d) {
  if (!std::isfinite(ert)) return "∞";
  std::ostringstream s;
  s << std::setprecision(3) << ert / d;
  return s.str();
}

}  // namespace

json benchmark_json(const BenchmarkOptions& o, const std::vector<BenchmarkRun>& runs) {
  const auto targets = bbob_targets();
  json ert = json::array(), curves = json::array(), failures = json::array();
  for (const BenchmarkRun& r : runs)
    if (!r.failure.empty())
      failures.push_back({{"algorithm", r.algorithm}, {"function", r.function}, {"dim", r.dim}, {"instance", r.instance}, {"reason", r.failure}});
  for (const std::string& a : o.algorithms)
    for (int d : o.dims) {
      for (int f : o.functions) {
        const auto sel = select(runs, a, f, d);
        json values = json::array();
        for (double t : targets) {
          const double e = expected_running_time(sel, t);
          values.push_back(std::isfinite(e) ? json(e) : json(nullptr));
        }
        int successes = 0;
        for (const BenchmarkRun* r : sel) successes += runtime_to(*r, targets.back()) >= 0 ? 1 : 0;
        ert.push_back({{"algorithm", a}, {"function", f}, {"dim", d}, {"runs", sel.size()}, {"successes", successes}, {"ert", values}});
      }
      json all = ecdf(runs, a, d, 1, opt::kBbobFunctions, o.budget_per_dim);
      all["algorithm"] = a, all["dim"] = d, all["group"] = "all";
      curves.push_back(all);
      for (const BbobGroup& g : bbob_groups()) {
        json c = ecdf(runs, a, d, g.first, g.last, o.budget_per_dim);
        c["algorithm"] = a, c["dim"] = d, c["group"] = g.name;
        curves.push_back(c);
      }
    }
  return {{"suite", "bbob"}, {"budget_per_dim", o.budget_per_dim}, {"population", o.population},
          {"targets", targets}, {"algorithms", o.algorithms}, {"functions", o.functions}, {"dims", o.dims},
          {"instances", o.instances}, {"ert", ert}, {"ecdf", curves}, {"failures", failures}};
}

namespace {

// Each output file whole or a JobError naming --out.
void check_written(const std::ofstream& out, const std::string& path) {
  if (!out) throw JobError("--out", "expected a directory where " + path + " can be written");
}

}  // namespace

void write_benchmark_outputs(const std::string& dir, const json& summary, const std::vector<BenchmarkRun>& runs) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw JobError("--out", "expected a directory that can be made, found \"" + dir + "\" (" + ec.message() + ")");
  std::ofstream js(dir + "/summary.json");
  js << summary.dump(1) << '\n';
  check_written(js, dir + "/summary.json");
  std::ofstream csv(dir + "/runs.csv");
  csv << "algorithm,function,dim,instance,evaluation,precision\n" << std::setprecision(17);
  for (const BenchmarkRun& r : runs)
    for (const opt::Improvement& i : r.improvements)
      csv << r.algorithm << ',' << r.function << ',' << r.dim << ',' << r.instance << ',' << i.evaluation << ',' << i.cost << '\n';
  check_written(csv, dir + "/runs.csv");
  // ERT / d at five targets, one row per (function, dim), one column group per algorithm.
  const std::array<int, 5> shown = {5, 15, 25, 35, 50};  // 10¹, 10⁻¹, 10⁻³, 10⁻⁵, 10⁻⁸
  std::ofstream md(dir + "/ert.md");
  md << "ERT / dimension (evaluations) to reach Δf ≤ 1e1 | 1e-1 | 1e-3 | 1e-5 | 1e-8; ∞: no run reached it. Budget "
     << summary["budget_per_dim"].get<long long>() << " × dim per run.\n\n| f | dim |";
  for (const auto& a : summary["algorithms"]) md << ' ' << a.get<std::string>() << " |";
  md << "\n|---|---|";
  for (std::size_t k = 0; k < summary["algorithms"].size(); ++k) md << "---|";
  md << '\n';
  for (int f : summary["functions"].get<std::vector<int>>())
    for (int d : summary["dims"].get<std::vector<int>>()) {
      md << "| " << f << " | " << d << " |";
      for (const auto& a : summary["algorithms"])
        for (const auto& row : summary["ert"])
          if (row["algorithm"] == a && row["function"] == f && row["dim"] == d) {
            md << ' ';
            for (std::size_t k = 0; k < shown.size(); ++k) {
              const json& e = row["ert"][shown[k]];
              md << (k ? " / " : "") << format_ert(e.is_null() ? std::numeric_limits<double>::infinity() : e.get<double>(), d);
            }
            md << " |";
          }
      md << '\n';
    }
  check_written(md, dir + "/ert.md");
  for (int d : summary["dims"].get<std::vector<int>>()) {
    std::vector<PlotSeries> series;
    for (const auto& c : summary["ecdf"])
      if (c["dim"] == d && c["group"] == "all")
        series.push_back({c["algorithm"].get<std::string>(), c["x"].get<std::vector<double>>(), c["y"].get<std::vector<double>>(), {}, {}});
    const std::string path = dir + "/ecdf_d" + std::to_string(d) + ".svg";
    std::ofstream svg(path);
    svg << svg_line_plot(series, "bbob, " + std::to_string(d) + "-D: runtimes to 51 targets, all functions and instances",
                         "log10(evaluations / dimension)", "fraction of (function, instance, target)", false,
                         std::pair{0.0, 1.0});
    check_written(svg, path);
  }
  write_coco_data(dir + "/coco", runs);  // COCO's own data format, for cocopp (job/coco_data.hpp)
}

}  // namespace cdpr
