// The command line, run as a user runs it: a real process, its stdout, stderr and exit code.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "job/job_document.hpp"
#include "job/tuning_problem.hpp"
#include "optimizer/bbob.hpp"

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Outcome {
  int code;
  std::string out, err;
};

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

Outcome run(const std::string& args, const std::string& input) {
  const auto dir = std::filesystem::temp_directory_path() / ("cdpr-cli-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "in.json") << input;
  const std::string cmd = std::string(CDPR_TUNE_BINARY) + " " + args + " < " + (dir / "in.json").string() + " > " +
                          (dir / "out").string() + " 2> " + (dir / "err").string();
  const int status = std::system(cmd.c_str());
  Outcome r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(dir / "out"), slurp(dir / "err")};
  std::filesystem::remove_all(dir);
  return r;
}

TEST(Cli, SimulatePrintsOneEntryPerScenario) {
  const Outcome r = run("simulate -", R"({"simulation": {"duration": 1},
      "scenarios": [{"name": "one"}, {"name": "two", "disturbance": {"type": "sinusoid"}}]})");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["scenarios"].size(), 2u);
  EXPECT_EQ(j["scenarios"][1]["name"], "two");
  for (const char* key : {"itae", "iae", "ise", "rmse", "mae", "min_tension", "max_tension", "infeasible_fraction",
                          "diverged"})
    EXPECT_TRUE(j["scenarios"][0]["metrics"].contains(key)) << key;
  EXPECT_TRUE(r.err.empty());
}

TEST(Cli, SeriesWritesTheFirstScenariosTimeSeries) {
  const auto csv = std::filesystem::temp_directory_path() / ("cdpr-series-" + std::to_string(::getpid()) + ".csv");
  const Outcome r = run("simulate - --series " + csv.string(), R"({"simulation": {"duration": 0.01}})");
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(csv);
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header, "t,x,y,z,xd,yd,zd,ex,ey,ez,error,T1,T2,T3,T4,infeasible");
  int rows = 0;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, 11);
  std::filesystem::remove(csv);
}

// A platform preset (model.md §9): the orientation columns after the position's.
TEST(Cli, APlatformsSeriesCarriesItsOrientation) {
  const auto csv = std::filesystem::temp_directory_path() / ("cdpr-series-p-" + std::to_string(::getpid()) + ".csv");
  const Outcome r = run("simulate - --series " + csv.string(), R"({"plant": {"preset": "ipanema-3"}, "simulation": {"duration": 0.01}})");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(nlohmann::json::parse(r.out)["scenarios"][0]["metrics"].contains("rmse_orientation"));
  std::ifstream in(csv);
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header, "t,x,y,z,qw,qx,qy,qz,xd,yd,zd,qdw,qdx,qdy,qdz,ex,ey,ez,error,theta,T1,T2,T3,T4,T5,T6,T7,T8,infeasible");
  int rows = 0;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, 11);
  std::filesystem::remove(csv);
}

class CliRejects : public ::testing::TestWithParam<std::pair<const char*, const char*>> {};

TEST_P(CliRejects, WithExitTwoAndOneLineOnStderrAndNothingOnStdout) {
  const auto& [document, path] = GetParam();
  const Outcome r = run("simulate -", document);
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(r.out.empty()) << r.out;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "exactly one line: " << r.err;
  EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
}

