#include "distributed/mpi_ranks.hpp"

#include <mpi.h>
#include <omp.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <csignal>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <optional>
#include <stdexcept>

namespace cdpr::mpi {
namespace {

using Clock = std::chrono::steady_clock;

// The messages, one MPI tag each. A message is a flat byte string (Writer/Reader below); the ranks
// run one binary, so no byte order or padding question arises.
enum Tag : int {
  tag_hello = 1,  // worker → 0: threads, pid, host
  tag_publish,    // 0 → worker: problem id, description
  tag_ready,      // worker → 0: problem id, error ("" when built), fingerprint
  tag_retire,     // 0 → worker: problem id
  tag_evaluate,   // 0 → worker: request id, problem id, first_term, last_term, M, count, xs
  tag_result,     // worker → 0: request id, seconds, term evaluations, values, failures
  tag_ping,       // 0 → worker
  tag_pong,       // worker → 0
  tag_stop,       // 0 → worker
  tag_stopped,    // worker → 0: its last message
};

class Writer {
 public:
  template <class T>
  Writer& put(const T& v) {
    const auto* p = reinterpret_cast<const char*>(&v);
    bytes.insert(bytes.end(), p, p + sizeof(T));
    return *this;
  }
  Writer& put(const std::string& s) {
    put(static_cast<long long>(s.size()));
    bytes.insert(bytes.end(), s.begin(), s.end());
    return *this;
  }
  Writer& put(std::span<const double> v) {
    put(static_cast<long long>(v.size()));
    const auto* p = reinterpret_cast<const char*>(v.data());
    bytes.insert(bytes.end(), p, p + v.size_bytes());
    return *this;
  }
  std::vector<char> bytes;
};

class Reader {
 public:
  explicit Reader(const std::vector<char>& b) : p_(b.data()), end_(b.data() + b.size()) {}
  template <class T>
  T get() {
    T v;
    std::memcpy(&v, take(sizeof(T)), sizeof(T));
    return v;
  }
  std::string string() {
    const auto n = count();
    return {take(n), n};
  }
  /// A double array into `out` (its size must match).
  void doubles(std::span<double> out) {
    if (count() != out.size()) throw std::runtime_error("malformed message: array size");
    std::memcpy(out.data(), take(out.size_bytes()), out.size_bytes());
  }
  std::vector<double> doubles() {
    std::vector<double> v(count());
    std::memcpy(v.data(), take(v.size() * sizeof(double)), v.size() * sizeof(double));
    return v;
  }

 private:
  std::size_t count() {
    const auto n = get<long long>();
    if (n < 0 || n > end_ - p_) throw std::runtime_error("malformed message: length");
    return static_cast<std::size_t>(n);
  }
  const char* take(std::size_t n) {
    if (static_cast<std::size_t>(end_ - p_) < n) throw std::runtime_error("malformed message: short");
    const char* at = p_;
    p_ += n;
    return at;
  }
  const char* p_;
  const char* end_;
};

// What two processes must agree on to call a problem the same: dimension, terms, batch width,
// objectives and bounds.
std::vector<double> fingerprint(const opt::Problem& p) {
  std::vector<double> f = {double(p.dimension()), double(p.terms()), double(p.batch_width()), double(p.objectives())};
  for (double b : p.lower_bounds()) f.push_back(b);
  for (double b : p.upper_bounds()) f.push_back(b);
  return f;
}

std::string host_name() {
  char name[256] = {};
  gethostname(name, sizeof(name) - 1);
  return name;
}

constexpr std::chrono::microseconds kTightPoll{20};
constexpr std::chrono::microseconds kSpinAfterResult{5000};

// Polling between MPI calls: after a message, every 20 µs for half a millisecond (the answer to it
// usually comes within that), then at intervals doubling to `longest` (a sleeping thread leaves its
// core to the evaluating ones).
class Backoff {
 public:
  explicit Backoff(std::chrono::microseconds longest) : longest_(longest) {}
  void reset() { tight_ = 25, next_ = kTightPoll; }
  std::chrono::microseconds next() {
    if (tight_ > 0) return --tight_, kTightPoll;
    const auto d = next_;
    next_ = std::min(longest_, next_ * 2);
    return d;
  }

