#pragma once
// `compare`: every algorithm × seed on the document's problem with one budget, summarised with
// median / IQR / success rate and a Mann–Whitney test against DA.
#include <atomic>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "job/job_document.hpp"
#include "optimizer/algorithms.hpp"
#include "optimizer/broker.hpp"
#include "optimizer/run.hpp"

namespace cdpr {

struct CompareOptions {
  std::vector<std::string> algorithms = {"da", "random"};
  int seeds = 10;  // seeds optimizer.seed, optimizer.seed + 1, …
  /// Runs at a time, each in its own thread, their evaluations gathered by one evaluation broker
  /// (optimizer/broker.hpp). 0: 4 × batch width × the broker's threads, at most 256 (64 on 2 cores): while a
  /// thread computes one chunk of serial runs, the next chunks' runs are already waiting (measured
  /// in results/performance.md: 16 runs on 2 cores keep 72 % of DA's rate, 32 runs 95 %, 64 100 %).
  int concurrency = 0;
  /// Set: every run stops at its next evaluation (the chunk being computed finishes) and
  /// run_compare throws opt::StopRun{cancelled} once every run's thread has joined (nothing is
  /// summarised).
  const std::atomic<bool>* cancel = nullptr;
  /// Keep, per run, every candidate that improved its best cost (CompareRun::improvements): what
  /// the service stores of a compare job's candidates (issue 28).
  bool record_improvements = false;

  /// The first broken rule, named as a compare job's request fields are (`algorithms`,
  /// `algorithms[i]`, `seeds`, `concurrency`; the CLI says them as its flags): at least one
  /// algorithm, each a name of the registry; seeds ≥ 1; concurrency ≥ 0. The service's bounds on a
  /// request (seeds ≤ 1000, concurrency ≤ 256) are its caps, not these rules.
  std::optional<FieldError> validate() const;
  /// With optimizer.early_stop: every algorithm must take it (a comparison where some runs are cut
  /// and some are not would compare their wall times unfairly), or its `algorithms[i]` is named.
  std::optional<FieldError> validate_early_stop(bool early_stop) const;
};

/// One algorithm × seed. A run that threw (or met a NaN) has ok = false and the reason.
struct CompareRun {
  int index = 0;  // its place among the compare's runs: algorithm by algorithm, seed by seed
  std::string algorithm;
  std::uint64_t seed = 0;
  bool ok = true;
  std::string reason;
  opt::Summary summary;
  /// With CompareOptions::record_improvements: each candidate that improved the run's best cost,
  /// its evaluation number in the run (1-based), cost and parameters, in order.
  struct Improvement {
    long long evaluation = 0;
    double cost = 0;
    std::vector<double> x;
  };
  std::vector<Improvement> improvements;
};

/// The problem as results describe it: {"type": "tuning", parameters, scenarios, metric, aggregate},
/// {"type": "function", name, dim, shift, bounds} or {"type": "bbob", function, name, instance, dim,
/// bounds, f_opt}.
nlohmann::json describe_problem(const JobDocument& job);

/// Runs everything, `concurrency` runs at a time on one evaluation broker: `broker` if given (the
/// service's, shared by its jobs), else one of optimizer.threads threads. Each run's result is
/// bit-identical to the same run alone. Runs are not stopped at optimizer.target_cost: it only
/// defines success_rate and median_evaluations_to_target, so that final costs stay comparable.
/// `progress` is called in the caller's thread after each run, in the order they finish; if it
/// throws, every run is cancelled and joined and the exception goes on. Throws JobError where
/// options.validate() finds a broken rule.
nlohmann::json run_compare(const JobDocument& job, const CompareOptions& options, std::vector<CompareRun>* runs = nullptr,
                           const std::function<void(const CompareRun&)>& progress = {},
                           opt::EvaluationBroker* broker = nullptr, opt::RemoteEvaluator* remote = nullptr);

/// The same on any problem: `base` carries DA's population and iterations (the budget), the first
/// seed and the target; "problem" in the result is `description`.
nlohmann::json compare_on(const opt::Problem& problem, const opt::AlgorithmOptions& base, opt::EvaluationBroker& broker,
                          const nlohmann::json& description, const CompareOptions& options,
                          std::vector<CompareRun>* runs = nullptr,
                          const std::function<void(const CompareRun&)>& progress = {});

/// Writes table.md, table.csv, curves.csv (algorithm, seed, evaluations, best_cost) and
/// convergence.svg (median best cost against evaluations, interquartile band, log cost axis where
/// every cost is positive) into `dir`, creating it.
void write_compare_outputs(const std::string& dir, const nlohmann::json& result, const std::vector<CompareRun>& runs);

}  // namespace cdpr
