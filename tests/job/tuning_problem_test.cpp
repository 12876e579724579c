#include "job/tuning_problem.hpp"

#include <gtest/gtest.h>

#include "oracle/reference_rollout.hpp"

#include <atomic>
#include <cstdio>

#include "job/optimize.hpp"
#include "job/report.hpp"

namespace cdpr {
namespace {

TEST(TuningProblem, DefaultsAreThePapersSixGainsInTheirBounds) {
  const JobDocument job = parse_job_text("{}");
  const TuningProblem p(job);
  EXPECT_EQ(p.dimension(), 6);
  EXPECT_EQ(p.lower_bounds(), std::vector<double>(6, 0.1));
  EXPECT_EQ(p.upper_bounds(), std::vector<double>(6, 100.0));
  EXPECT_EQ(p.terms(), 1);
  // x = the paper's gains gives the same cost as simulating them: the fast path's ITAE (the one
  // simulate reports), which is the reference path's to the bit.
  const std::vector<double> paper = {12.4861, 5.8431, 11.6797, 14.6230, 149.4794, 200.0};
  EXPECT_EQ(p.evaluate_term(paper, 0), rollout(job.model, make_tables(job.model, job.scenarios[0]), job.controller).itae);
  const Metrics m = oracle::reference_rollout(job.model, job.controller, job.scenarios[0]);
  EXPECT_EQ(p.evaluate_term(paper, 0), m.itae);
}

TEST(TuningProblem, ParametersBoundsAndAggregation) {
  const JobDocument job = parse_job_text(R"({
      "controller": {"type": "afsc"},
      "simulation": {"duration": 2},
      "scenarios": [{"name": "a"}, {"name": "b", "disturbance": {"type": "sinusoid"}}],
      "cost": {"metric": "rmse", "aggregate": "max"},
      "optimizer": {"parameters": ["v2", "w2", "adaptation_rate"],
                    "bounds": {"w": [1, 300], "v2": [2, 20], "adaptation_rate": [0, 5e4]}}})");
  const TuningProblem p(job);
  EXPECT_EQ(p.lower_bounds(), (std::vector<double>{2, 1, 0}));
  EXPECT_EQ(p.upper_bounds(), (std::vector<double>{20, 300, 5e4}));
  EXPECT_EQ(p.terms(), 2);
  const std::vector<double> x = {8, 120, 2e4};
  const double a = p.evaluate_term(x, 0), b = p.evaluate_term(x, 1);
  EXPECT_EQ(p.combine(std::vector<double>{a, b}), std::max(a, b));
  const ControllerModel c = p.controller_at(x);
  EXPECT_EQ(c.v.y(), 8);
  EXPECT_EQ(c.w.y(), 120);
  EXPECT_EQ(c.fuzzy.adaptation_rate, 2e4);
  EXPECT_EQ(c.v.x(), job.controller.v.x());  // untouched
}

TEST(TuningProblem, RejectsParametersOfAnotherController) {
  try {
    parse_job_text(R"({"controller": {"type": "synergetic"}, "optimizer": {"parameters": ["v1", "kp1"]}})");
    FAIL();
  } catch (const JobError& e) {
    EXPECT_EQ(e.path(), "optimizer.parameters[1]");
    EXPECT_NE(std::string(e.what()).find("synergetic controller"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_job_text(R"({"optimizer": {"bounds": {"v": [5, 1]}}})"), JobError);
  EXPECT_THROW(parse_job_text(R"({"optimizer": {"population": 1}})"), JobError);
  EXPECT_THROW(parse_job_text(R"({"optimizer": {"algorithm": "pso2"}})"), JobError);
  EXPECT_THROW(parse_job_text(R"({"optimizer": {"variant": "matlab"}})"), JobError);
  EXPECT_THROW(parse_job_text(R"({"problem": {"type": "function", "name": "spherical"}})"), JobError);
  EXPECT_THROW(parse_job_text(R"({"problem": {"type": "function", "name": "sphere", "dim": 3, "shift": [1, 2]}})"),
               JobError);
}

// A run cancelled before its first evaluation (a service stopped just after a job started) has no
// best point: its result says so instead of reading gains from an empty vector (undefined
// behaviour, found by UBSan in results/reliability.md's sanitizer run).
TEST(TuningProblem, ARunStoppedBeforeItsFirstEvaluationReportsNoGains) {
  for (const char* algorithm : {"da", "random", "pso", "sbplx"}) {
    const JobDocument job = parse_job_text(std::string(R"({"simulation": {"duration": 0.2}, "optimizer": {"algorithm": ")") +
                                           algorithm + R"(", "population": 4, "iterations": 2}})");
    std::atomic<bool> cancel{true};
    OptimizeHooks hooks;
    hooks.control.cancel = &cancel;
    const auto out = run_optimize(job, hooks);
    EXPECT_EQ(out["termination"], "cancelled") << algorithm;
    EXPECT_EQ(out["evaluations"], 0) << algorithm;
    EXPECT_TRUE(out["gains"].is_null()) << algorithm << ": " << out.dump();
    EXPECT_TRUE(out["metrics"].empty()) << algorithm;
  }
}

// 1 vs 2 threads over (candidate × scenario) pairs: the same bits.
TEST(TuningProblem, OptimizeIsBitIdenticalOnOneAndTwoThreads) {
  const char* doc = R"({"simulation": {"duration": 1.0},
      "scenarios": [{"name": "one"}, {"name": "two", "mass_scale": 1.1, "disturbance": {"type": "sinusoid"}}],
      "optimizer": {"population": 8, "iterations": 4, "threads": %d}})";
  char one[512], two[512];
  std::snprintf(one, sizeof one, doc, 1);
  std::snprintf(two, sizeof two, doc, 2);
  auto a = run_optimize(parse_job_text(one)), b = run_optimize(parse_job_text(two));
  EXPECT_EQ(a["threads"], 1);
  EXPECT_EQ(b["threads"], 2);
  for (auto* j : {&a, &b}) {
    j->erase("wall_s");
    j->erase("per_thread");
    j->erase("per_rank");
    j->erase("threads");
    for (auto& p : (*j)["convergence"]) p.erase("elapsed_s");
  }
  EXPECT_EQ(a, b);
}

