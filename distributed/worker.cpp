// A worker rank (distributed/roles.hpp): its evaluating threads take rank 0's chunks, its main
// thread makes every MPI call and answers until rank 0 says stop.
#include <mpi.h>
#include <omp.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <condition_variable>
#include <csignal>
#include <cstdlib>
#include <ctime>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "distributed/roles.hpp"
#include "distributed/transport.hpp"
#include "distributed/wire.hpp"
#include "optimizer/problem.hpp"

namespace cdpr::mpi {
namespace {

using namespace transport;
using namespace wire;

struct Task {
  long long id = 0;
  std::shared_ptr<const opt::Problem> problem;
  int first_term = 0, last_term = 1, objectives = 1;
  std::vector<double> xs;
  std::vector<double> bounds;  // early stop: empty, or one a candidate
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
  const std::span<const double> xs(t.xs), bounds(t.bounds);
  const auto bound_of = [&](int i) { return bounds.empty() ? bounds : bounds.subspan(static_cast<std::size_t>(i), 1); };
  if (!bounds.empty() && bounds.size() != static_cast<std::size_t>(count)) {  // (rank 0 sends one a candidate)
    std::vector<wire::Failure> all;
    for (int i = 0; i < count; ++i)
      all.push_back({i, t.first_term, "malformed request: " + std::to_string(bounds.size()) + " early-stop bounds for " +
                                          std::to_string(count) + " candidates"});
    return wire::encode_result(t.id, 0.0, 0, values, all);
  }
  for (int term = t.first_term; term < t.last_term; ++term) {
    const auto keep = [&](int first, int n) {
      for (int i = 0; i < n; ++i)
        std::copy_n(scratch.data() + static_cast<std::size_t>(i * M), M,
                    values.data() + static_cast<std::size_t>(((first + i) * terms + (term - t.first_term)) * M));
    };
    try {
      opt::evaluate_chunk(p, xs, count, term, M, scratch, bounds);
      keep(0, count);
    } catch (...) {
      for (int i = 0; i < count; ++i) try {
          opt::evaluate_chunk(p, xs.subspan(static_cast<std::size_t>(i * d), static_cast<std::size_t>(d)), 1, term, M, scratch,
                              bound_of(i));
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
  std::vector<wire::Failure> failures;
  for (int i = 0; i < count; ++i)
    if (const auto& [term, what] = failed[static_cast<std::size_t>(i)]; term >= 0) failures.push_back({i, term, what});
  return wire::encode_result(t.id, std::chrono::duration<double>(Clock::now() - started).count(),
                             static_cast<long long>(count) * terms, values, failures);
}

// What the main thread and the evaluating threads share, under `mutex`.
struct Queue {
  std::mutex mutex;
  std::condition_variable tasks_cv, main_cv;  // a task for the evaluators; a result (or a free thread) for main
  std::deque<Task> tasks;
  std::deque<std::vector<char>> results;
  bool stopping = false;  // the evaluators return once the tasks are gone
  int busy = 0;           // evaluators computing a task
};

// An evaluating thread: takes tasks until told to stop, each one's result message back to main.
void evaluate_tasks(Queue& q, int rank) {
  std::unique_lock lock(q.mutex);
  while (true) {
    q.tasks_cv.wait(lock, [&] { return q.stopping || !q.tasks.empty(); });
    if (q.tasks.empty()) return;
    Task t = std::move(q.tasks.front());
    q.tasks.pop_front();
    ++q.busy;
    lock.unlock();
    std::vector<char> result = evaluate_task(t, rank);
    lock.lock();
    --q.busy;
    q.results.push_back(std::move(result));
    q.main_cv.notify_one();
  }
}

// The main thread's answer to one of rank 0's messages: a task queued, a problem built (or why not)
// or forgotten, a pong, or the stop (what is queued was given up there: only the chunks being
// computed are finished).
void handle_message(int tag, const std::vector<char>& bytes, const ProblemFactory& factory, Queue& q,
                    std::map<long long, std::shared_ptr<const opt::Problem>>& problems, Sends& sends, bool& stop) {
  if (tag == tag_evaluate) {
    wire::Evaluate m = wire::decode_evaluate(bytes);
    Task t;
    t.id = m.request;
    t.first_term = m.first_term, t.last_term = m.last_term, t.objectives = m.objectives;
    t.xs = std::move(m.xs);
    t.bounds = std::move(m.bounds);
    if (const auto it = problems.find(m.problem); it != problems.end()) t.problem = it->second;
    if (!t.problem) {  // cannot happen: rank 0 sends only what every rank has built
      sends.start(0, tag_result, wire::encode_result(t.id, 0.0, 0, {}, {}));
      return;
    }
    std::lock_guard lock(q.mutex);
    q.tasks.push_back(std::move(t));
    q.tasks_cv.notify_one();
  } else if (tag == tag_publish) {
    const wire::Publish m = wire::decode_publish(bytes);
    wire::Ready ready{m.problem, {}, {}};
    try {
      std::shared_ptr<const opt::Problem> p = factory(m.description);
      ready.fingerprint = fingerprint(*p);
      problems[m.problem] = std::move(p);
    } catch (const std::exception& e) {
      ready.error = *e.what() ? e.what() : "an exception without a message";
    } catch (...) {
      ready.error = "an exception that is not a std::exception";
    }
    sends.start(0, tag_ready, wire::encode(ready));
  } else if (tag == tag_retire) {
    problems.erase(wire::decode_retire(bytes).problem);  // tasks in flight hold their own reference
  } else if (tag == tag_ping) {
    sends.start(0, tag_pong, {});
  } else if (tag == tag_stop) {
    stop = true;
    std::lock_guard lock(q.mutex);
    q.tasks.clear();
  }
}

}  // namespace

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
    const auto hello = wire::encode(wire::Hello{threads, static_cast<long long>(getpid()), host_name()});
    MPI_Send(hello.data(), static_cast<int>(hello.size()), MPI_BYTE, 0, tag_hello, MPI_COMM_WORLD);
  }
  Queue q;
  std::vector<std::thread> evaluators;
  for (int k = 0; k < threads; ++k) evaluators.emplace_back([&q, rank] { evaluate_tasks(q, rank); });