 private:
  std::chrono::microseconds longest_, next_{kTightPoll};
  int tight_ = 25;
};

// A communication thread's sleeps end within microseconds of their time (Linux lets a normal
// thread's timers slip by 50 µs, a round trip's worth), and it takes no stop signal (they are for
// the threads that wait for them).
void prompt_wakeups() {
  prctl(PR_SET_TIMERSLACK, 1000UL, 0UL, 0UL, 0UL);  // 1 µs
  // Linux ≥ 6.12 (EEVDF): a thread that asks for a short slice preempts a running one when it
  // wakes; with the default 3 ms slice it may wait for the evaluator's slice to end, on a core
  // mpirun bound both to. Older kernels refuse or ignore it; either is fine.
  struct {
    std::uint32_t size, policy;
    std::uint64_t flags;
    std::int32_t nice;
    std::uint32_t priority;
    std::uint64_t runtime, deadline, period;
  } attr{};
  attr.size = sizeof attr;
  attr.policy = SCHED_OTHER;
  attr.nice = getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
  attr.runtime = 100000;  // ns: the shortest slice Linux accepts
  syscall(SYS_sched_setattr, 0, &attr, 0U);
}

void communication_thread() {
  prompt_wakeups();
  sigset_t all;
  sigfillset(&all);
  pthread_sigmask(SIG_BLOCK, &all, nullptr);
}

// The sends in flight of one process's communication thread (their buffers live until done).
class Sends {
 public:
  void start(int rank, int tag, std::vector<char> bytes) {
    auto& s = sends_.emplace_back(Send{MPI_REQUEST_NULL, rank, std::move(bytes)});
    MPI_Isend(s.bytes.data(), static_cast<int>(s.bytes.size()), MPI_BYTE, rank, tag, MPI_COMM_WORLD, &s.request);
  }
  /// Completes what it can; whether any send to a rank `waited_for` accepts is still in flight.
  template <class Pred>
  bool progress(Pred waited_for) {
    bool open = false;
    for (auto it = sends_.begin(); it != sends_.end();) {
      int done = 0;
      MPI_Test(&it->request, &done, MPI_STATUS_IGNORE);
      if (done) {
        it = sends_.erase(it);
      } else {
        open = open || waited_for(it->rank);
        ++it;
      }
    }
    return open;
  }

 private:
  struct Send {
    MPI_Request request;
    int rank;
    std::vector<char> bytes;
  };
  std::deque<Send> sends_;
};

// Receives every message waiting; `handle(source, tag, bytes)`. Returns whether there was one.
template <class Handle>
bool receive_all(std::vector<char>& buffer, Handle handle) {
  bool any = false;
  while (true) {
    int flag = 0;
    MPI_Status status;
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status);
    if (!flag) return any;
    int n = 0;
    MPI_Get_count(&status, MPI_BYTE, &n);
    buffer.resize(static_cast<std::size_t>(n));
    MPI_Recv(buffer.data(), n, MPI_BYTE, status.MPI_SOURCE, status.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    handle(status.MPI_SOURCE, status.MPI_TAG, buffer);
    any = true;
  }
}

// ---------------------------------------------------------------------------------------------
// Rank 0: the other ranks as a RemoteEvaluator.

class MpiRanks final : public opt::RemoteEvaluator {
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
      Reader in(bytes);
      Worker w;
      w.work.rank = r;
      w.work.threads = in.get<int>();
      w.pid = in.get<long long>();
      w.host = in.string();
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