INSTANTIATE_TEST_SUITE_P(
    Cli, CliRejects,
    ::testing::Values(std::pair{R"({"plant": {"anchors": [[0,0,3],[4,4,3]]}})", "plant.anchors"},
                      std::pair{R"({"plant": {"anchors": [[0,0,3],[2,2,3],[4,4,3]]}})", "plant.anchors"},
                      std::pair{R"({"initial_state": {"position": [2, 2, 3.5]}})", "initial_state.position"},
                      std::pair{R"({"initial_state": {"position": [-1, 2, 1]}})", "initial_state.position"},
                      std::pair{R"({"plant": {"mass": 0}})", "plant.mass"},
                      std::pair{R"({"plant": {"mass": "5"}})", "plant.mass"},
                      std::pair{R"({"simulation": {"control_period": -0.001}})", "simulation.control_period"},
                      std::pair{R"({"simulation": {"duration": 1e5}})", "simulation"},
                      std::pair{R"({"plant": {"tension_limits": [5, 1]}})", "plant.tension_limits"},
                      std::pair{R"({"sensing": {"velocity_cutoff": 900}})", "sensing.velocity_cutoff"},
                      std::pair{R"({"simulation": {"delay_steps": -2}})", "simulation.delay_steps"},
                      std::pair{R"({"controller": {"gain_convention": "rates"}})", "controller.gain_convention"},
                      std::pair{R"({"controler": {}})", "controler"},
                      std::pair{R"({"controller": {"w": [1, 2, 3, 4]}})", "controller.w"},
                      std::pair{R"({"plant": {"mass": 1e400}})", "plant.mass"},
                      std::pair{R"({"trajectory": {"type": "line", "start": [2, 2, 1.5], "end": [4.6, 2, 1.5], "duration": 4}})",
                                "trajectory: expected a reference inside the wrench-feasible workspace"},
                      std::pair{R"({"checks": {"workspace": "warm"}})", "checks.workspace"},
                      std::pair{R"({"plant": {"preset": "cogiro"}, "controller": {"v": [1, 2, 3]}})", "controller.v"},
                      std::pair{R"({"plant": {"platform": {"attachments": [[0,0,0],[0,0,0],[0,0,0],[0,0,0]]}}})", "plant.platform"},
                      std::pair{R"({"problem": {"type": "bbob", "function": 25}})", "problem.function"},
                      std::pair{R"({"problem": {"type": "function", "name": "schwefel", "dim": 10, "shift": -300}})",
                                "problem.shift: expected a shift with x - shift inside schwefel's domain"},
                      std::pair{R"({"problem": {"type": "function", "name": "sphere", "dim": 2, "shift": [0, 150]}})",
                                "problem.shift[1]"},
                      std::pair{R"({"problem": {"type": "bbob", "function": 3, "dim": 41}})", "problem.dim"},
                      std::pair{R"({"problem": {"type": "bbob", "instance": 0}})", "problem.instance"},
                      std::pair{R"({"plant": )", "malformed JSON"}),
    [](const auto& info) {
      std::string name = "case" + std::to_string(info.index) + "_";
      for (const char* c = info.param.second; *c; ++c) name += std::isalnum(static_cast<unsigned char>(*c)) ? *c : '_';
      return name;
    });

// Found by probing (issue 17): 60 000 nested brackets crashed the CLI (exit 139) on its error
// path, and bytes that are not UTF-8 were echoed back as such.
TEST(Cli, DeepOrNonUtf8InputIsExitTwoWithOneValidLine) {
  const std::string deep = std::string(60000, '[') + std::string(60000, ']');
  for (const std::string& doc : {deep, std::string("\xff"), std::string("{\"plant\":{\"mass\":\xc3\xa9}}"),
                                 "{\"plant\":{\"actuation\":\"" + std::string(55, 'a') + "\xe2\x82\xac\xe2\x82\xac\"}}"}) {
    for (const char* command : {"simulate -", "optimize -"}) {
      const Outcome r = run(command, doc);
      EXPECT_EQ(r.code, 2) << command << ": " << r.err;
      EXPECT_TRUE(r.out.empty());
      EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "exactly one line: " << r.err;
      EXPECT_NO_THROW((void)nlohmann::json(r.err).dump()) << "not UTF-8: " << r.err;
    }
  }
}

