#pragma once
// Evaluation on other processes: what BatchEvaluator and EvaluationBroker hand out besides their own
// threads. Nothing here knows how the candidates travel (distributed/mpi_ranks.hpp does it over MPI)
// or what a problem is about: a problem is published with a description from which every other
// process rebuilds an equal problem (as pagmo serialises a problem for an island on another process).
#include <atomic>
#include <chrono>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "optimizer/problem.hpp"

namespace cdpr::opt {

/// A process behind a RemoteEvaluator stopped answering: the request it held failed. Evaluators
/// record it as the failure of every candidate of that request, so the run fails with its message.
struct RankFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// What one process (rank) has done: term evaluations (those whose values were used: a chunk that a
/// backup finished first counts for the backup's thread), the seconds its threads spent, and the
/// traffic to and from it. Timing-dependent, so never part of a result's bits.
struct RankWork {
  int rank = 0;
  int threads = 0;
  long long term_evaluations = 0;
  double seconds = 0;
  long long requests = 0;        // requests answered (a request: candidates of a chunk under some terms)
  long long bytes_sent = 0;      // to the rank
  long long bytes_received = 0;  // from the rank
  bool alive = true;
  std::string host;  // where it runs
  long long pid = 0;
  std::string lost;  // why it was lost ("" while alive)
};

class RemoteEvaluator {
 public:
  virtual ~RemoteEvaluator() = default;

  /// Requests that may be in flight at once, each held by one thread of the caller at a time.
  virtual int slots() const = 0;
  /// Threads evaluating behind the slots, over all other processes.
  virtual int threads() const = 0;
  /// Whether the process behind `slot` still answers (a lost one gets no more requests).
  virtual bool alive(int slot) const = 0;
  /// Whether `slot` should take a request now: alive, and not still computing one given up on
  /// (a slow process is sent one chunk at a time, and only once it has caught up).
  virtual bool ready(int slot) const { return alive(slot); }
  /// Whether `slot` is one beyond its process's threads (a prefetch slot: its request waits there
  /// for a thread, so that the thread need not wait for a round trip). Near a batch's end such a
  /// slot takes nothing: the last chunks go to whoever is free, not behind another.
  virtual bool prefetch(int /*slot*/) const { return false; }
  /// Called first by each thread that will send requests (one a slot): such a thread mostly waits,
  /// and an implementation may ask the system to wake it promptly.
  virtual void taker_started() const {}

  /// Makes `problem` evaluable on the other processes: each rebuilds it from `description` and
  /// must find the same dimension, bounds, terms, batch width and objectives. Throws if a process
  /// cannot (its message). Until retire(), requests may name it.
  virtual void publish(const Problem& problem, const std::string& description) = 0;
  virtual void retire(const Problem& problem) = 0;
  /// Whether `problem` is published (and so may be sent to a slot).
  virtual bool serves(const Problem& problem) const = 0;

  /// Candidates xs (count × dimension) of a published problem under terms [first_term, last_term),
  /// each with objectives M: values[(i · terms + t) · M + j] for candidate i, the t-th term of the
  /// range, objective j (the values before combine, exactly what evaluate_term_batch or
  /// evaluate_term_objectives_batch give here). An evaluation that throws on the other process
  /// comes back as failed_terms[i] (the lowest term that threw; −1, or i past the end, for a
  /// candidate that did not) and failures[i] (its message), found there candidate by candidate.
  struct Request {
    const Problem* problem = nullptr;
    std::span<const double> xs;
    int first_term = 0, last_term = 1, objectives = 1;
    /// Early stop: empty, or one bound a candidate (Problem::evaluate_term_batch_bounded; a stopped
    /// term's value comes back as +∞).
    std::span<const double> bounds;
    std::span<double> values;
    std::vector<std::string> failures;
    std::vector<int> failed_terms;
    /// Optional: the candidates' claim, shared with a thread that may compute them too (a backup of
    /// a slow rank's chunk). Whoever sets it first writes the values: evaluate sets it when the
    /// answer comes. If the other thread set it first (and called wake(slot)), evaluate returns
    /// with `abandoned` set and nothing written, and the answer, when it comes, is dropped.
    std::atomic<char>* claim = nullptr;
    bool abandoned = false;
  };
  /// Blocks until the process behind `slot` answers (or the request's give_up is set). Throws
  /// RankFailure when it stops answering.
  virtual void evaluate(int slot, Request& request) = 0;
  /// The request of `slot` may have been given up: look again.
  virtual void wake(int slot) = 0;

  /// Every process's work so far (rank 0, the caller's own, is not included).
  virtual std::vector<RankWork> rank_work() const = 0;
};

/// A problem published for as long as it lives (no-op without a remote evaluator or a description).
class Publication {
 public:
  Publication(RemoteEvaluator* remote, const Problem& problem, const std::string& description)
      : remote_(description.empty() ? nullptr : remote), problem_(&problem) {
    if (remote_) remote_->publish(problem, description);
  }
  ~Publication() {
    if (remote_) remote_->retire(*problem_);
  }
  Publication(const Publication&) = delete;
  Publication& operator=(const Publication&) = delete;

 private:
  RemoteEvaluator* remote_;
  const Problem* problem_;
};

}  // namespace cdpr::opt
