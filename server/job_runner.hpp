#pragma once
// Runs the service's jobs; knows no HTTP. A queue of job ids, a pool of worker threads that take
// them in order, the cancel flags of running jobs, and the counters /metrics shows. Every change to
// a job goes to the store first (job_store.hpp), then to `changed` (the service's resource cache).
// A job whose algorithm checkpoints (the registry's AlgorithmInfo::checkpoints) saves its state
// with every iteration; after a restart, recover() resumes it from there.
#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <optional>

#include "job/job_document.hpp"
#include "optimizer/algorithms.hpp"
#include "optimizer/broker.hpp"
#include "server/job_request.hpp"
#include "server/job_store.hpp"

namespace cdpr::server {

class JobRunner {
 public:
  /// `changed(id)`: called (from any thread) after the stored job changed.
  /// Every job evaluates through `broker` (compare runs and optimize runs alike). An optimize job
  /// stores its first `max_candidates` candidates, then only those that improve its best cost.
  JobRunner(JobStore& store, opt::EvaluationBroker& broker, int workers, int max_queue, long long max_candidates,
            std::function<void(const std::string&)> changed);
  ~JobRunner();
  JobRunner(const JobRunner&) = delete;
  JobRunner& operator=(const JobRunner&) = delete;

  /// Picks up what a previous process left queued or running: a running job that checkpoints is
  /// re-queued to resume; any other starts again with a note; one whose stored request no longer
  /// parses fails (never the service's start).
  void recover();
  void start();
  /// Stops the workers. Running jobs are cancelled but left "running" in the store: the next
  /// recover() resumes them (a clean stop and kill -9 end the same way).
  void stop();

  bool queue_full();
  void enqueue(const std::string& id);
  /// A running job stops before its next iteration; a queued one is finished as cancelled.
  void cancel(const std::string& id);

  bool stopping() const { return stopping_; }
  long long evaluations_total() const { return evaluations_total_; }
  long long rollouts_total() const { return rollouts_total_; }
  /// (job id, rollouts per second over its last iteration) of each running job.
  std::vector<std::pair<std::string, double>> running_rates();

 private:
  struct Running {
    std::atomic<bool> cancel{false};
    std::atomic<double> rollouts_per_s{0.0};  // written by the job's thread, read by /metrics
  };
  void worker();
  void execute(const JobRecord& job);
  nlohmann::json execute_benchmark(const std::string& id, const Request& request, Running& run, bool& cancelled);
  nlohmann::json execute_compare(const std::string& id, const Request& request, const JobDocument& job, Running& run);
  nlohmann::json execute_optimize(const std::string& id, const JobDocument& job, Running& run, std::optional<opt::AlgorithmState> resume,
                                  const std::optional<opt::ConvergencePoint>& resumed_at, bool& cancelled);

  JobStore& store_;
  opt::EvaluationBroker& broker_;
  const int workers_count_, max_queue_;
  const long long max_candidates_;
  std::function<void(const std::string&)> changed_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::string> queue_;
  std::map<std::string, std::shared_ptr<Running>> running_;
  std::vector<std::thread> workers_;
  std::atomic<bool> stopping_{false};
  std::atomic<long long> evaluations_total_{0}, rollouts_total_{0};
};

}  // namespace cdpr::server
