#pragma once
// The evaluation broker: many optimizer runs, one set of lanes and cores.
//
// Most optimizers ask for one point at a time (NLopt's, pagmo's cmaes, de, sade, abc, gwo), and a
// point alone fills one lane of an 8-lane kernel on one core. Run side by side, each in its own
// thread and blocked in its objective callback, their pending points make full chunks: the broker
// gathers every live run's pending candidates into chunks of the problem's batch_width() (never
// mixing two problems, or two cancel flags, in one chunk) and its threads, one a core, evaluate
// them, each chunk on a one-thread BatchEvaluator.
//
// A thread takes the next chunk as soon as it is free: no round, no barrier between chunks. It looks
// at the pending requests oldest first: a group with a full chunk pending gives one; a group with
// only a part-full one gives it when every live run that could add to it (a run whose last request
// was of that group, or which has made none yet) is waiting for its answer. So an idle lane is one
// that nobody could have filled, and a small job beside a large one is served in its turn (its
// runs cannot share the large job's chunks, and need not wait for them).
// (A first version ran OpenMP rounds of every pending chunk: the wait for the round's last chunk,
// and libgomp's spinning between rounds, cost a fifth of the throughput; results/performance.md.)
//
// The same bits: a candidate's cost does not depend on its lane or its neighbours (Problem's
// contract, tested for the kernel), so a run under the broker computes exactly what it computes
// alone. Only its timing changes.
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "optimizer/problem.hpp"

namespace cdpr::opt {

/// Lanes used by a group of runs (a compare job, a service job) or by the whole broker.
struct LaneCounts {
  long long evaluations = 0;  // candidates × terms evaluated
  long long chunks = 0;       // kernel calls (a chunk under one term)
  long long lanes = 0;        // lanes those calls offered: chunks × batch_width()
  /// evaluations / lanes; 1 when nothing has run.
  double occupancy() const { return lanes > 0 ? static_cast<double>(evaluations) / static_cast<double>(lanes) : 1.0; }
};

class EvaluationBroker {
 public:
  /// threads = 0: all cores. `on_thread_start` runs first in each evaluation thread (the service
  /// lowers their priority there, as it does its job threads'). With `remote` (other processes,
  /// optimizer/remote.hpp), one more thread a remote slot takes chunks of published problems as it
  /// comes free and sends each, all its terms at once, to its slot; a slower process takes fewer.
  explicit EvaluationBroker(int threads = 0, std::function<void()> on_thread_start = {},
                            RemoteEvaluator* remote = nullptr);
  /// Joins the evaluation threads; every Client must be gone.
  ~EvaluationBroker();
  EvaluationBroker(const EvaluationBroker&) = delete;
  EvaluationBroker& operator=(const EvaluationBroker&) = delete;

  int threads() const { return threads_; }
  /// Threads of the other processes behind the remote slots (0 without).
  int remote_threads() const;
  RemoteEvaluator* remote() const { return remote_; }

  /// A group's lane counts, for clients that name it; updated after each chunk.
  class Account {
   public:
    LaneCounts counts() const;

   private:
    friend class EvaluationBroker;
    std::atomic<long long> evaluations_{0}, chunks_{0}, lanes_{0};
  };

  /// One run's evaluator. The run is live, counted by the flush rule, from construction to
  /// destruction: create it in the run's thread just before the run, destroy it right after.
  /// `cancel`: once set, the run's pending candidates are skipped and its evaluate throws
  /// StopRun{cancelled} (within the chunk being computed). `problem`: the problem the run will
  /// evaluate, if known; until its first request a client without one holds back every group's
  /// part-full chunks (it could join any), a client with one only its own group's.
  class Client final : public Evaluator {
   public:
    explicit Client(EvaluationBroker& broker, const std::atomic<bool>* cancel = nullptr, Account* account = nullptr,
                    const Problem* problem = nullptr);
    ~Client() override;
    Client(const Client&) = delete;
    Client& operator=(const Client&) = delete;

    void evaluate(const Problem& problem, std::span<const double> xs, std::span<double> costs) override;
    void evaluate_objectives(const Problem& problem, std::span<const double> xs, std::span<double> fs) override;
    /// Its candidates share chunks with unbounded ones (bound +∞ there): the same bits either way.
    void evaluate_bounded(const Problem& problem, std::span<const double> xs, std::span<const double> bounds,
                          std::span<double> costs, std::span<char> stopped) override;

   private:
    friend class EvaluationBroker;
    struct Group {  // what candidates must share to share a chunk
      const Problem* problem;
      const std::atomic<bool>* cancel;
      Account* account;
      int objectives;
      bool operator==(const Group&) const = default;
    };
    Group group() const { return {problem_, cancel_, account_, objectives_}; }
    void submit(const Problem& problem, std::span<const double> xs, std::span<double> out, int M,
                std::span<const double> bounds = {}, std::span<char> stopped = {});
    bool waiting() const { return done_ < count_; }  // a request in flight (under the mutex)

    EvaluationBroker& broker_;
    const std::atomic<bool>* cancel_;
    Account* account_;
    // The request in flight (guarded by the broker's mutex).
    const Problem* problem_ = nullptr;
    std::span<const double> xs_;
    std::span<double> out_;
    std::span<const double> bounds_;  // early stop: empty, or one a candidate (and stopped_)
    std::span<char> stopped_;
    int objectives_ = 1;
    long long count_ = 0, taken_ = 0, done_ = 0;
    bool cancelled_ = false;
    std::exception_ptr failure_;
    long long failed_at_ = -1;
    std::condition_variable ready_;
  };

  /// Everything the broker has evaluated.
  LaneCounts counts() const;
  /// Each evaluation thread's work so far (term evaluations and seconds, as BatchEvaluator's).
  std::vector<BatchEvaluator::ThreadWork> thread_work() const;
  /// Runs live now.
  int live() const;

 private:
  struct Piece {  // candidates [first, first + count) of a client's request, at `at` in the chunk
    Client* client;
    long long first, count, at;
  };
  struct Chunk {  // what a thread evaluates at once: one group's candidates, at most batch_width()
    Client::Group key{};
    std::vector<double> xs, out;
    std::vector<double> bounds;  // early stop: empty, or one a candidate (+∞ for a run without)
    std::vector<char> stopped;
    std::vector<double> term_values;  // a remote slot's: the candidates' values before combine
    std::vector<Piece> pieces;
    BatchEvaluator::Segment segment;
  };
  void work(int thread);  // threads_ local threads, then one a remote slot
  // under mutex_: the next chunk to evaluate, if any (remote: of a published problem only)
  bool take(Chunk& chunk, bool remote);
  void evaluate_remotely(int slot, Chunk& chunk);  // the chunk's terms on the slot's process
  void answer_cancelled();  // under mutex_: cancelled runs' requests answered without evaluation
  bool group_waits(const Client::Group& group) const;  // under mutex_: no live run could add to it

  const int threads_;
  RemoteEvaluator* const remote_;
  mutable std::mutex mutex_;
  std::condition_variable work_;
  std::deque<Client*> pending_;  // clients with candidates not yet taken, in arrival order
  std::vector<Client*> clients_;  // the live ones
  int live_ = 0;
  bool stopping_ = false;
  LaneCounts totals_;
  std::vector<BatchEvaluator::ThreadWork> thread_work_;
  std::function<void()> on_start_;
  std::vector<std::thread> workers_;  // last: start once everything above exists
};

}  // namespace cdpr::opt
