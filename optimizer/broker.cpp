#include "optimizer/broker.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <limits>

#include "optimizer/remote.hpp"
#include "optimizer/tracker.hpp"

namespace cdpr::opt {

LaneCounts EvaluationBroker::Account::counts() const { return {evaluations_.load(), chunks_.load(), lanes_.load()}; }

EvaluationBroker::EvaluationBroker(int threads, std::function<void()> on_thread_start, RemoteEvaluator* remote)
    : threads_(threads > 0 ? threads : omp_get_num_procs()), remote_(remote), thread_work_(static_cast<std::size_t>(threads_)),
      on_start_(std::move(on_thread_start)) {
  const int takers = threads_ + (remote_ ? remote_->slots() : 0);
  workers_.reserve(static_cast<std::size_t>(takers));
  try {
    for (int t = 0; t < takers; ++t) workers_.emplace_back([this, t] { work(t); });
  } catch (...) {  // no thread to be had: stop the ones started, or their destructors terminate
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    work_.notify_all();
    for (auto& w : workers_) w.join();
    throw;
  }
}

EvaluationBroker::~EvaluationBroker() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  work_.notify_all();
  for (auto& w : workers_) w.join();
}

LaneCounts EvaluationBroker::counts() const {
  std::lock_guard lock(mutex_);
  return totals_;
}

std::vector<BatchEvaluator::ThreadWork> EvaluationBroker::thread_work() const {
  std::lock_guard lock(mutex_);
  return thread_work_;
}

int EvaluationBroker::remote_threads() const { return remote_ ? remote_->threads() : 0; }

int EvaluationBroker::live() const {
  std::lock_guard lock(mutex_);
  return live_;
}

EvaluationBroker::Client::Client(EvaluationBroker& broker, const std::atomic<bool>* cancel, Account* account,
                                 const Problem* problem)
    : broker_(broker), cancel_(cancel), account_(account), problem_(problem) {
  std::lock_guard lock(broker_.mutex_);
  ++broker_.live_;
  broker_.clients_.push_back(this);
}

EvaluationBroker::Client::~Client() {
  {
    std::lock_guard lock(broker_.mutex_);
    --broker_.live_;
    std::erase(broker_.clients_, this);
  }
  broker_.work_.notify_all();  // the runs left may all be waiting now: their part-full chunks go
}

void EvaluationBroker::Client::evaluate(const Problem& problem, std::span<const double> xs, std::span<double> costs) {
  submit(problem, xs, costs, 1);
}

void EvaluationBroker::Client::evaluate_objectives(const Problem& problem, std::span<const double> xs,
                                                   std::span<double> fs) {
  submit(problem, xs, fs, problem.objectives());
}

void EvaluationBroker::Client::evaluate_bounded(const Problem& problem, std::span<const double> xs,
                                                std::span<const double> bounds, std::span<double> costs,
                                                std::span<char> stopped) {
  if (bounds.size() != costs.size() || stopped.size() != costs.size())
    throw std::invalid_argument("batch: bounds and stopped need one entry a candidate");
  submit(problem, xs, costs, 1, bounds, stopped);
}

// Hands the request to the broker's threads and blocks until every candidate of it has been
// evaluated (or skipped, once cancelled).
void EvaluationBroker::Client::submit(const Problem& problem, std::span<const double> xs, std::span<double> out, int M,
                                      std::span<const double> bounds, std::span<char> stopped) {
  if (cancel_ && cancel_->load()) throw StopRun{Termination::cancelled};
  if (M < 1 || out.size() % static_cast<std::size_t>(M) != 0)
    throw std::invalid_argument("batch: output size is not count × objectives");
  const long long count = static_cast<long long>(out.size()) / M;
  if (static_cast<long long>(xs.size()) != count * problem.dimension())
    throw std::invalid_argument("batch: xs.size() != count * dimension");
  if (count == 0) return;
  std::unique_lock lock(broker_.mutex_);
  problem_ = &problem;
  xs_ = xs;
  out_ = out;
  bounds_ = bounds;
  stopped_ = stopped;
  objectives_ = M;
  count_ = count;
  taken_ = done_ = 0;
  cancelled_ = false;
  failure_ = nullptr;
  failed_at_ = -1;
  broker_.pending_.push_back(this);
  broker_.work_.notify_all();
  ready_.wait(lock, [this] { return done_ == count_; });
  if (failure_) std::rethrow_exception(failure_);
  if (cancelled_) throw StopRun{Termination::cancelled};
}

