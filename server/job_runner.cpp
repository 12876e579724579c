#include "server/job_runner.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <limits>
#include <span>
#include <utility>

#include "job/checkpoint.hpp"
#include "job/compare.hpp"
#include "job/optimize.hpp"
#include "optimizer/algorithms.hpp"
#include "optimizer/tracker.hpp"
#include "server/job_request.hpp"

namespace cdpr::server {

using nlohmann::json;

namespace {

// Whether the job's algorithm resumes from a checkpoint (the registry says).
bool checkpoints(const JobDocument& job) {
  const opt::AlgorithmInfo* a = opt::find_algorithm(job.optimizer.algorithm);
  return a && a->checkpoints;
}

std::string checkpointing_algorithms() {
  std::string out;
  for (const auto& a : opt::algorithm_registry())
    if (a.checkpoints) out += (out.empty() ? "" : ", ") + std::string(a.name);
  return out;
}

// An optimize job's candidates on their way to the store (issue 28): every one up to `cap`, then
// only those that improve the best cost (a long run's views still span all of it). They wait here
// until the next convergence point, which stamps them with its iteration and is written with them.
// A candidate that early stop cut (optimizer.early_stop) is not stored: its cost is only a lower bound
// (the result's early_stopped counts them; their evaluation numbers are the gaps).
class CandidateLog {
 public:
  CandidateLog(long long cap, long long stored, long long evaluations, double best)
      : cap_(cap), stored_(stored), next_(evaluations + 1), best_(best) {}
  void add(std::span<const double> xs, std::span<const double> costs, std::span<const char> stopped) {
    if (costs.empty()) return;
    const std::size_t d = xs.size() / costs.size();
    for (std::size_t i = 0; i < costs.size(); ++i, ++next_) {
      if (!stopped.empty() && stopped[i]) continue;  // (never an improvement: its cost is above a kept one)
      const bool improves = costs[i] < best_;
      if (improves) best_ = costs[i];
      if (stored_ >= cap_ && !improves) continue;
      ++stored_;
      pending_.push_back({next_, 0, costs[i], std::vector<double>(xs.begin() + static_cast<std::ptrdiff_t>(i * d),
                                                                  xs.begin() + static_cast<std::ptrdiff_t>((i + 1) * d)), false});
    }
  }
  std::vector<StoredCandidate> take(int iteration) {
    for (StoredCandidate& k : pending_) k.iteration = iteration;
    return std::exchange(pending_, {});
  }

 private:
  long long cap_, stored_, next_;
  double best_;
  std::vector<StoredCandidate> pending_;
};

}  // namespace

JobRunner::JobRunner(JobStore& store, opt::EvaluationBroker& broker, int workers, int max_queue, long long max_candidates,
                     std::function<void(const std::string&)> changed)
    : store_(store), broker_(broker), workers_count_(std::max(1, workers)), max_queue_(max_queue),
      max_candidates_(max_candidates), changed_(std::move(changed)) {}

JobRunner::~JobRunner() { stop(); }

void JobRunner::recover() {
  for (const JobRecord& r : store_.unfinished()) {
    if (r.status == JobStatus::running) {
      // The stored document is read by the one parser that accepted it; one that no longer parses
      // (a store written by an older build) fails that job, never the service's start.
      bool resumes = false;
      try {
        const Request request = read_request(r.request);
        resumes = request.kind == "optimize" && checkpoints(parse_job_document(request.document));
      } catch (const std::exception& e) {
        store_.finish(r.id, JobStatus::failed, nullptr, std::string("cannot resume: ") + e.what(), now_utc());
        continue;
      }
      if (resumes) store_.requeue(r.id);
      else store_.restart(r.id, "restarted from scratch after a service restart (only optimize jobs of an algorithm "
                                "that checkpoints, " + checkpointing_algorithms() + ", resume)");
    }
    std::lock_guard lock(mutex_);
    queue_.push_back(r.id);
  }
}

void JobRunner::start() {
  for (int i = 0; i < workers_count_; ++i) workers_.emplace_back([this] { worker(); });
}

void JobRunner::stop() {
  if (stopping_.exchange(true)) return;
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, r] : running_) r->cancel = true;  // (a clean stop; kill -9 is what resume is for)
  }
  wake_.notify_all();
  for (auto& w : workers_)
    if (w.joinable()) w.join();
}

bool JobRunner::queue_full() {
  std::lock_guard lock(mutex_);
  return static_cast<int>(queue_.size()) >= max_queue_;
}

void JobRunner::enqueue(const std::string& id) {
  {
    std::lock_guard lock(mutex_);
    queue_.push_back(id);
  }
  wake_.notify_one();
}

void JobRunner::cancel(const std::string& id) {
  {
    std::lock_guard lock(mutex_);
    if (auto it = running_.find(id); it != running_.end()) {
      it->second->cancel = true;  // takes effect before the next iteration
    } else if (auto q = std::find(queue_.begin(), queue_.end(), id); q != queue_.end()) {
      queue_.erase(q);
      store_.finish(id, JobStatus::cancelled, nullptr, "", now_utc());
    }
  }
  changed_(id);
}