// The paper tuned with 100 × 250 = 25 000 rollouts; a 10 × 6 budget already beats its gains under our
// model, because the bounds allow v2 ≈ w2 ≈ 100, which closes the y transient much faster (model.md §7:
// only (v2, w2) shape scenario one's ITAE).
TEST(TuningProblem, SmallDaBudgetBeatsThePapersGainsOnScenarioOne) {
  for (const char* actuation : {"ideal", "cables"}) {
    const std::string doc = std::string(R"({"plant": {"actuation": ")") + actuation +
                            R"("}, "optimizer": {"population": 10, "iterations": 6, "seed": 5}})";
    const JobDocument job = parse_job_text(doc);
    const double paper = rollout(job.model, make_tables(job.model, job.scenarios[0]), job.controller).itae;
    const auto result = run_optimize(job);
    EXPECT_LT(result["best_cost"].get<double>(), paper) << actuation;
    EXPECT_EQ(result["evaluations"], 60);
    EXPECT_EQ(result["metrics"][0]["metrics"]["itae"], result["best_cost"]);
  }
}

// Issue 14, item 0: a fully constrained frame (an 8-cable cube, four anchors at the top corners and
// four at the bottom), as a new user types it, is accepted and tunes like a suspended one: DA beats
// the paper's gains on it, the best gains track without a slack or infeasible step, and every cable
// stays taut, some of them pulling downward.
// best_controller is what a document needs to run the best gains: simulated, it gives the result's
// metrics to the bit (AFSC gains and Γ tuned; AFSMC's sliding section).
TEST(TuningProblem, BestControllerRunsTheBestGains) {
  for (const char* text : {R"({"simulation": {"duration": 1}, "controller": {"fuzzy": {"width": 0.12}},
        "optimizer": {"population": 6, "iterations": 3, "parameters": ["v1", "w2", "adaptation_rate"], "threads": 1}})",
                           R"({"simulation": {"duration": 1}, "controller": {"type": "afsmc"},
        "optimizer": {"population": 6, "iterations": 3, "threads": 1}})"}) {
    nlohmann::json doc = nlohmann::json::parse(text);
    const nlohmann::json out = run_optimize(parse_job_document(doc));
    doc["controller"] = out["best_controller"];
    const nlohmann::json sim = simulate_json(parse_job_document(doc));
    EXPECT_EQ(sim["scenarios"][0]["metrics"], out["metrics"][0]["metrics"]) << out["best_controller"].dump();
  }
}