// A cancelled run's candidates not yet taken are never evaluated: its request is answered as soon
// as the chunks already taken from it are back.
void EvaluationBroker::answer_cancelled() {
  for (Client* c : pending_) {
    if (!c->cancel_ || !c->cancel_->load()) continue;
    c->cancelled_ = true;
    c->done_ += c->count_ - c->taken_;
    c->taken_ = c->count_;
    if (c->done_ == c->count_) c->ready_.notify_one();
  }
  std::erase_if(pending_, [](const Client* c) { return c->taken_ == c->count_; });
}

bool EvaluationBroker::group_waits(const Client::Group& group) const {
  for (const Client* c : clients_)
    if (!c->waiting() && (c->problem_ == nullptr || c->group() == group)) return false;
  return true;
}

// The next chunk: oldest request first, the first group that has a full chunk pending or whose
// part-full chunk nobody could add to.
bool EvaluationBroker::take(Chunk& chunk, bool remote) {
  answer_cancelled();
  const Client* from = nullptr;
  for (std::size_t i = 0; i < pending_.size() && !from; ++i) {
    const Client& c = *pending_[i];
    if (remote && !remote_->serves(*c.problem_)) continue;
    bool first = true;  // the first of its group: the group is looked at here once
    for (std::size_t j = 0; j < i && first; ++j) first = pending_[j]->group() != c.group();
    if (!first) continue;
    long long untaken = 0;
    for (std::size_t j = i; j < pending_.size(); ++j)
      if (pending_[j]->group() == c.group()) untaken += pending_[j]->count_ - pending_[j]->taken_;
    if (untaken >= std::max(1, c.problem_->batch_width()) || group_waits(c.group())) from = &c;
  }
  if (!from) return false;

  chunk.key = from->group();
  const Problem& problem = *chunk.key.problem;
  const int width = std::max(1, problem.batch_width()), d = problem.dimension(), M = chunk.key.objectives;
  chunk.xs.clear();
  chunk.pieces.clear();
  long long room = width;
  for (Client* c : pending_) {
    if (room == 0) break;
    if (c->group() != chunk.key) continue;
    const long long k = std::min(room, c->count_ - c->taken_);
    chunk.pieces.push_back(Piece{c, c->taken_, k, static_cast<long long>(chunk.xs.size()) / d});
    chunk.xs.insert(chunk.xs.end(), c->xs_.begin() + c->taken_ * d, c->xs_.begin() + (c->taken_ + k) * d);
    c->taken_ += k;
    room -= k;
  }
  std::erase_if(pending_, [](const Client* c) { return c->taken_ == c->count_; });
  const long long n = width - room;
  chunk.out.assign(static_cast<std::size_t>(n * M), 0.0);
  chunk.bounds.clear();  // early stop: only when some piece's run asks for it
  if (std::any_of(chunk.pieces.begin(), chunk.pieces.end(), [](const Piece& p) { return !p.client->bounds_.empty(); }))
    for (const Piece& p : chunk.pieces)
      for (long long i = 0; i < p.count; ++i)
        chunk.bounds.push_back(p.client->bounds_.empty() ? std::numeric_limits<double>::infinity()
                                                         : p.client->bounds_[static_cast<std::size_t>(p.first + i)]);
  chunk.stopped.assign(chunk.bounds.size(), 0);
  BatchEvaluator::Segment& seg = chunk.segment;
  seg.problem = &problem;
  seg.xs = chunk.xs;
  seg.out = chunk.out;
  seg.bounds = chunk.bounds;
  seg.stopped = chunk.stopped;
  seg.objectives = M;
  seg.cancel = chunk.key.cancel;
  seg.cancelled = false;
  seg.failures.clear();
  seg.failed_terms.clear();
  return true;
}