std::vector<std::pair<std::string, double>> JobRunner::running_rates() {
  std::lock_guard lock(mutex_);
  std::vector<std::pair<std::string, double>> out;
  for (const auto& [id, r] : running_) out.emplace_back(id, r->rollouts_per_s);
  return out;
}

void JobRunner::worker() {
  // Jobs compute at nice 10 (the OpenMP threads this thread starts inherit it), so request handlers
  // preempt them at once: status requests stay fast while every core optimises.
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
  while (true) {
    std::string id;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      id = queue_.front();
      queue_.pop_front();
      // Registered as running in the same critical section as the pop: a cancel (or a stop) that
      // comes now finds it here, not in neither place.
      running_[id] = std::make_shared<Running>();
    }
    const auto job = store_.get(id);
    if (!job || job->status != JobStatus::queued) {  // cancelled or deleted meanwhile
      std::lock_guard lock(mutex_);
      running_.erase(id);
      continue;
    }
    execute(*job);
  }
}

// A compare job is many runs, evaluated concurrently on the service's broker; its progress is
// counted in runs finished.
json JobRunner::execute_compare(const std::string& id, const Request& request, const JobDocument& job, Running& run) {
  const auto& d = job.optimizer.run;
  const long long budget = d.budget();
  const long long scenarios = job.problem.function ? 1 : static_cast<long long>(job.scenarios.size());
  const int total = static_cast<int>(request.compare.algorithms.size()) * request.compare.seeds;
  int done = 0;
  long long evals = 0;
  const auto start = std::chrono::steady_clock::now();
  // Cancel reaches every running run (each stops at its next evaluation, within the chunk being
  // computed) and then ends the job.
  CompareOptions compare = request.compare;
  compare.cancel = &run.cancel;
  compare.record_improvements = true;
  return run_compare(job, compare, nullptr, [&](const CompareRun& r) {
    ++done;
    evals += r.summary.evaluations;
    evaluations_total_ += r.summary.evaluations;
    rollouts_total_ += r.summary.evaluations * scenarios;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // Each run's improvements of its best, numbered run × budget + its own evaluation number, so
    // that they sort by run, then evaluation (the candidates route reads the run back); a failed
    // run's (it may have overrun its budget) are not kept.
    std::vector<StoredCandidate> improvements;
    if (r.ok)
      for (const CompareRun::Improvement& k : r.improvements)
        if (k.evaluation <= budget) improvements.push_back({r.index * budget + k.evaluation, done, k.cost, k.x, false});
    store_.save_iteration(id, {done, evals, r.ok ? r.summary.best_cost : INFINITY, el},  // (the store's points take no NaN)
                          progress_json(done, total, evals, budget * total, r.ok ? r.summary.best_cost : NAN, el), nullptr,
                          improvements);
    changed_(id);
    if (run.cancel) throw opt::StopRun{opt::Termination::cancelled};
  }, &broker_);
}

// A benchmark job (issue 27): `cdpr-tune benchmark`'s runs on the broker's number of threads (a bbob
// function is cheap: its runs, not lanes, are the parallel unit); progress in runs finished. A
// cancel stops the remaining runs, and the job ends cancelled, without a result.
json JobRunner::execute_benchmark(const std::string& id, const Request& request, Running& run, bool& cancelled) {
  BenchmarkOptions options = request.benchmark;
  options.threads = broker_.threads();
  const long long total_evaluations = benchmark_work(options).evaluations;
  const auto start = std::chrono::steady_clock::now();
  long long evals = 0;
  const std::vector<BenchmarkRun> runs = run_benchmark(options, [&](const BenchmarkRun& r, int done, int total) {
    evals += r.evaluations;
    evaluations_total_ += r.evaluations;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // A point per finished run, its best Δf as the "cost" (the store's points need one).
    const double best = r.improvements.empty() ? INFINITY : r.improvements.back().cost;
    store_.save_iteration(id, {done, evals, best, el}, progress_json(done, total, evals, total_evaluations, NAN, el), nullptr);
    changed_(id);
  }, &run.cancel);
  cancelled = run.cancel.load();
  return cancelled ? json(nullptr) : benchmark_json(options, runs);
}

