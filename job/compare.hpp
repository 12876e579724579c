#pragma once
// `compare`: every algorithm × seed on the document's problem with one budget, summarised with
// median / IQR / success rate and a Mann–Whitney test against DA.
#include <atomic>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "job/job_document.hpp"
#include "optimizer/algorithms.hpp"
#include "optimizer/run.hpp"

namespace cdpr {

struct CompareOptions {
  std::vector<std::string> algorithms = {"da", "random"};
  int seeds = 10;  // seeds optimizer.seed, optimizer.seed + 1, …
  /// Set: the run in progress stops before its next batch and run_compare throws
  /// opt::StopRun{cancelled} (nothing is summarised).
  const std::atomic<bool>* cancel = nullptr;
};

/// One algorithm × seed. A run that threw (or met a NaN) has ok = false and the reason.
struct CompareRun {
  std::string algorithm;
  std::uint64_t seed = 0;
  bool ok = true;
  std::string reason;
  opt::Summary summary;
};

/// Runs everything (sequentially; each run uses the document's threads). Runs are not stopped at
/// optimizer.target_cost: it only defines success_rate and median_evaluations_to_target, so that
/// final costs stay comparable. `progress` is called after each run. Throws JobError for an unknown
/// algorithm or seeds < 1.
nlohmann::json run_compare(const JobDocument& job, const CompareOptions& options, std::vector<CompareRun>* runs = nullptr,
                           const std::function<void(const CompareRun&)>& progress = {});

/// The same on any problem: `base` carries DA's population and iterations (the budget), the first
/// seed and the target; "problem" in the result is `description`.
nlohmann::json compare_on(const opt::Problem& problem, const opt::AlgorithmOptions& base, int threads,
                          const nlohmann::json& description, const CompareOptions& options,
                          std::vector<CompareRun>* runs = nullptr,
                          const std::function<void(const CompareRun&)>& progress = {});

/// Writes table.md, table.csv, curves.csv (algorithm, seed, evaluations, best_cost) and
/// convergence.svg (median best cost against evaluations, interquartile band, log cost axis where
/// every cost is positive) into `dir`, creating it.
void write_compare_outputs(const std::string& dir, const nlohmann::json& result, const std::vector<CompareRun>& runs);

}  // namespace cdpr