// All of a chunk's terms in one request to the slot's process, combined here as BatchEvaluator
// combines them: the same bits. A candidate that threw there fails as it would here; a process that
// stopped answering fails the whole chunk (RankFailure, thrown).
void EvaluationBroker::evaluate_remotely(int slot, Chunk& chunk) {
  BatchEvaluator::Segment& seg = chunk.segment;
  if (seg.cancel && seg.cancel->load()) {
    seg.cancelled = true;
    return;
  }
  const Problem& problem = *seg.problem;
  const int M = seg.objectives, terms = problem.terms();
  const std::size_t count = chunk.xs.size() / static_cast<std::size_t>(problem.dimension());
  chunk.term_values.resize(count * static_cast<std::size_t>(terms * M));
  RemoteEvaluator::Request request;
  request.problem = &problem;
  request.xs = chunk.xs;
  request.first_term = 0, request.last_term = terms, request.objectives = M;
  request.bounds = chunk.bounds;
  request.values = chunk.term_values;
  remote_->evaluate(slot, request);
  for (std::size_t i = 0; i < count; ++i) {
    if (i < request.failed_terms.size() && request.failed_terms[i] >= 0) {
      seg.failures.resize(count);
      seg.failed_terms.resize(count);
      seg.failures[i] = std::make_exception_ptr(std::runtime_error(request.failures[i]));
      seg.failed_terms[i] = request.failed_terms[i];
      continue;
    }
    const auto values = std::span<const double>(chunk.term_values).subspan(i * terms * M, static_cast<std::size_t>(terms * M));
    if (!chunk.bounds.empty()) chunk.stopped[i] = combine_bounded(problem, values, chunk.bounds[i], chunk.out[i]) ? 1 : 0;
    else combine_terms(problem, M, values, std::span<double>(chunk.out).subspan(i * M, static_cast<std::size_t>(M)));
  }
}

void EvaluationBroker::work(int thread) {
  if (on_start_) on_start_();
  const bool local = thread < threads_;
  if (!local) remote_->taker_started();
  BatchEvaluator evaluator(1);  // a local thread's: one chunk at a time
  Chunk chunk;
  std::unique_lock lock(mutex_);
  while (true) {
    if (!local && !remote_->alive(thread - threads_)) {  // a lost slot takes no more chunks
      if (stopping_) return;
      work_.wait(lock);
      continue;
    }
    if (!take(chunk, !local)) {
      if (stopping_) return;  // no client is left (the destructor's precondition)
      // Woken by a request, a client leaving or, within 20 ms, a cancel flag set meanwhile (it
      // notifies nobody): a cancelled request stuck in a part-full chunk is answered by then.
      if (clients_.empty()) work_.wait(lock);  // nothing to cancel: sleep until a request or the end
      else work_.wait_for(lock, std::chrono::milliseconds(20));
      continue;
    }
    lock.unlock();
    std::exception_ptr failure;
    const auto started = std::chrono::steady_clock::now();
    try {
      if (local) evaluator.evaluate_segments(std::span(&chunk.segment, 1));
      else evaluate_remotely(thread - threads_, chunk);
    } catch (...) {
      failure = std::current_exception();
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    lock.lock();

    const BatchEvaluator::Segment& seg = chunk.segment;
    const int M = seg.objectives;
    for (const Piece& p : chunk.pieces) {
      Client& c = *p.client;
      if (seg.cancelled) {
        c.cancelled_ = true;
      } else {
        std::copy_n(chunk.out.begin() + p.at * M, p.count * M, c.out_.begin() + p.first * M);
        if (!c.stopped_.empty()) std::copy_n(chunk.stopped.begin() + p.at, p.count, c.stopped_.begin() + p.first);
        for (long long i = 0; i < p.count && !seg.failures.empty(); ++i)
          if (const auto& f = seg.failures[static_cast<std::size_t>(p.at + i)]; f && (c.failed_at_ < 0 || p.first + i < c.failed_at_))
            c.failure_ = f, c.failed_at_ = p.first + i;
      }
      if (failure && !c.failure_) c.failure_ = failure;
      c.done_ += p.count;
      if (c.done_ == c.count_) c.ready_.notify_one();
    }
    const Problem& problem = *seg.problem;
    const long long terms = problem.terms(), width = std::max(1, problem.batch_width());
    const long long n = seg.cancelled ? 0 : static_cast<long long>(chunk.xs.size()) / problem.dimension();
    const long long chunks = n > 0 ? terms : 0;  // a skipped (cancelled) chunk used no lanes
    totals_.evaluations += n * terms, totals_.chunks += chunks, totals_.lanes += chunks * width;
    if (Account* a = chunk.key.account) {
      a->evaluations_ += n * terms;
      a->chunks_ += chunks;
      a->lanes_ += chunks * width;
    }
    if (local) {  // a remote slot's work is its process's (RemoteEvaluator::rank_work)
      thread_work_[static_cast<std::size_t>(thread)].term_evaluations += n * terms;
      thread_work_[static_cast<std::size_t>(thread)].seconds += seconds;
    }
  }
}

}  // namespace cdpr::opt