// An optimize job: its convergence points, progress, checkpoints and candidates into the store as it runs.
json JobRunner::execute_optimize(const std::string& id, const JobDocument& job, Running& run,
                               std::optional<opt::AlgorithmState> resume, const std::optional<opt::ConvergencePoint>& resumed_at,
                               bool& cancelled) {
  const auto& d = job.optimizer.run;
  const long long budget = d.budget();
  const long long scenarios = job.problem.function ? 1 : static_cast<long long>(job.scenarios.size());
  OptimizeHooks hooks;
  hooks.broker = &broker_;
  hooks.control.cancel = &run.cancel;
  long long last_evals = 0;
  auto last_time = std::chrono::steady_clock::now();
  auto account = [&](const opt::ConvergencePoint& p) {
    const long long delta = p.evaluations - last_evals;
    last_evals = p.evaluations;
    evaluations_total_ += delta;
    rollouts_total_ += delta * scenarios;
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(now - last_time).count();
    last_time = now;
    if (dt > 0) run.rollouts_per_s.store(static_cast<double>(delta * scenarios) / dt);
    return progress_json(p.iteration, d.iterations, p.evaluations, budget, p.best_cost, p.elapsed_s);
  };
  opt::ConvergencePoint last;  // the last iteration's point (for the checkpoint written after it; outlives run_optimize)
  // A resumed job keeps exactly the candidates its checkpoint counted.
  const long long resumed_evals = resume && resumed_at ? resumed_at->evaluations : 0;
  store_.forget_candidates_after(id, resumed_evals);
  CandidateLog log(max_candidates_, store_.candidate_count(id), resumed_evals,
                   resume && resumed_at ? resumed_at->best_cost : std::numeric_limits<double>::infinity());
  hooks.control.on_evaluated = [&](std::span<const double> xs, std::span<const double> costs,
                                   std::span<const char> stopped) { log.add(xs, costs, stopped); };
  if (checkpoints(job)) {
    if (resume) {
      last_evals = resumed_evals;
      hooks.resume = std::move(resume);
    }
    // After every iteration: the convergence point, the progress, the whole state and the
    // iteration's candidates, atomically.
    hooks.control.on_iteration = [&](const opt::ConvergencePoint& p) { last = p; };
    hooks.checkpoint = [&](const opt::AlgorithmState& s) {
      store_.save_iteration(id, last, account(last), state_json(s), log.take(last.iteration));
      changed_(id);
    };
  } else {
    hooks.control.on_iteration = [&](const opt::ConvergencePoint& p) {
      last = p;
      store_.save_iteration(id, p, account(p), nullptr, log.take(p.iteration));
      changed_(id);
    };
  }
  opt::Summary summary;
  json result;
  try {
    result = run_optimize(job, hooks, &summary);
  } catch (...) {  // a failed run keeps the candidates it evaluated (a shutdown's are evaluated again)
    if (!stopping_) store_.save_candidates(id, log.take(last.iteration + 1));
    throw;
  }
  cancelled = summary.termination == opt::Termination::cancelled;
  // What the last convergence point did not count (a run stopped mid-iteration), unless a
  // shutdown stopped it: then the resumed job evaluates them again.
  if (!(cancelled && stopping_)) store_.save_candidates(id, log.take(summary.iterations + 1));
  return result;
}

void JobRunner::execute(const JobRecord& rec) {
  std::shared_ptr<Running> run;
  {
    std::lock_guard lock(mutex_);
    run = running_[rec.id];
    if (stopping_) run->cancel = true;  // stop() ran between the pop and here
  }
  const std::string id = rec.id;
  try {
    const Request request = read_request(rec.request);
    const JobDocument job = parse_job_document(request.document);
    const auto& d = job.optimizer.run;
    const long long budget = d.budget();
    // A job resumed after a restart shows the progress of its checkpoint, not 0, while it runs on.
    // The store saved the checkpoint and its convergence point in one transaction (job_store.hpp).
    std::optional<opt::AlgorithmState> resume;
    std::optional<opt::ConvergencePoint> resumed_at;
    if (request.kind == "optimize" && checkpoints(job))
      if (const auto cp = store_.checkpoint(id)) {
        resume = state_from_json(*cp);
        if (const auto points = store_.convergence(id, 0); !points.empty()) resumed_at = points.back();
      }
    if (request.kind == "benchmark") {  // progress in runs and their evaluations, from the start
      const Work w = benchmark_work(request.benchmark);
      store_.mark_running(id, now_utc(), progress_json(0, static_cast<int>(std::min<long long>(w.runs, INT_MAX)), 0, w.evaluations, NAN, 0));
    } else if (resumed_at) {
      const auto& p = *resumed_at;
      store_.mark_running(id, now_utc(), progress_json(p.iteration, d.iterations, p.evaluations, budget, p.best_cost, p.elapsed_s));
    } else {
      store_.mark_running(id, now_utc(), progress_json(0, d.iterations, 0, budget, NAN, 0));
    }
    changed_(id);
    json result;
    bool cancelled = false;
    if (request.kind == "benchmark") result = execute_benchmark(id, request, *run, cancelled);
    else if (request.kind == "compare") result = execute_compare(id, request, job, *run);
    else result = execute_optimize(id, job, *run, std::move(resume), resumed_at, cancelled);
    // Stopped by a shutdown, not by a user: leave the job running; the next start resumes it.
    if (!(cancelled && stopping_)) store_.finish(id, cancelled ? JobStatus::cancelled : JobStatus::succeeded, result, "", now_utc());
  } catch (const opt::StopRun&) {
    if (!stopping_) store_.finish(id, JobStatus::cancelled, nullptr, "", now_utc());
  } catch (const std::exception& e) {
    if (!stopping_) store_.finish(id, JobStatus::failed, nullptr, e.what(), now_utc());
  }
  changed_(id);
  std::lock_guard lock(mutex_);
  running_.erase(id);
}

}  // namespace cdpr::server
