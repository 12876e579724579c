#include "job/coco_data.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>

#include "job/json_reader.hpp"
#include "optimizer/bbob.hpp"

namespace cdpr {

std::vector<long long> coco_evaluation_triggers(int dim, long long evaluations) {
  std::set<long long> at;
  for (int k = 0;; ++k) {  // floor(10^(k/20)): 1, 2, 3, …, as coco_observer_evaluations_trigger_first
    const auto v = static_cast<long long>(std::floor(std::pow(10.0, static_cast<double>(k) / 20.0)));
    if (v > evaluations) break;
    at.insert(v);
  }
  for (double p = 1;; p *= 10) {  // d·{1, 2, 5}·10^k, as …_trigger_second
    if (p * dim > static_cast<double>(evaluations)) break;
    for (int base : {1, 2, 5}) {
      const auto v = static_cast<long long>(p * dim * base);
      if (v <= evaluations) at.insert(v);
    }
  }
  return {at.begin(), at.end()};
}

bool coco_target_trigger(double precision, int& level, int per_decade) {
  constexpr double kTargetPrecision = 1e-8;  // COCO's log_target_precision
  if (!(precision >= 0)) return false;       // (Δf is clamped at 0 by the caller; NaN never triggers)
  const double v = precision == 0 ? kTargetPrecision / 10 : std::max(precision, kTargetPrecision);
  const int e = static_cast<int>(std::ceil(std::log10(v) * per_decade));
  if (e >= level) return false;
  level = e;
  return true;
}

namespace {

std::string printf_string(const char* format, auto... values) {
  char text[256];  // (the longest, the run header, is 190 characters)
  std::snprintf(text, sizeof text, format, values...);
  return text;
}

// "evaluations 0 Δf_best f f_best": bbob-new2's five columns without constraints or x.
std::string data_line(long long evaluations, double best_precision, double f, double f_best) {
  return printf_string("%lld 0 %+10.9e %+10.9e %+10.9e\n", evaluations, best_precision, f, f_best);
}

std::string run_header(double fopt) {
  return printf_string("%% f evaluations | g evaluations | best noise-free fitness - Fopt (%13.12e) + sum g_i+ | "
                       "measured fitness | best measured fitness or single-digit g-values | x1 | x2...\n",
                       fopt);
}

// One run's .dat and .tdat text (COCO's logger_bbob_evaluate and logger_bbob_free on its improvements).
void write_run(const BenchmarkRun& r, double fopt, std::string& dat, std::string& tdat) {
  dat += run_header(fopt);
  tdat += run_header(fopt);
  int level = INT_MAX;
  for (const opt::Improvement& i : r.improvements) {
    const double precision = std::max(i.cost, 0.0), f = fopt + i.cost;  // COCO logs max(f, f_opt) − f_opt
    // (COCO's first line is evaluation 1, where the trigger is not consulted)
    if (i.evaluation == 1 || coco_target_trigger(precision, level)) dat += data_line(i.evaluation, precision, f, std::max(f, fopt));
  }
  std::size_t next = 0;  // the improvements up to each trigger
  double best = std::numeric_limits<double>::infinity();
  const std::vector<long long> at = coco_evaluation_triggers(r.dim, r.evaluations);
  for (long long e : at) {
    for (; next < r.improvements.size() && r.improvements[next].evaluation <= e; ++next) best = r.improvements[next].cost;
    tdat += data_line(e, std::max(best, 0.0), fopt + best, std::max(fopt + best, fopt));
  }
  if (at.empty() || at.back() != r.evaluations)
    tdat += data_line(r.evaluations, std::max(best, 0.0), fopt + best, std::max(fopt + best, fopt));
}

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw JobError("--out", "expected a directory where " + path.string() + " can be written");
}

}  // namespace

void write_coco_data(const std::string& dir, const std::vector<BenchmarkRun>& runs) {
  // algorithm → function → dimension → the runs, by instance
  std::map<std::string, std::map<int, std::map<int, std::vector<const BenchmarkRun*>>>> by;
  for (const BenchmarkRun& r : runs)
    if (r.failure.empty() && !r.improvements.empty()) by[r.algorithm][r.function][r.dim].push_back(&r);
  for (auto& [algorithm, functions] : by)
    for (auto& [function, dims] : functions) {
      int first = INT_MAX;  // the file names carry the function's first instance, as COCO's do
      for (auto& [dim, list] : dims) {
        std::sort(list.begin(), list.end(), [](const BenchmarkRun* a, const BenchmarkRun* b) { return a->instance < b->instance; });
        first = std::min(first, list.front()->instance);
      }
      const std::string F = std::to_string(function), I = std::to_string(first);
      const std::filesystem::path folder = std::filesystem::path(dir) / algorithm, data = folder / ("data_f" + F);
      std::error_code ec;
      std::filesystem::create_directories(data, ec);
      if (ec) throw JobError("--out", "expected a directory that can be made, found \"" + data.string() + "\" (" + ec.message() + ")");
      std::string info;
      for (const auto& [dim, list] : dims) {
        const std::string name = "bbobexp_f" + F + "_DIM" + std::to_string(dim) + "_i" + I;
        if (!info.empty()) info += '\n';
        info += "suite = 'bbob', funcId = " + F + ", DIM = " + std::to_string(dim) +
                ", Precision = 1.000e-08, algId = '" + algorithm +
                "', coco_version = 'cdpr-tune', logger = 'bbob', data_format = 'bbob-new2'\n"
                "% cdpr-tune benchmark --suite bbob, algorithm " + algorithm + "\n"
                "data_f" + F + "/" + name + ".dat";
        std::string dat, tdat;
        for (const BenchmarkRun* r : list) {
          const double fopt = opt::BbobFunction(function, r->instance, dim).optimum_value();
          write_run(*r, fopt, dat, tdat);
          info += printf_string(", %d:%lld|%.1e", r->instance, r->evaluations, std::max(r->improvements.back().cost, 0.0));
        }
        write_file(data / (name + ".dat"), dat);
        write_file(data / (name + ".tdat"), tdat);
      }
      write_file(folder / ("bbobexp_f" + F + "_i" + I + ".info"), info + "\n");
    }
}

}  // namespace cdpr
