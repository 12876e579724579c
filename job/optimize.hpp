#pragma once
// `optimize`: runs the document's optimizer on its problem and renders the result, for the CLI and
// the HTTP service alike.
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>

#include "job/job_document.hpp"
#include "optimizer/algorithms.hpp"
#include "optimizer/broker.hpp"
#include "optimizer/remote.hpp"

namespace cdpr {

struct OptimizeHooks {
  opt::RunControl control;  // cancel token and per-iteration progress
  /// Called after every iteration with the algorithm's state, for algorithms that checkpoint
  /// (AlgorithmInfo::checkpoints); the others never call it.
  std::function<void(const opt::AlgorithmState&)> checkpoint;
  /// Resume from a saved state instead of starting afresh (std::invalid_argument if the algorithm
  /// cannot, or the state does not fit).
  std::optional<opt::AlgorithmState> resume;
  /// Set: the run evaluates through a client of this broker (the service's, shared by its jobs)
  /// instead of an evaluator of optimizer.threads threads of its own. The same bits either way.
  opt::EvaluationBroker* broker = nullptr;
  /// Set (and no broker): the run's batches are shared with these other processes (MPI ranks,
  /// distributed/mpi_ranks.hpp) too. A broker brings its own (EvaluationBroker::remote()).
  opt::RemoteEvaluator* remote = nullptr;
};

/// Runs the optimization; returns `cdpr-tune optimize`'s JSON (best_cost, gains or best_x, metrics,
/// evaluations, wall_s, threads, per_thread, termination, convergence) and, if asked, the summary.
nlohmann::json run_optimize(const JobDocument& job, const OptimizeHooks& hooks = {}, opt::Summary* summary = nullptr);

/// How a run was evaluated (timing only, never part of the deterministic result): the threads,
/// each thread's evaluations and seconds, and, for a run on a broker, the lanes of its chunks.
struct Execution {
  int threads = 0;
  std::vector<opt::BatchEvaluator::ThreadWork> per_thread;
  std::optional<opt::LaneCounts> lanes;
  /// Each process's part: rank 0 (this one: its threads' sums), then the other ranks, if any.
  std::vector<opt::RankWork> per_rank;
};

/// Each thread's work since `before` (thread_work() then): what a run on a shared broker did.
std::vector<opt::BatchEvaluator::ThreadWork> thread_work_since(const opt::EvaluationBroker& broker,
                                                               const std::vector<opt::BatchEvaluator::ThreadWork>& before);
/// The other ranks' work since `before` (rank_work() then), after this process's own as rank 0.
std::vector<opt::RankWork> per_rank_since(const opt::RemoteEvaluator* remote, const std::vector<opt::RankWork>& before,
                                          int threads, const std::vector<opt::BatchEvaluator::ThreadWork>& per_thread);
nlohmann::json per_rank_json(const std::vector<opt::RankWork>& ranks);
/// What a problem's other processes rebuild it from: the document as submitted ("" when there is
/// none, as for a document built in code: then it is evaluated in this process only).
std::string problem_description(const JobDocument& job);

/// The JSON of a finished run; threads, per_thread and lanes from `execution`.
nlohmann::json optimize_json(const JobDocument& job, const opt::Summary& summary, const Execution& execution);

nlohmann::json convergence_json(const std::vector<opt::ConvergencePoint>& curve);

/// One candidate x of the document's tuning problem as a result reports its best: {"controller"
/// (the document's controller with x written in, as best_controller), "metrics" (per scenario, as
/// the result's metrics; at the best x, the same bits)}; a test function: no controller, no metrics.
nlohmann::json candidate_json(const JobDocument& job, std::span<const double> x);
void write_curve_csv(std::ostream& out, const std::vector<opt::ConvergencePoint>& curve);

}  // namespace cdpr