TEST(FullyConstrained, TheEightCableCubeTunesLikeASuspendedFrame) {
  const std::string cube = R"({"plant": {"anchors": [[0,0,3],[3,0,3],[3,3,3],[0,3,3],[0,0,0],[3,0,0],[3,3,0],[0,3,0]],
                                          "mass": 2.0, "tension_limits": [1.0, 500.0]},
                               "trajectory": {"type": "circle", "center": [1.5,1.5,1.5], "radius": 0.5},
                               "simulation": {"duration": 5.0},
                               "optimizer": {"population": 10, "iterations": 6, "seed": 2}})";
  const JobDocument job = parse_job_text(cube);
  ASSERT_EQ(job.model.frame.cables(), 8);
  const Metrics paper = rollout(job.model, make_tables(job.model, job.scenarios[0]), job.controller);
  EXPECT_FALSE(paper.diverged);
  const auto result = run_optimize(job);
  EXPECT_LT(result["best_cost"].get<double>(), paper.itae);
  const auto& m = result["metrics"][0]["metrics"];
  EXPECT_FALSE(m["diverged"].get<bool>());
  EXPECT_EQ(m["infeasible_fraction"], 0.0);
  EXPECT_GE(m["min_tension"].get<double>(), 1.0);
  // A suspended frame could not start here: the same point below the top anchors only, with a
  // tension floor the top cables alone cannot balance, is refused at the start pose.
  EXPECT_THROW(parse_job_text(R"({"plant": {"anchors": [[0,0,3],[3,0,3],[3,3,3],[0,3,3]], "mass": 2.0,
                                            "tension_limits": [100.0, 500.0]},
                                  "trajectory": {"type": "circle", "center": [1.5,1.5,1.5], "radius": 0.5}})"),
               JobError);
}

// Constraints (issue 12): every satisfying candidate costs less than every violating one, less
// violation costs less, divergence costs more still; aggregation over scenarios keeps that order.
TEST(Constraints, RankSatisfyingAboveViolatingAboveDiverged) {
  Constraints c;
  c.min_tension = 5.0;
  c.max_tension_rate = 1e4;
  const double limit = 10.0, duration = 20.0, bound = metric_bound(Metric::itae, limit, duration);
  Metrics ok;
  ok.itae = 0.9 * bound;  // a poor but satisfying candidate
  ok.min_tension = 6.0, ok.max_tension = 100.0, ok.max_tension_rate = 5e3;
  Metrics slightly = ok, badly = ok, diverged = ok;
  slightly.itae = 1e-9, slightly.min_tension = 4.999;
  badly.itae = 1e-9, badly.min_tension = 0.0, badly.max_tension_rate = 1e6;
  diverged.diverged = true, diverged.diverged_at = 19.9;
  const double c_ok = constrained_cost(ok, Metric::itae, limit, duration, c);
  const double c_slight = constrained_cost(slightly, Metric::itae, limit, duration, c);
  const double c_bad = constrained_cost(badly, Metric::itae, limit, duration, c);
  const double c_div = constrained_cost(diverged, Metric::itae, limit, duration, c);
  EXPECT_EQ(c_ok, ok.itae);
  EXPECT_GT(c_slight, bound);
  EXPECT_LT(c_ok, c_slight);
  EXPECT_LT(c_slight, c_bad);
  EXPECT_LT(c_bad, 1.5 * bound);
  EXPECT_LE(1.5 * bound, c_div);
  // One violating scenario among satisfying ones does not average into the satisfying range.
  const std::vector<double> mixed = {1e-9, c_slight, 1e-9}, fine = {c_ok, c_ok, c_ok};
  EXPECT_GT(aggregate_constrained(mixed, Aggregate::mean, bound), aggregate_constrained(fine, Aggregate::mean, bound));
  EXPECT_EQ(aggregate_constrained(fine, Aggregate::mean, bound), aggregate_costs(fine, Aggregate::mean));
  // The margins say by how much.
  const auto checks = check_constraints(slightly, c);
  ASSERT_EQ(checks.size(), 2u);
  EXPECT_EQ(checks[0].name, "min_tension");
  EXPECT_FALSE(checks[0].holds());
  EXPECT_NEAR(checks[0].margin, -0.001, 1e-12);
  EXPECT_TRUE(checks[1].holds());
}

// A taut-cable floor on the paper's problem: optimize reports, at the best point, whether it holds and
// by what margin; a satisfying best point costs no more than the metric's bound.
TEST(Constraints, OptimizeReportsMarginsAndParametersOnTheBox) {
  const JobDocument job = parse_job_text(R"({"simulation": {"duration": 4},
      "cost": {"constraints": {"min_tension": 2.0, "max_tension_rate": null}},
      "optimizer": {"population": 10, "iterations": 4, "seed": 3, "bounds": {"v2": [0.1, 0.2]}}})");
  const auto out = run_optimize(job);
  const auto& checks = out["metrics"][0]["constraints"];
  ASSERT_EQ(checks.size(), 1u) << out["metrics"].dump();
  EXPECT_EQ(checks[0]["name"], "min_tension");
  EXPECT_EQ(checks[0]["limit"], 2.0);
  EXPECT_EQ(checks[0]["holds"].get<bool>(), checks[0]["margin"].get<double>() >= 0);
  if (checks[0]["holds"].get<bool>()) {
    EXPECT_LE(out["best_cost"].get<double>(), metric_bound(Metric::itae, 10, 4));
  }
}