  communication_thread();  // the main thread is this rank's (after the evaluators: they keep the defaults)
  std::map<long long, std::shared_ptr<const opt::Problem>> problems;  // this thread's only
  Sends sends;
  std::vector<char> buffer;
  Backoff backoff(std::chrono::microseconds(1000));
  bool stop = false;
  auto spin_until = Clock::now();
  const auto handle = [&](int source, int tag, const std::vector<char>& bytes) {
    if (source == 0) handle_message(tag, bytes, factory, q, problems, sends, stop);
  };
  std::unique_lock lock(q.mutex);
  while (true) {
    std::deque<std::vector<char>> out;
    out.swap(q.results);
    lock.unlock();
    for (auto& r : out) sends.start(0, tag_result, std::move(r));
    const bool any = receive_all(buffer, handle);
    const bool sending = sends.progress([](int) { return true; });
    lock.lock();
    if (stop && q.tasks.empty() && q.busy == 0 && q.results.empty() && !sending) break;
    if (!signalled && sigtimedwait(&relayed, nullptr, &now_only) > 0) signalled = Clock::now();
    if (signalled && Clock::now() - *signalled > std::chrono::seconds(5)) std::_Exit(128 + SIGTERM);
    if (!q.results.empty()) continue;
    if (any || !out.empty()) backoff.reset();
    // Every evaluator busy: nothing is urgent (a result wakes this thread), so poll seldom and
    // leave them the core; one waiting for work: poll as Backoff says, the next request is near.
    const bool waiting = q.busy + static_cast<int>(q.tasks.size()) < threads;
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
    q.main_cv.wait_for(lock, waiting ? backoff.next() : std::chrono::microseconds(1000));
  }
  MPI_Send(nullptr, 0, MPI_BYTE, 0, tag_stopped, MPI_COMM_WORLD);  // every answer is out: rank 0 may finalize
  q.stopping = true;
  q.tasks_cv.notify_all();
  lock.unlock();
  for (auto& e : evaluators) e.join();
  return 0;
}

}  // namespace cdpr::mpi