  /// Tells every rank to stop and waits (at most the timeout) for each to say it has: one that
  /// does not is lost (MPI_Finalize would wait for it). Then the communication thread ends.
  void stop() {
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

  bool lost_any() const {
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
      queue(w, tag_publish, Writer().put(pub.id).put(description).bytes);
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
        if (w.alive) queue(w, tag_retire, Writer().put(pub.id).bytes);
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
      if (w.alive) queue(w, tag_retire, Writer().put(it->second.id).bytes);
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
    Writer m;
    m.put(id).put(pub->second.id).put(request.first_term).put(request.last_term).put(request.objectives).put(request.xs);
    const bool idle = w.outstanding++ == 0;
    if (idle) w.heard = Clock::now();
    Pending& p = pending_[id];
    p.request = &request;
    p.rank = w.work.rank;
    p.slot = slot;
    p.sent = Clock::now();
    p.evaluations = count * terms;
    queue(w, tag_evaluate, std::move(m.bytes));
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
    Reader in(bytes);
    if (tag == tag_result) {
      const auto id = in.get<long long>();
      const auto it = pending_.find(id);
      if (it == pending_.end()) return;
      Pending& p = it->second;
      const double seconds = in.get<double>();
      const long long evaluations = in.get<long long>();
      w.work.seconds += seconds;
      ++w.work.requests;
      --w.outstanding;
      if (evaluations > 0) {  // the rank's own time, not the round trip: a late poll must not make the next later
        const double per = seconds / static_cast<double>(evaluations);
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
      w.work.term_evaluations += evaluations;
      try {
        in.doubles(r.values);
        const auto failures = in.get<int>();
        for (int k = 0; k < failures; ++k) {
          const auto i = static_cast<std::size_t>(in.get<int>());
          const int term = in.get<int>();
          if (r.failures.size() <= i) r.failures.resize(i + 1), r.failed_terms.resize(i + 1, -1);
          r.failures[i] = in.string();
          r.failed_terms[i] = term;
        }
      } catch (const std::exception& e) {
        p.failure = std::make_exception_ptr(opt::RankFailure("rank " + std::to_string(rank) + ": " + e.what()));
      }
      answer(p);
    } else if (tag == tag_ready) {
      const auto id = in.get<long long>();
      std::string error = in.string();
      const std::vector<double> f = in.doubles();
      --w.outstanding;
      for (auto& [problem, pub] : published_problems_)
        if (pub.id == id) {
          if (error.empty() && f != pub.fingerprint)
            error = "it built a problem of another dimension, bounds, terms, batch width or objectives";
          pub.answers[rank] = error;
          published_.notify_all();
        }
    } else if (tag == tag_stopped) {
      w.stopped = true;
    }  // tag_pong: being heard is all it says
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

 public:
 private:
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

// ---------------------------------------------------------------------------------------------
// A worker rank.

struct Task {
  long long id = 0;
  std::shared_ptr<const opt::Problem> problem;
  int first_term = 0, last_term = 1, objectives = 1;
  std::vector<double> xs;
};

// A task's values and failures, as the result message (BatchEvaluator's semantics: a chunk that
// throws is evaluated again candidate by candidate to find which candidate threw, lowest term first).
std::vector<char> evaluate_task(const Task& t, int rank) {
  const opt::Problem& p = *t.problem;
  const int d = p.dimension(), M = t.objectives, terms = t.last_term - t.first_term;
  const int count = static_cast<int>(t.xs.size()) / d;
  std::vector<double> values(static_cast<std::size_t>(count * terms * M)), scratch(static_cast<std::size_t>(std::max(1, count) * M));
  std::vector<std::pair<int, std::string>> failed(static_cast<std::size_t>(count), {-1, {}});
  const auto started = Clock::now();
  const std::span<const double> xs(t.xs);
  for (int term = t.first_term; term < t.last_term; ++term) {
    const auto keep = [&](int first, int n) {
      for (int i = 0; i < n; ++i)
        std::copy_n(scratch.data() + static_cast<std::size_t>(i * M), M,
                    values.data() + static_cast<std::size_t>(((first + i) * terms + (term - t.first_term)) * M));
    };
    try {
      opt::evaluate_chunk(p, xs, count, term, M, scratch);
      keep(0, count);
    } catch (...) {
      for (int i = 0; i < count; ++i) try {
          opt::evaluate_chunk(p, xs.subspan(static_cast<std::size_t>(i * d), static_cast<std::size_t>(d)), 1, term, M, scratch);
          keep(i, 1);
        } catch (const std::exception& e) {
          if (failed[static_cast<std::size_t>(i)].first < 0)
            failed[static_cast<std::size_t>(i)] = {term, *e.what() ? e.what() : "an exception without a message"};
        } catch (...) {
          if (failed[static_cast<std::size_t>(i)].first < 0)
            failed[static_cast<std::size_t>(i)] = {term, "an exception that is not a std::exception on rank " + std::to_string(rank)};
        }
    }
  }
  Writer out;
  out.put(t.id).put(std::chrono::duration<double>(Clock::now() - started).count()).put(static_cast<long long>(count) * terms);
  out.put(std::span<const double>(values));
  out.put(static_cast<int>(std::count_if(failed.begin(), failed.end(), [](const auto& f) { return f.first >= 0; })));
  for (int i = 0; i < count; ++i)
    if (const auto& [term, what] = failed[static_cast<std::size_t>(i)]; term >= 0) out.put(i).put(term).put(what);
  return std::move(out.bytes);
}

int serve_rank(int rank, const ProblemFactory& factory) {
  // A worker ends when rank 0 says so: a SIGINT or SIGTERM that mpirun relays to every rank is rank
  // 0's to act on (a service stops its jobs so that they resume), and this rank answers until then;
  // but if rank 0 has not said stop 5 s after the signal (mpirun ending the job), it exits. (Under
  // `serve`, main() blocked them before MPI_Init, so MPI's own threads do too; under the other
  // commands one of those may take the signal and end the rank, as the signal ends rank 0.)
  sigset_t relayed;
  sigemptyset(&relayed);
  sigaddset(&relayed, SIGINT);
  sigaddset(&relayed, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &relayed, nullptr);
  std::optional<Clock::time_point> signalled;
  const timespec now_only{0, 0};
  const int threads = std::max(1, omp_get_max_threads());  // OMP_NUM_THREADS, or the cores mpirun gave
  {
    const auto hello = Writer().put(threads).put(static_cast<long long>(getpid())).put(host_name()).bytes;
    MPI_Send(hello.data(), static_cast<int>(hello.size()), MPI_BYTE, 0, tag_hello, MPI_COMM_WORLD);
  }
  std::mutex mutex;
  std::condition_variable tasks_cv, main_cv;
  std::deque<Task> tasks;
  std::deque<std::vector<char>> results;
  bool stopping = false;
  int busy = 0;
  std::vector<std::thread> evaluators;
  for (int k = 0; k < threads; ++k)
    evaluators.emplace_back([&] {
      std::unique_lock lock(mutex);
      while (true) {
        tasks_cv.wait(lock, [&] { return stopping || !tasks.empty(); });
        if (tasks.empty()) return;
        Task t = std::move(tasks.front());
        tasks.pop_front();
        ++busy;
        lock.unlock();
        std::vector<char> result = evaluate_task(t, rank);
        lock.lock();
        --busy;
        results.push_back(std::move(result));
        main_cv.notify_one();
      }
    });

  communication_thread();  // the main thread is this rank's (after the evaluators: they keep the defaults)
  std::map<long long, std::shared_ptr<const opt::Problem>> problems;  // this thread's only
  Sends sends;
  std::vector<char> buffer;
  Backoff backoff(std::chrono::microseconds(1000));
  bool stop = false;
  auto spin_until = Clock::now();
  const auto handle = [&](int source, int tag, const std::vector<char>& bytes) {
    if (source != 0) return;
    Reader in(bytes);
    if (tag == tag_evaluate) {
      Task t;
      t.id = in.get<long long>();
      const auto problem = in.get<long long>();
      t.first_term = in.get<int>();
      t.last_term = in.get<int>();
      t.objectives = in.get<int>();
      t.xs = in.doubles();
      if (const auto it = problems.find(problem); it != problems.end()) t.problem = it->second;
      if (!t.problem) {  // cannot happen: rank 0 sends only what every rank has built
        Writer w;
        w.put(t.id).put(0.0).put(0LL).put(std::span<const double>()).put(0);
        sends.start(0, tag_result, std::move(w.bytes));
        return;
      }
      std::lock_guard lock(mutex);
      tasks.push_back(std::move(t));
      tasks_cv.notify_one();
    } else if (tag == tag_publish) {
      const auto id = in.get<long long>();
      std::string error;
      std::vector<double> f;
      try {
        std::shared_ptr<const opt::Problem> p = factory(in.string());
        f = fingerprint(*p);
        problems[id] = std::move(p);
      } catch (const std::exception& e) {
        error = *e.what() ? e.what() : "an exception without a message";
      } catch (...) {
        error = "an exception that is not a std::exception";
      }
      sends.start(0, tag_ready, Writer().put(id).put(error).put(std::span<const double>(f)).bytes);
    } else if (tag == tag_retire) {
      problems.erase(in.get<long long>());  // tasks in flight hold their own reference
    } else if (tag == tag_ping) {
      sends.start(0, tag_pong, {});
    } else if (tag == tag_stop) {
      // Rank 0 waits for nothing any more: what is queued was given up there (backed up). Only the
      // chunks being computed are finished.
      stop = true;
      std::lock_guard lock(mutex);
      tasks.clear();
    }
  };
  std::unique_lock lock(mutex);
  while (true) {
    std::deque<std::vector<char>> out;
    out.swap(results);
    lock.unlock();
    for (auto& r : out) sends.start(0, tag_result, std::move(r));
    const bool any = receive_all(buffer, handle);
    const bool sending = sends.progress([](int) { return true; });
    lock.lock();
    if (stop && tasks.empty() && busy == 0 && results.empty() && !sending) break;
    if (!signalled && sigtimedwait(&relayed, nullptr, &now_only) > 0) signalled = Clock::now();
    if (signalled && Clock::now() - *signalled > std::chrono::seconds(5)) std::_Exit(128 + SIGTERM);
    if (!results.empty()) continue;
    if (any || !out.empty()) backoff.reset();
    // Every evaluator busy: nothing is urgent (a result wakes this thread), so poll seldom and
    // leave them the core; one waiting for work: poll as Backoff says, the next request is near.
    const bool waiting = busy + static_cast<int>(tasks.size()) < threads;
    if (!out.empty()) spin_until = Clock::now() + kSpinAfterResult;
    if (waiting && Clock::now() < spin_until) {
      // Just answered, and a thread is idle: the next request is near (within a round trip, or
      // rank 0's step between two batches). Spin on the otherwise idle core: a sleep ends ~50 µs
      // late on a virtual machine, and the polls after it are spaced out. sched_yield leaves the
      // core to anyone else who wants it (ranks oversubscribing the cores).
      lock.unlock();
      for (int flag = 0; !flag && Clock::now() < spin_until; sched_yield())
        MPI_Iprobe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE);
      lock.lock();
      continue;
    }
    main_cv.wait_for(lock, waiting ? backoff.next() : std::chrono::microseconds(1000));
  }
  MPI_Send(nullptr, 0, MPI_BYTE, 0, tag_stopped, MPI_COMM_WORLD);  // every answer is out: rank 0 may finalize
  stopping = true;
  tasks_cv.notify_all();
  lock.unlock();
  for (auto& e : evaluators) e.join();
  return 0;
}

}  // namespace

bool launched() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}

Session::Session(int& argc, char**& argv, const RanksOptions& options) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_SERIALIZED, &provided);
  if (provided < MPI_THREAD_SERIALIZED) {
    MPI_Finalize();
    throw std::runtime_error("MPI: this MPI library does not allow calls from a thread other than the main one");
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  if (rank_ == 0 && size_ > 1) ranks_ = std::make_unique<MpiRanks>(size_, options);
}

int Session::end(int code) {
  if (ended_) return code;
  ended_ = true;
  auto* ranks = static_cast<MpiRanks*>(ranks_.get());
  if (ranks) ranks->stop();  // the workers stop (or are lost), then the communication thread
  const bool lost = ranks && ranks->lost_any();
  ranks_.reset();
  // MPI_Finalize waits for every rank, and a lost one may never come: exit without it, and mpirun
  // ends the others (they exit 5 s after its SIGTERM). (MPI_Abort would do the same, but Open MPI
  // 4.1's mpirun was seen to hang in its abort report.)
  if (lost) {
    std::fflush(nullptr);
    std::_Exit(code == 0 ? 3 : code);
  }
  MPI_Finalize();
  return code;
}

Session::~Session() { end(1); }

opt::RemoteEvaluator* Session::ranks() { return ranks_.get(); }

int Session::serve(const ProblemFactory& factory) { return serve_rank(rank_, factory); }

}  // namespace cdpr::mpi
