// The benchmark's runs in COCO's data format (job/coco_data.hpp): the triggers against COCO's own unit
// tests' published values (code-experiments/test/unit-test/test_coco_observer.c), a hand-worked run
// written line by line, and real runs read back the way COCO's post-processing reads them (the .info
// line split at ", ", ":" and "|"; a .dat run's target hits) to the runtimes the benchmark counts.
#include "job/coco_data.hpp"

#include <gtest/gtest.h>

#include <climits>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "optimizer/bbob.hpp"

namespace cdpr {
namespace {

std::string read(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  for (std::string line; std::getline(s, line);) out.push_back(line);
  return out;
}

// COCO's test_coco_observer_evaluations_trigger: dimension 2, evaluations 1..1000.
TEST(CocoData, EvaluationTriggersAreCocosOwn) {
  const std::vector<long long> coco = {1,   2,   3,   4,   5,   6,   7,   8,   10,  11,  12,  14,  15,  17,
                                       19,  20,  22,  25,  28,  31,  35,  39,  40,  44,  50,  56,  63,  70,
                                       79,  89,  100, 112, 125, 141, 158, 177, 199, 200, 223, 251, 281, 316,
                                       354, 398, 400, 446, 501, 562, 630, 707, 794, 891, 1000};
  EXPECT_EQ(coco_evaluation_triggers(2, 1000), coco);
  const std::vector<long long> small = coco_evaluation_triggers(7, 100);  // 7, 14, 35, 70 join the powers
  for (long long e : {7LL, 14LL, 35LL, 70LL, 1LL, 89LL, 100LL}) EXPECT_NE(std::find(small.begin(), small.end(), e), small.end()) << e;
  EXPECT_EQ(small.back(), 100);
}

// COCO's test_coco_observer_log_targets_trigger (10 targets per decade, precision 1e-8), its
// non-negative values: the same answers.
TEST(CocoData, TargetTriggersAreCocosOwn) {
  int level = INT_MAX;
  const std::vector<std::pair<double, bool>> coco = {{99.99999, true}, {10, true},  {1.0, true},    {10, false},
                                                     {2, false},       {1e-5, true}, {12, false},   {1e-8, true},
                                                     {1e-9, false}};
  for (const auto& [value, update] : coco) EXPECT_EQ(coco_target_trigger(value, level, 10), update) << value;
  level = INT_MAX;
  EXPECT_TRUE(coco_target_trigger(1e-9, level, 10));
  EXPECT_TRUE(coco_target_trigger(0, level, 10)) << "0 counts as 1e-9, below the precision";
}

// One run worked by hand: improvements at evaluations 1, 2, 3, 4, 10, 12, 15 of 20 in 2-D. The .dat
// has evaluation 1 (always, without consulting the levels, as COCO's logger) and each new level (100 per
// decade): 2 (49.9: the first level consulted, though evaluation 1's 50 is on it), 3 (Δf 20), not 4
// (19.99, the same level), 10, 12 (5e-9 counts as 1e-8), 15 (0). The .tdat has COCO's counts 1, 2, 3, 4, 5, 6, 7, 8, 10, 11, 12, 14,
// 15, 17, 19, 20 (the last also the run's end).
TEST(CocoData, AHandWorkedRunIsWrittenLineByLine) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "cdpr-coco-hand";
  std::filesystem::remove_all(dir);
  BenchmarkRun r;
  r.algorithm = "da", r.function = 1, r.dim = 2, r.instance = 1, r.evaluations = 20;
  r.improvements = {{1, 50.0}, {2, 49.9}, {3, 20.0}, {4, 19.99}, {10, 1e-3}, {12, 5e-9}, {15, 0.0}};
  write_coco_data(dir.string(), {r});
  const double fopt = opt::BbobFunction(1, 1, 2).optimum_value();
  const std::vector<std::string> info = lines_of(read(dir / "da" / "bbobexp_f1_i1.info"));
  ASSERT_EQ(info.size(), 3u);
  EXPECT_EQ(info[0], "suite = 'bbob', funcId = 1, DIM = 2, Precision = 1.000e-08, algId = 'da', coco_version = "
                     "'cdpr-tune', logger = 'bbob', data_format = 'bbob-new2'");
  EXPECT_EQ(info[1].substr(0, 1), "%");
  EXPECT_EQ(info[2], "data_f1/bbobexp_f1_DIM2_i1.dat, 1:20|0.0e+00");
  const std::vector<std::string> dat = lines_of(read(dir / "da" / "data_f1" / "bbobexp_f1_DIM2_i1.dat"));
  char header[64];
  std::snprintf(header, sizeof header, "(%13.12e)", fopt);
  ASSERT_EQ(dat.size(), 7u);
  EXPECT_NE(dat[0].find(header), std::string::npos) << dat[0];
  auto line = [&](long long e, double d) {
    char text[160];
    std::snprintf(text, sizeof text, "%lld 0 %+10.9e %+10.9e %+10.9e", e, d, fopt + d, fopt + d);
    return std::string(text);
  };
  EXPECT_EQ(dat[1], line(1, 50.0));
  EXPECT_EQ(dat[2], line(2, 49.9));
  EXPECT_EQ(dat[3], line(3, 20.0));
  EXPECT_EQ(dat[4], line(10, 1e-3));
  EXPECT_EQ(dat[5], line(12, 5e-9));
  EXPECT_EQ(dat[6], line(15, 0.0));
  const std::vector<std::string> tdat = lines_of(read(dir / "da" / "data_f1" / "bbobexp_f1_DIM2_i1.tdat"));
  const std::vector<std::pair<long long, double>> expected = {
      {1, 50}, {2, 49.9}, {3, 20}, {4, 19.99}, {5, 19.99}, {6, 19.99}, {7, 19.99}, {8, 19.99}, {10, 1e-3},
      {11, 1e-3}, {12, 5e-9}, {14, 5e-9}, {15, 0}, {17, 0}, {19, 0}, {20, 0}};
  ASSERT_EQ(tdat.size(), expected.size() + 1);
  for (std::size_t k = 0; k < expected.size(); ++k) EXPECT_EQ(tdat[k + 1], line(expected[k].first, expected[k].second)) << k;
  std::filesystem::remove_all(dir);
}

struct ParsedRun {
  int instance;
  long long evaluations;
  std::vector<std::pair<long long, double>> hits;  // the .dat's (evaluation, Δf_best)
  long long tdat_last = 0;
};

// The files read back as cocopp reads them: the .info's third line split at ", " (the data file, then
// "instance:evaluations|Δf" per run), the .dat split into runs at its "%" lines, columns 1 and 3.
std::vector<ParsedRun> parse(const std::filesystem::path& folder, int function, int dim) {
  std::vector<ParsedRun> out;
  const std::vector<std::string> info = lines_of(read(folder / ("bbobexp_f" + std::to_string(function) + "_i1.info")));
  for (std::size_t b = 0; b + 2 < info.size(); b += 3) {
    if (info[b].find("DIM = " + std::to_string(dim) + ",") == std::string::npos) continue;
    std::stringstream parts(info[b + 2]);
    std::string file, item;
    std::getline(parts, file, ',');
    while (std::getline(parts, item, ',')) {
      ParsedRun r{};
      std::sscanf(item.c_str(), " %d:%lld|", &r.instance, &r.evaluations);
      out.push_back(r);
    }
    for (const char* ext : {".dat", ".tdat"}) {
      const std::string path = (folder / file).replace_extension(ext).string();
      int run = -1;
      for (const std::string& line : lines_of(read(path))) {
        if (line.rfind("%", 0) == 0) {
          ++run;
          continue;
        }
        long long e = 0, g = 0;
        double d = 0;
        std::sscanf(line.c_str(), "%lld %lld %lf", &e, &g, &d);
        if (std::string(ext) == ".dat") out[static_cast<std::size_t>(run)].hits.push_back({e, d});
        else out[static_cast<std::size_t>(run)].tdat_last = e;
      }
    }
  }
  return out;
}

// Real runs (DA and CMA-ES on f1, f8 and f15 in 2-D and 5-D, instances 1–3, 200·d evaluations): read
// back, every run's runtime to each of COCO's 51 targets is the benchmark's own (runtime_to), the
// .info lists each run with its evaluations, and its .tdat ends at its last evaluation (cocopp checks
// that the two agree).
TEST(CocoData, RealRunsReadBackToTheBenchmarksRuntimes) {
  BenchmarkOptions o;
  o.algorithms = {"da", "cmaes"}, o.functions = {1, 8, 15}, o.dims = {2, 5}, o.instances = {1, 2, 3};
  o.budget_per_dim = 200, o.population = 10, o.threads = 2;
  ASSERT_FALSE(o.validate());
  const std::vector<BenchmarkRun> runs = run_benchmark(o);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "cdpr-coco-real";
  std::filesystem::remove_all(dir);
  write_coco_data(dir.string(), runs);
  const auto targets = bbob_targets();
  int checked = 0, reached = 0;
  for (const std::string& a : o.algorithms)
    for (int f : o.functions)
      for (int d : o.dims) {
        const std::vector<ParsedRun> parsed = parse(dir / a, f, d);
        ASSERT_EQ(parsed.size(), 3u) << a << " f" << f << " " << d << "-D";
        for (const ParsedRun& p : parsed) {
          const BenchmarkRun* run = nullptr;
          for (const BenchmarkRun& r : runs)
            if (r.algorithm == a && r.function == f && r.dim == d && r.instance == p.instance) run = &r;
          ASSERT_TRUE(run);
          EXPECT_EQ(p.evaluations, run->evaluations);
          EXPECT_EQ(p.tdat_last, run->evaluations);
          ASSERT_FALSE(p.hits.empty());
          EXPECT_EQ(p.hits.front().first, 1);
          for (double t : targets) {
            long long from_file = -1;
            for (const auto& [e, delta] : p.hits)
              if (delta <= t) {
                from_file = e;
                break;
              }
            const long long exact = runtime_to(*run, t);
            // (a Δf within the 10 printed digits of a target may read as reaching it)
            bool near = false;
            for (const opt::Improvement& i : run->improvements) near |= std::abs(i.cost - t) <= 1e-9 * t;
            if (!near) {
              EXPECT_EQ(from_file, exact) << a << " f" << f << " " << d << "-D i" << p.instance << " target " << t;
            }
            ++checked;
            reached += exact > 0;
          }
        }
      }
  EXPECT_EQ(checked, 2 * 3 * 2 * 3 * 51);
  EXPECT_GT(reached, checked / 4) << "targets reached and not, both checked";
  EXPECT_LT(reached, checked);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace cdpr