TEST(Cli, OptimizePrintsGainsMetricsAndTheCurve) {
  const auto csv = std::filesystem::temp_directory_path() / ("cdpr-curve-" + std::to_string(::getpid()) + ".csv");
  const Outcome r = run("optimize - --curve " + csv.string(), R"({"simulation": {"duration": 0.5},
      "optimizer": {"population": 6, "iterations": 3, "parameters": ["v2", "w2", "adaptation_rate"]}})");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << "no progress lines when stderr is not a terminal: " << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"best_cost", "gains", "metrics", "evaluations", "wall_s", "threads", "per_thread",
                          "per_rank", "termination", "convergence"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["evaluations"], 18);
  // One entry per thread, each within the run's wall time; together they ran every evaluation.
  ASSERT_EQ(j["per_thread"].size(), j["threads"].get<std::size_t>());
  long long evaluated = 0;
  for (const auto& t : j["per_thread"]) {
    EXPECT_GE(t["evaluation_s"].get<double>(), 0.0);
    EXPECT_LE(t["evaluation_s"].get<double>(), j["wall_s"].get<double>());
    evaluated += t["term_evaluations"].get<long long>();
  }
  EXPECT_EQ(evaluated, 18);
  // A plain process is rank 0 alone: its threads' sums.
  ASSERT_EQ(j["per_rank"].size(), 1u);
  EXPECT_EQ(j["per_rank"][0]["rank"], 0);
  EXPECT_EQ(j["per_rank"][0]["threads"], j["threads"]);
  EXPECT_EQ(j["per_rank"][0]["term_evaluations"], 18);
  EXPECT_EQ(j["termination"], "iterations");
  ASSERT_EQ(j["gains"]["v"].size(), 3u);
  EXPECT_EQ(j["gains"]["v"][0].size(), 3u);
  EXPECT_EQ(j["gains"]["v"][0][1], 0.0);
  EXPECT_EQ(j["gains"]["v"][0][0], 12.4861);  // not tuned: the document's value
  EXPECT_TRUE(j["gains"].contains("adaptation_rate"));
  ASSERT_EQ(j["convergence"].size(), 3u);
  EXPECT_EQ(j["convergence"][2]["evaluations"], 18);
  EXPECT_EQ(j["metrics"][0]["metrics"]["itae"], j["best_cost"]);
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "iteration,evaluations,best_cost,elapsed_s");
  std::filesystem::remove(csv);

  const Outcome f = run("optimize -", R"({"problem": {"type": "function", "name": "rastrigin", "dim": 4, "shift": 1},
      "optimizer": {"population": 10, "iterations": 20}})");
  ASSERT_EQ(f.code, 0) << f.err;
  const auto fj = nlohmann::json::parse(f.out);
  EXPECT_EQ(fj["best_x"].size(), 4u);
  EXPECT_FALSE(fj.contains("gains"));
  const Outcome bad = run("optimize -", R"({"optimizer": {"population": 1}})");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("optimizer.population"), std::string::npos) << bad.err;
}

