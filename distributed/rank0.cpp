// Rank 0: the other ranks as a RemoteEvaluator (distributed/roles.hpp). Its communication thread makes
// every MPI call after the workers' hellos; the takers' threads queue requests and wait.
#include <mpi.h>

#include <algorithm>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "distributed/roles.hpp"
#include "distributed/transport.hpp"
#include "distributed/wire.hpp"

namespace cdpr::mpi {
namespace {

using namespace transport;
using namespace wire;

class MpiRanks final : public Rank0 {
 public:
  MpiRanks(int size, const RanksOptions& options) : options_(options) {
    // Every worker says hello first (its threads), on this thread, before the communication thread.
    for (int r = 1; r < size; ++r) {
      MPI_Status status;
      MPI_Probe(r, tag_hello, MPI_COMM_WORLD, &status);
      int n = 0;
      MPI_Get_count(&status, MPI_BYTE, &n);
      std::vector<char> bytes(static_cast<std::size_t>(n));
      MPI_Recv(bytes.data(), n, MPI_BYTE, r, tag_hello, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      const wire::Hello hello = wire::decode_hello(bytes);
      Worker w;
      w.work.rank = r;
      w.work.threads = hello.threads;
      w.pid = hello.pid;
      w.host = hello.host;
      w.work.bytes_received = n;
      w.heard = Clock::now();
      for (int k = 0; k < w.work.threads + options_.prefetch; ++k) {
        slot_prefetch_.push_back(k >= w.work.threads);
        slot_behind_.push_back(0);
        slot_rank_.push_back(r);
        slot_ready_.emplace_back();
      }
      threads_ += w.work.threads;
      workers_.push_back(std::move(w));
    }
    thread_ = std::thread([this] { communicate(); });
  }

  ~MpiRanks() override { stop(); }

  void stop() override {
    {
      std::lock_guard lock(mutex_);
      if (stopping_) return;
      stopping_ = true;
      stop_deadline_ = Clock::now() + options_.timeout;
      for (Worker& w : workers_)
        if (w.alive) queue(w, tag_stop, {});
    }
    wake_.notify_one();
    thread_.join();
  }

  bool lost_any() const override {
    std::lock_guard lock(mutex_);
    return std::any_of(workers_.begin(), workers_.end(), [](const Worker& w) { return !w.alive; });
  }

  int slots() const override { return static_cast<int>(slot_rank_.size()); }
  void taker_started() const override { prompt_wakeups(); }
  bool prefetch(int slot) const override { return slot_prefetch_[static_cast<std::size_t>(slot)]; }
  int threads() const override { return threads_; }
  bool alive(int slot) const override {
    std::lock_guard lock(mutex_);
    return worker(slot_rank_[static_cast<std::size_t>(slot)]).alive;
  }
  bool ready(int slot) const override {
    std::lock_guard lock(mutex_);
    return worker(slot_rank_[static_cast<std::size_t>(slot)]).alive && slot_behind_[static_cast<std::size_t>(slot)] == 0;
  }

  void publish(const opt::Problem& problem, const std::string& description) override {
    std::unique_lock lock(mutex_);
    if (published_problems_.count(&problem)) throw std::logic_error("publish: the problem is published already");
    Publication& pub = published_problems_[&problem];
    pub.id = next_id_++;
    pub.fingerprint = fingerprint(problem);
    for (Worker& w : workers_) {
      if (!w.alive) continue;
      if (w.outstanding++ == 0) w.heard = Clock::now();  // silence before this does not count
      queue(w, tag_publish, wire::encode(wire::Publish{pub.id, description}));
    }
    wake_.notify_one();
    const auto answered = [&] {
      for (const Worker& w : workers_)
        if (w.alive && !pub.answers.count(w.work.rank)) return false;
      return true;
    };
    published_.wait(lock, answered);
    std::string error;
    for (const auto& [rank, answer] : pub.answers)
      if (!answer.empty() && error.empty()) error = "rank " + std::to_string(rank) + " cannot evaluate the problem: " + answer;
    if (!error.empty()) {
      for (Worker& w : workers_)
        if (w.alive) queue(w, tag_retire, wire::encode(wire::Retire{pub.id}));
      published_problems_.erase(&problem);
      wake_.notify_one();
      throw std::runtime_error(error);
    }
    pub.ready = true;
  }

  void retire(const opt::Problem& problem) override {
    std::lock_guard lock(mutex_);
    const auto it = published_problems_.find(&problem);
    if (it == published_problems_.end()) return;
    for (Worker& w : workers_)
      if (w.alive) queue(w, tag_retire, wire::encode(wire::Retire{it->second.id}));
    published_problems_.erase(it);
    wake_.notify_one();
  }

  bool serves(const opt::Problem& problem) const override {
    std::lock_guard lock(mutex_);
    const auto it = published_problems_.find(&problem);
    return it != published_problems_.end() && it->second.ready;
  }

  void evaluate(int slot, Request& request) override {
    const opt::Problem& problem = *request.problem;
    const long long count = static_cast<long long>(request.xs.size()) / problem.dimension();
    const int terms = request.last_term - request.first_term;
    if (request.values.size() != static_cast<std::size_t>(count * terms * request.objectives))
      throw std::invalid_argument("remote evaluate: values is not count × terms × objectives");
    request.failures.clear();
    request.failed_terms.clear();
    request.abandoned = false;
    std::unique_lock lock(mutex_);
    Worker& w = worker(slot_rank_[static_cast<std::size_t>(slot)]);
    if (!w.alive) throw opt::RankFailure(w.lost);
    const auto pub = published_problems_.find(&problem);
    if (pub == published_problems_.end() || !pub->second.ready)
      throw std::logic_error("remote evaluate: the problem is not published");
    const long long id = next_id_++;
    wire::Bytes m = wire::encode_evaluate(id, pub->second.id, request.first_term, request.last_term, request.objectives, request.xs,
                                          request.bounds);
    const bool idle = w.outstanding++ == 0;
    if (idle) w.heard = Clock::now();
    Pending& p = pending_[id];
    p.request = &request;
    p.rank = w.work.rank;
    p.slot = slot;
    p.sent = Clock::now();
    p.evaluations = count * terms;
    queue(w, tag_evaluate, std::move(m));
    // A rank with nothing to do gets it now; one still busy, when the communication thread next
    // wakes (its answer is due by then): one wake-up a request less, on the core rank 0 evaluates on.
    if (idle) wake_.notify_one();
    const auto claimed = [&] { return request.claim && request.claim->load() != 0; };
    slot_ready_[static_cast<std::size_t>(slot)].wait(lock, [&] { return p.done || claimed(); });
    if (!p.done) {  // finished elsewhere: the answer, when it comes, is dropped (handle erases it)
      p.abandoned = p.done = true;
      ++slot_behind_[static_cast<std::size_t>(slot)];
      request.abandoned = true;
      return;
    }
    const std::exception_ptr failure = p.failure;
    pending_.erase(id);
    if (failure) std::rethrow_exception(failure);
  }

  void wake(int slot) override {
    std::lock_guard lock(mutex_);
    slot_ready_[static_cast<std::size_t>(slot)].notify_all();
  }

  std::vector<opt::RankWork> rank_work() const override {
    std::lock_guard lock(mutex_);
    std::vector<opt::RankWork> out;
    for (const Worker& w : workers_) {
      out.push_back(w.work);
      out.back().alive = w.alive;
      out.back().host = w.host;
      out.back().pid = w.pid;
      out.back().lost = w.lost;
    }
    return out;
  }

 private:
  struct Worker {
    opt::RankWork work;
    long long pid = 0;
    std::string host;
    bool alive = true;
    std::string lost;  // why, once lost
    int outstanding = 0;  // requests and publications it holds
    Clock::time_point heard, pinged;
    double seconds_per_evaluation = 0;  // its evaluating threads', a moving average: when an answer is due
    bool stopped = false;               // it said so, after stop()
  };
  struct Pending {
    Request* request = nullptr;
    int rank = 0, slot = 0;
    bool done = false;
    bool abandoned = false;  // its taker went on without it: no one reads `request` any more
    std::exception_ptr failure;
    Clock::time_point sent;
    long long evaluations = 0;  // term evaluations asked
  };
  struct Publication {
    long long id = 0;
    std::vector<double> fingerprint;
    std::map<int, std::string> answers;  // rank → "" (built, equal) or why not
    bool ready = false;
  };
  struct Outgoing {
    int rank, tag;
    std::vector<char> bytes;
  };

  Worker& worker(int rank) { return workers_[static_cast<std::size_t>(rank - 1)]; }
  const Worker& worker(int rank) const { return workers_[static_cast<std::size_t>(rank - 1)]; }

  void queue(Worker& w, int tag, std::vector<char> bytes) {  // under mutex_
    w.work.bytes_sent += static_cast<long long>(bytes.size());
    outbox_.push_back(Outgoing{w.work.rank, tag, std::move(bytes)});
  }

  void answer(Pending& p) {  // under mutex_
    p.done = true;
    slot_ready_[static_cast<std::size_t>(p.slot)].notify_all();
  }

  // Under mutex_: a rank stopped answering. What it held fails; it gets nothing more.
  void lose(Worker& w, const std::string& why) {
    w.alive = false;
    w.lost = "rank " + std::to_string(w.work.rank) + " (host " + w.host + ", pid " + std::to_string(w.pid) + ") " + why +
             "; it gets no more work";
    for (auto it = pending_.begin(); it != pending_.end();) {
      Pending& p = it->second;
      if (p.rank == w.work.rank && p.abandoned) {
        it = pending_.erase(it);
        continue;
      }
      if (p.rank == w.work.rank && !p.done) {
        p.failure = std::make_exception_ptr(opt::RankFailure(w.lost));
        answer(p);
      }
      ++it;
    }
    published_.notify_all();
  }

  void handle(int rank, int tag, const std::vector<char>& bytes) {  // under mutex_
    if (rank < 1 || rank > static_cast<int>(workers_.size())) return;
    Worker& w = worker(rank);
    if (!w.alive) return;  // a lost rank stays lost, even if it wakes up
    w.heard = Clock::now();
    w.work.bytes_received += static_cast<long long>(bytes.size());
    if (tag == tag_result) {
      on_result(w, rank, bytes);
    } else if (tag == tag_ready) {
      on_ready(w, rank, bytes);
    } else if (tag == tag_stopped) {
      w.stopped = true;
    }  // tag_pong: being heard is all it says
  }

  // Under mutex_: a chunk's answer. Its rank's timing first; then, unless its taker went on without
  // it or a backup answered first, the values and failures into the request.
  void on_result(Worker& w, int rank, const wire::Bytes& bytes) {
    wire::Result m;
    try {
      m = wire::decode_result(bytes);
    } catch (const std::exception&) {
      return;  // no head, no request to answer: the rank's silence will tell
    }
    const auto it = pending_.find(m.request);
    if (it == pending_.end()) return;
    Pending& p = it->second;
    w.work.seconds += m.seconds;
    ++w.work.requests;
    --w.outstanding;
    if (m.term_evaluations > 0) {  // the rank's own time, not the round trip: a late poll must not make the next later
      const double per = m.seconds / static_cast<double>(m.term_evaluations);
      w.seconds_per_evaluation = w.seconds_per_evaluation > 0 ? 0.8 * w.seconds_per_evaluation + 0.2 * per : per;
    }
    if (p.abandoned) {  // its taker went on with a backup's values
      --slot_behind_[static_cast<std::size_t>(p.slot)];
      pending_.erase(it);
      return;
    }
    Request& r = *p.request;
    if (r.claim && r.claim->exchange(1) != 0) {  // a backup finished first: its values are used
      r.abandoned = true;
      answer(p);
      return;
    }
    w.work.term_evaluations += m.term_evaluations;
    const std::string malformed = !m.malformed.empty() ? m.malformed
                                  : m.values.size() != r.values.size() ? "malformed message: array size" : "";
    if (!malformed.empty()) {
      p.failure = std::make_exception_ptr(opt::RankFailure("rank " + std::to_string(rank) + ": " + malformed));
    } else {
      std::copy(m.values.begin(), m.values.end(), r.values.begin());
      for (wire::Failure& f : m.failures) {
        const auto i = static_cast<std::size_t>(f.candidate);
        if (r.failures.size() <= i) r.failures.resize(i + 1), r.failed_terms.resize(i + 1, -1);
        r.failures[i] = std::move(f.what);
        r.failed_terms[i] = f.term;
      }
    }
    answer(p);
  }

  // Under mutex_: a rank's answer to a publication (its fingerprint must be rank 0's).
  void on_ready(Worker& w, int rank, const wire::Bytes& bytes) {
    wire::Ready m;
    try {
      m = wire::decode_ready(bytes);
    } catch (const std::exception& e) {
      m.error = e.what();
    }
    --w.outstanding;
    for (auto& [problem, pub] : published_problems_)
      if (pub.id == m.problem) {
        if (m.error.empty() && m.fingerprint != pub.fingerprint)
          m.error = "it built a problem of another dimension, bounds, terms, batch width or objectives";
        pub.answers[rank] = m.error;
        published_.notify_all();
      }
  }

  // Under mutex_: pings a rank that holds work and has been silent; loses one silent too long.
  void heartbeats() {
    const auto now = Clock::now();
    for (Worker& w : workers_) {
      if (!w.alive || w.outstanding == 0) continue;
      const auto silent = now - w.heard;
      if (silent > options_.timeout) {
        char seconds[32];
        std::snprintf(seconds, sizeof seconds, "%g", static_cast<double>(options_.timeout.count()) / 1000.0);
        lose(w, std::string("did not answer for ") + seconds + " s (stopped, swapped out or cut off)");
      } else if (silent > options_.heartbeat && now - w.pinged > options_.heartbeat) {
        queue(w, tag_ping, {});
        w.pinged = now;
      }
    }
  }

  // Under mutex_: how long to sleep before the next poll while requests are in flight. A rank
  // answers its requests in order, its threads one each; so the k-th request in flight is due when
  // a thread is free for it (the one before it on that thread is due) plus its own evaluations at
  // the rank's recent seconds per evaluation. Asleep until 0.1 ms before the first answer is due
  // (an early answer waits, but its rank has its next request queued: prefetch), then polls spaced
  // by an eighth of how late the answer is, 0.1 to 1 ms (a slow rank's answer is not worth 10 000
  // wake-ups a second). Each wake-up costs rank 0's evaluating thread ~20 µs of its core here.
  std::chrono::microseconds until_due() const {
    using us = std::chrono::microseconds;
    const auto now = Clock::now();
    auto due = Clock::time_point::max();
    std::vector<Clock::time_point>& free = due_scratch_;
    int rank = 0;
    // (An abandoned request, its answer not yet come, still occupies its rank's thread.)
    const auto open = [](const Pending& p) { return !p.done || p.abandoned; };
    for (const auto& [id, p] : pending_) {  // by id: in the order sent
      if (!open(p)) continue;
      const Worker& w = worker(p.rank);
      if (rank != p.rank) {  // the ranks' requests are interleaved; each rank is looked at once
        bool seen = false;
        for (const auto& [id2, q] : pending_) {
          if (id2 >= id) break;
          seen = seen || (open(q) && q.rank == p.rank);
        }
        if (seen) continue;
        rank = p.rank;
        free.assign(static_cast<std::size_t>(w.work.threads), Clock::time_point::min());
        for (auto it = pending_.find(id); it != pending_.end(); ++it) {
          const Pending& q = it->second;
          if (!open(q) || q.rank != p.rank) continue;
          auto& thread = *std::min_element(free.begin(), free.end());
          const double expected = w.seconds_per_evaluation * static_cast<double>(q.evaluations);
          thread = std::max(thread, q.sent) +
                   std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(expected));
          due = std::min(due, thread);
        }
      }
    }
    if (due == Clock::time_point::max()) return us(100000);
    const auto early = std::chrono::duration_cast<us>(due - now) - us(100);  // a queued request leaves by then
    if (early > us(0)) return std::max(us(40), early);
    return std::clamp(std::chrono::duration_cast<us>(now - due) / 8, us(20), us(1000));
  }