// An optimum on the box is reported: v2 searched in [0.1, 0.2] only, where larger is better, ends on
// 0.2 and is named; the untuned gains are not.
TEST(Constraints, OptimizeNamesParametersThatEndOnABound) {
  const JobDocument job = parse_job_text(R"({"simulation": {"duration": 4},
      "optimizer": {"population": 10, "iterations": 10, "seed": 3, "parameters": ["v2"],
                    "bounds": {"v2": [0.1, 0.2]}}})");
  const auto out = run_optimize(job);
  ASSERT_EQ(out["at_bounds"].size(), 1u) << out["at_bounds"].dump();
  EXPECT_EQ(out["at_bounds"][0]["parameter"], "v2");
  EXPECT_EQ(out["at_bounds"][0]["bound"], "upper");
  EXPECT_EQ(out["at_bounds"][0]["value"], 0.2);
}

// With noise, delay and lag on, the same document and seed give the same bits on 1 and 2 threads.
TEST(RealRobotEffects, SameBitsOnAnyThreadCountWithNoiseOn) {
  const char* doc = R"({"simulation": {"duration": 2, "delay_steps": 2}, "plant": {"motor": {"time_constant": 0.01}},
      "sensing": {"position_noise": 1e-4, "position_resolution": 1e-5, "velocity": "difference", "velocity_cutoff": 50},
      "scenarios": [{"name": "a", "noise_seed": 3}, {"name": "b", "noise_seed": 4, "mass_scale": 1.1}],
      "optimizer": {"population": 12, "iterations": 3, "seed": 9, "threads": %d}})";
  char one[1024], two[1024];
  std::snprintf(one, sizeof one, doc, 1);
  std::snprintf(two, sizeof two, doc, 2);
  const auto a = run_optimize(parse_job_text(one)), b = run_optimize(parse_job_text(two));
  EXPECT_EQ(a["best_cost"], b["best_cost"]);
  EXPECT_EQ(a["gains"], b["gains"]);
  EXPECT_EQ(a["metrics"], b["metrics"]);
  ASSERT_EQ(a["convergence"].size(), b["convergence"].size());
  for (std::size_t i = 0; i < a["convergence"].size(); ++i)
    EXPECT_EQ(a["convergence"][i]["best_cost"], b["convergence"][i]["best_cost"]);
  // and the noise matters: another seed, another cost
  std::string other = one;
  const std::string seed3 = "\"noise_seed\": 3";
  other.replace(other.find(seed3), seed3.size(), "\"noise_seed\": 5");
  EXPECT_NE(run_optimize(parse_job_text(other))["best_cost"], a["best_cost"]);
}

// nsga2 on the paper's problem: ITAE against the tension rate. The front is in order of ITAE with
// the rate falling, and each point's objectives are what simulating its gains gives.
TEST(MultiObjective, ParetoFrontOfItaeAgainstTensionRate) {
  const JobDocument job = parse_job_text(R"({"simulation": {"duration": 3},
      "optimizer": {"algorithm": "nsga2", "objectives": ["itae", "max_tension_rate"], "population": 16, "iterations": 6}})");
  const auto out = run_optimize(job);
  EXPECT_TRUE(out["gains"].is_null());
  EXPECT_EQ(out["objectives"], nlohmann::json({"itae", "max_tension_rate"}));
  const auto& front = out["pareto_front"];
  ASSERT_GE(front.size(), 2u) << out.dump();
  for (std::size_t i = 1; i < front.size(); ++i) {
    EXPECT_LT(front[i - 1]["objectives"]["itae"].get<double>(), front[i]["objectives"]["itae"].get<double>());
    EXPECT_GT(front[i - 1]["objectives"]["max_tension_rate"].get<double>(),
              front[i]["objectives"]["max_tension_rate"].get<double>());
  }
  JobDocument at = job;
  for (const auto& [name, value] : front[0]["parameters"].items()) {
    const ParameterRef ref = find_parameter(controller_info(at.controller.type), name);
    *ref.group->slot(at.controller, ref.axis) = value.get<double>();
  }
  const Metrics m = rollout(at.model, make_tables(at.model, at.scenarios[0]), at.controller);
  EXPECT_EQ(m.itae, front[0]["objectives"]["itae"].get<double>());
  EXPECT_EQ(m.max_tension_rate, front[0]["objectives"]["max_tension_rate"].get<double>());
}

}  // namespace
}  // namespace cdpr