TEST(Cli, CompareWritesEveryOutputFile) {
  const auto dir = std::filesystem::temp_directory_path() / ("cdpr-cmp-" + std::to_string(::getpid()));
  const auto doc = std::filesystem::temp_directory_path() / ("cdpr-cmp-" + std::to_string(::getpid()) + ".json");
  std::ofstream(doc) << R"({"problem": {"type": "function", "name": "ackley", "dim": 3, "shift": 1},
      "optimizer": {"population": 10, "iterations": 20, "target_cost": 2}})";
  const Outcome r = run("compare " + doc.string() + " --algorithms da,pso,direct --seeds 2 --out " + dir.string(), "");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["budget"], 200);
  ASSERT_EQ(j["algorithms"].size(), 3u);
  for (const char* key : {"algorithm", "final_costs", "evaluations", "wall_s", "median", "iqr", "min", "max", "success_rate",
                          "median_evaluations_to_target", "p_value_vs_da"})
    EXPECT_TRUE(j["algorithms"][1].contains(key)) << key;
  for (const char* f : {"table.md", "table.csv", "curves.csv", "convergence.svg"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  const Outcome bad = run("compare " + doc.string() + " --algorithms da,pso3 --seeds 2", "");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--algorithms"), std::string::npos) << bad.err;
  EXPECT_EQ(run("compare " + doc.string() + " --seeds zero", "").code, 2);
  std::filesystem::remove_all(dir);
  std::filesystem::remove(doc);
}

// `presets` lists each preset with the fields it stands for; each one simulates by name alone.
TEST(Cli, PresetsListsFramesThatSimulateByName) {
  const Outcome r = run("presets", "");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_GE(j["presets"].size(), 3u);
  for (const auto& p : j["presets"]) {
    ASSERT_TRUE(p["plant"].contains("anchors")) << p.dump();
    const Outcome s = run("simulate -", R"({"simulation": {"duration": 0.5}, "plant": {"preset": )" + p["name"].dump() + "}}");
    ASSERT_EQ(s.code, 0) << s.err;
    EXPECT_EQ(nlohmann::json::parse(s.out)["checks"]["workspace"]["status"], "passed") << p["name"];
  }
  EXPECT_EQ(run("presets --all", "").code, 2);
}

TEST(Cli, WorkspaceWritesItsMapsAndRefusesABadGrid) {
  const auto dir = std::filesystem::temp_directory_path() / ("cdpr-ws-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const Outcome r = run("workspace - --grid 0.5 --csv " + (dir / "m.csv").string() + " --svg " + (dir / "m.svg").string() +
                            " --json " + (dir / "m.json").string(),
                        R"({"plant": {"preset": "cube-8"}})");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_FALSE(summary.contains("margins")) << "the summary on stdout";
  const auto full = nlohmann::json::parse(slurp(dir / "m.json"));
  ASSERT_EQ(full["margins"].size(), 7u * 7u * 7u);
  int feasible = 0;
  for (const auto& m : full["margins"]) feasible += m.is_number() && m.get<double>() >= 0;
  EXPECT_EQ(summary["feasible_node_fraction"].get<double>(), feasible / 343.0);
  EXPECT_GT(summary["feasible_fraction"].get<double>(), 0.97) << "of the volume (Halton points)";
  EXPECT_GT(feasible, 0);
  EXPECT_EQ(slurp(dir / "m.csv").rfind("x,y,z,margin\n", 0), 0u);
  EXPECT_EQ(slurp(dir / "m.svg").rfind("<svg", 0), 0u);
  std::filesystem::remove_all(dir);
  const Outcome bad = run("workspace - --grid fine", "{}");
  EXPECT_EQ(bad.code, 2);
  EXPECT_EQ(bad.err.rfind("cdpr-tune: --grid: expected", 0), 0u) << bad.err;
  EXPECT_EQ(run("workspace - --grid 0.0001", "{}").code, 2);
}

TEST(Cli, AlgorithmsListsTheRegistry) {
  const Outcome r = run("algorithms", "");
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream lines(r.out);
  std::vector<std::string> names;
  for (std::string l; std::getline(lines, l);) names.push_back(l);
  ASSERT_EQ(names.size(), 17u) << r.out;
  EXPECT_EQ(names.front(), "da");
  EXPECT_EQ(names.back(), "nsga2");
  const Outcome d = run("algorithms --details", "");
  ASSERT_EQ(d.code, 0) << d.err;
  EXPECT_EQ(d.out.rfind("da\tcdpr-tune\tcheckpoints\tsingle-objective\t", 0), 0u) << d.out;
  EXPECT_NE(d.out.find("\npso\tpagmo2\t-\tsingle-objective\t"), std::string::npos) << d.out;
  EXPECT_NE(d.out.find("\nnsga2\tpagmo2\t-\tmulti-objective\t"), std::string::npos) << d.out;
  EXPECT_NE(d.out.find("Dragonfly Algorithm (dragonfly.md), the paper's optimizer\tearly-stop:approximate\n"), std::string::npos) << d.out;
  EXPECT_NE(d.out.find("(rand/1/exp)\tearly-stop:exact\n"), std::string::npos) << d.out;
  EXPECT_NE(d.out.find("strategy\tearly-stop:none\n"), std::string::npos) << d.out;
  EXPECT_EQ(run("algorithms --json", "").code, 2);
}

// The README's realistic example parses and simulates, with a positive tension floor held at the
// paper's gains (results/real-robot-effects.md, table c, gives the same numbers).
TEST(Cli, TheRealisticExampleSimulates) {
  const Outcome r = run(std::string("simulate ") + CDPR_EXAMPLES_DIR + "/realistic-lab-cdpr.json", "");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["scenarios"].size(), 2u);
  for (const auto& s : j["scenarios"]) {
    EXPECT_FALSE(s["metrics"]["diverged"].get<bool>());
    EXPECT_GE(s["metrics"]["min_tension"].get<double>(), 5.0);
    EXPECT_GT(s["metrics"]["max_tension_rate"].get<double>(), 0.0);
  }
}

