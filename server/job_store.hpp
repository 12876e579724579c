#pragma once
// The service's persistent store: SQLite in WAL mode in the data directory. Jobs, their documents,
// status, progress, convergence points, checkpoints (the states of algorithms that checkpoint) and results. A checkpoint and its convergence
// point are written in one transaction, so after a crash (even kill -9) the store holds a consistent
// last iteration to resume from.
#include <sqlite3.h>

#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "optimizer/run.hpp"

namespace cdpr::server {

/// The store cannot be opened or is not ours/corrupt: a start-up error, never silently replaced.
struct StoreError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A job's life: queued → running → succeeded | failed | cancelled (a restart may put a running
/// job back to queued). Stored and shown by the names of to_string.
enum class JobStatus { queued, running, succeeded, failed, cancelled };

inline constexpr JobStatus kJobStatuses[] = {JobStatus::queued, JobStatus::running, JobStatus::succeeded,
                                             JobStatus::failed, JobStatus::cancelled};
const char* to_string(JobStatus status);
/// The status named `name`, or nullopt.
std::optional<JobStatus> parse_status(std::string_view name);
/// "queued, running, succeeded, failed, cancelled", for messages.
std::string status_list();
/// succeeded, failed or cancelled: it will not change again.
bool finished(JobStatus status);

/// The store's timestamps: UTC, ISO 8601 with milliseconds ("2026-12-15T05:42:03.123Z").
std::string now_utc();

struct JobRecord {
  long long seq = 0;
  JobStatus status = JobStatus::queued;
  std::string id, kind, created_at, started_at, finished_at, note, error;
  nlohmann::json request, progress, result;
  /// Non-empty: a stored field did not decode (named here, and in `error`); the record then reads
  /// as failed, with the unreadable fields null.
  std::string corrupt;
};

/// One evaluated candidate of an optimize job (issue 28): its number in the run's evaluation order
/// (1-based), the iteration whose convergence point first counts it, its cost and its parameters.
struct StoredCandidate {
  long long evaluation = 0;
  int iteration = 0;
  double cost = 0;
  std::vector<double> x;  // empty: the stored row did not decode (`corrupt`)
  bool corrupt = false;
};

class JobStore {
 public:
  /// Opens (or creates) `data_dir/jobs.db`. Throws StoreError naming the file and the reason.
  explicit JobStore(const std::string& data_dir);
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  std::optional<JobRecord> find_by_idempotency_key(const std::string& key, std::string* request_hash);
  JobRecord insert(const std::string& id, const std::string& kind, const nlohmann::json& request,
                   const std::string& idempotency_key, const std::string& request_hash, const std::string& now);
  std::optional<JobRecord> get(const std::string& id);
  /// Newest first; seq < before (0: from the newest); at most `limit`.
  std::vector<JobRecord> list(std::optional<JobStatus> status, long long before, int limit);
  void mark_running(const std::string& id, const std::string& now, const nlohmann::json& progress);
  /// One transaction: the convergence point, the progress, (if not null) the checkpoint and the
  /// candidates evaluated since the last one (so a resumed job's candidates are exactly its own).
  void save_iteration(const std::string& id, const opt::ConvergencePoint& point, const nlohmann::json& progress,
                      const nlohmann::json& checkpoint, const std::vector<StoredCandidate>& candidates = {});
  /// The candidates of a run's last, unfinished iteration (before finish()).
  void save_candidates(const std::string& id, const std::vector<StoredCandidate>& candidates);
  /// At most `limit` candidates with evaluation > after, in evaluation order.
  std::vector<StoredCandidate> candidates(const std::string& id, long long after, int limit);
  long long candidate_count(const std::string& id);
  /// Forgets the candidates after evaluation `evaluations` (a resumed job: those of the lost iteration).
  void forget_candidates_after(const std::string& id, long long evaluations);
  void save_progress(const std::string& id, const nlohmann::json& progress);
  void finish(const std::string& id, JobStatus status, const nlohmann::json& result, const std::string& error,
              const std::string& now);
  /// Forgets convergence and checkpoint and re-queues (a job that must start again), with a note.
  void restart(const std::string& id, const std::string& note);
  void requeue(const std::string& id);
  bool remove(const std::string& id);
  std::vector<opt::ConvergencePoint> convergence(const std::string& id, int after_iteration);
  std::optional<nlohmann::json> checkpoint(const std::string& id);
  /// Queued and running jobs, oldest first (what a restarted service must pick up).
  std::vector<JobRecord> unfinished();
  std::map<JobStatus, long long> count_by_status();

 private:
  void exec(const char* sql);
  void insert_candidates(const std::string& id, const std::vector<StoredCandidate>& candidates);
  void fail_unreadable_rows();
  sqlite3* db_ = nullptr;
  std::string path_;
  std::mutex mutex_;
};

}  // namespace cdpr::server