  // Every MPI call after the constructor: sends what is queued, receives what has come, pings.
  void communicate() {
    communication_thread();
    Sends sends;
    std::vector<char> buffer;
    Backoff backoff(std::chrono::microseconds(500));
    std::unique_lock lock(mutex_);
    while (true) {
      std::deque<Outgoing> out;
      out.swap(outbox_);
      lock.unlock();
      for (Outgoing& o : out) sends.start(o.rank, o.tag, std::move(o.bytes));
      const bool any = receive_all(buffer, [&](int source, int tag, const std::vector<char>& bytes) {
        std::lock_guard relock(mutex_);
        handle(source, tag, bytes);
      });
      lock.lock();
      const bool sending = sends.progress([&](int rank) { return worker(rank).alive; });
      heartbeats();
      if (stopping_ && outbox_.empty()) {
        bool all = true;
        for (Worker& w : workers_) all = all && (!w.alive || w.stopped);
        if (all && !sending) return;
        if (Clock::now() > stop_deadline_) {
          for (Worker& w : workers_)
            if (w.alive && !w.stopped) lose(w, "did not stop when told to");
          return;
        }
      }
      if (!outbox_.empty()) continue;
      if (any || !out.empty()) backoff.reset();
      if (!pending_.empty()) {
        wake_.wait_for(lock, std::min(until_due(), std::chrono::microseconds(options_.heartbeat)));
      } else {
        const bool busy = sending || std::any_of(workers_.begin(), workers_.end(),
                                                 [](const Worker& w) { return w.alive && w.outstanding > 0; });
        wake_.wait_for(lock, busy || stopping_ ? backoff.next() : std::chrono::microseconds(100000));
      }
    }
  }

  const RanksOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;       // the communication thread: something queued, or stop
  std::condition_variable published_;  // publish(): a rank answered or was lost
  std::vector<Worker> workers_;        // rank r at r − 1
  std::vector<int> slot_rank_;         // each slot's rank: threads + prefetch slots a rank
  std::vector<bool> slot_prefetch_;
  std::vector<int> slot_behind_;  // requests given up on that the slot's rank has not answered yet
  std::deque<std::condition_variable> slot_ready_;
  int threads_ = 0;
  std::map<long long, Pending> pending_;  // requests in flight, by id
  mutable std::vector<Clock::time_point> due_scratch_;  // until_due's
  std::deque<Outgoing> outbox_;
  std::map<const opt::Problem*, Publication> published_problems_;
  long long next_id_ = 1;
  bool stopping_ = false;
  Clock::time_point stop_deadline_;
  std::thread thread_;  // last: starts once everything above exists
};

}  // namespace

std::unique_ptr<Rank0> connect_workers(int size, const RanksOptions& options) {
  return std::make_unique<MpiRanks>(size, options);
}

}  // namespace cdpr::mpi