// issue 27, item 2: what given candidates cost, with the bits the problem itself gives them.
TEST(Cli, EvaluateGivesEachPointsCostAsTheProblemComputesIt) {
  const Outcome b = run("evaluate - --point 0,0,0 --point 1.5,-2,4.25",
                        R"({"problem": {"type": "bbob", "function": 3, "instance": 2, "dim": 3}})");
  ASSERT_EQ(b.code, 0) << b.err;
  const auto j = nlohmann::json::parse(b.out);
  const cdpr::opt::BbobFunction f(3, 2, 3);
  EXPECT_EQ(j["problem"]["type"], "bbob");
  EXPECT_EQ(j["f_opt"].get<double>(), f.optimum_value());
  ASSERT_EQ(j["points"].size(), 2u);
  const std::vector<double> x1 = {1.5, -2, 4.25};
  EXPECT_EQ(j["points"][1]["cost"].get<double>(), f(x1));
  EXPECT_EQ(j["points"][1]["precision"].get<double>(), f(x1) - f.optimum_value());
  EXPECT_TRUE(j["points"][1]["in_bounds"].get<bool>());

  // The tuning problem: the parameters in optimizer.parameters' order, the document's cost.
  const std::string doc = R"({"simulation": {"duration": 1}, "optimizer": {"parameters": ["v1", "w1"]}})";
  const auto csv = std::filesystem::temp_directory_path() / ("cdpr-points-" + std::to_string(::getpid()) + ".csv");
  std::ofstream(csv) << "v1,w1\n# a comment\n2.5,40\n\n9,80\n";
  const Outcome t = run("evaluate - --points " + csv.string(), doc);
  ASSERT_EQ(t.code, 0) << t.err;
  const auto k = nlohmann::json::parse(t.out);
  EXPECT_EQ(k["parameters"], nlohmann::json({"v1", "w1"}));
  ASSERT_EQ(k["points"].size(), 2u);
  const auto problem = cdpr::make_problem(cdpr::parse_job_text(doc));
  const std::vector<double> x = {9, 80};
  std::vector<double> terms;
  for (int term = 0; term < problem->terms(); ++term) terms.push_back(problem->evaluate_term(x, term));
  EXPECT_EQ(k["points"][1]["cost"].get<double>(), problem->combine(terms));

  // A point of the wrong length or a bad CSV line: exit 2, one line naming it.
  const Outcome w = run("evaluate - --point 1,2,3", doc);
  EXPECT_EQ(w.code, 2);
  EXPECT_NE(w.err.find("--point[0]: expected 2 values"), std::string::npos) << w.err;
  EXPECT_EQ(w.err.find('\n'), w.err.size() - 1) << w.err;
  std::ofstream(csv) << "1.0,2.x\n2.5,40\n";  // a mistyped first point is no header
  const Outcome h = run("evaluate - --points " + csv.string(), doc);
  EXPECT_EQ(h.code, 2);
  EXPECT_NE(h.err.find(csv.string() + ":1"), std::string::npos) << h.err;
  std::ofstream(csv) << "v1,w1\n2.5,40\n3,abc\n";
  const Outcome c = run("evaluate - --points " + csv.string(), doc);
  EXPECT_EQ(c.code, 2);
  EXPECT_NE(c.err.find(csv.string() + ":3"), std::string::npos) << c.err;
  std::filesystem::remove(csv);
  EXPECT_EQ(run("evaluate -", doc).code, 2);  // no points
}

// issue 27, item 3: the bbob suite's runs and their ERT and ECDFs, written where asked.
TEST(Cli, BenchmarkWritesItsSummaryTablesAndPlots) {
  const auto dir = std::filesystem::temp_directory_path() / ("cdpr-bbob-" + std::to_string(::getpid()));
  const Outcome r = run("benchmark --suite bbob --algorithms da,random --dims 2,3 --instances 1-3 --functions 1,3-4 "
                        "--budget-per-dim 50 --population 10 --out " + dir.string(), "");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["functions"], nlohmann::json({1, 3, 4}));
  EXPECT_EQ(j["ert"].size(), 2u * 3 * 2);  // algorithms × functions × dims
  for (const char* f : {"summary.json", "ert.md", "runs.csv", "ecdf_d2.svg", "ecdf_d3.svg"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  EXPECT_NE(slurp(dir / "ert.md").find("| 3 | 2 |"), std::string::npos);
  EXPECT_EQ(slurp(dir / "runs.csv").rfind("algorithm,function,dim,instance,evaluation,precision\n", 0), 0u);
  std::filesystem::remove_all(dir);
  const Outcome bad = run("benchmark --suite bbob --algorithms da --dims 2,50", "");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--dims: expected values from 2 to 40, found 50"), std::string::npos) << bad.err;
  EXPECT_EQ(run("benchmark --suite cec --algorithms da", "").code, 2);
}

TEST(Cli, UnknownCommandAndMissingFileAreUsageErrors) {
  EXPECT_EQ(run("frobnicate", "{}").code, 2);
  const Outcome r = run("simulate /nonexistent/job.json", "");
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(r.out.empty());
}

}  // namespace
