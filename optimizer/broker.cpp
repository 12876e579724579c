#include "optimizer/broker.hpp"

#include <algorithm>

#include "optimizer/tracker.hpp"

namespace cdpr::opt {

LaneCounts EvaluationBroker::Account::counts() const {
  return {evaluations_.load(), chunks_.load(), lanes_.load(), 0};
}

EvaluationBroker::EvaluationBroker(int threads, std::function<void()> on_dispatcher_start)
    : evaluator_(threads), thread_work_(evaluator_.thread_work()), on_start_(std::move(on_dispatcher_start)),
      dispatcher_([this] { dispatch(); }) {}

EvaluationBroker::~EvaluationBroker() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  work_.notify_one();
  dispatcher_.join();
}

LaneCounts EvaluationBroker::counts() const {
  std::lock_guard lock(mutex_);
  return totals_;
}

std::vector<BatchEvaluator::ThreadWork> EvaluationBroker::thread_work() const {
  std::lock_guard lock(mutex_);
  return thread_work_;
}

int EvaluationBroker::live() const {
  std::lock_guard lock(mutex_);
  return live_;
}

EvaluationBroker::Client::Client(EvaluationBroker& broker, const std::atomic<bool>* cancel, Account* account)
    : broker_(broker), cancel_(cancel), account_(account) {
  std::lock_guard lock(broker_.mutex_);
  ++broker_.live_;
}

EvaluationBroker::Client::~Client() {
  {
    std::lock_guard lock(broker_.mutex_);
    --broker_.live_;
  }
  broker_.work_.notify_one();  // the runs left may all be waiting now: their part-full chunks go
}

void EvaluationBroker::Client::evaluate(const Problem& problem, std::span<const double> xs, std::span<double> costs) {
  submit(problem, xs, costs, 1);
}

void EvaluationBroker::Client::evaluate_objectives(const Problem& problem, std::span<const double> xs,
                                                   std::span<double> fs) {
  submit(problem, xs, fs, problem.objectives());
}

// Hands the request to the dispatcher and blocks until every candidate of it has been evaluated
// (or skipped, once cancelled).
void EvaluationBroker::Client::submit(const Problem& problem, std::span<const double> xs, std::span<double> out, int M) {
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
  objectives_ = M;
  count_ = count;
  taken_ = done_ = 0;
  cancelled_ = false;
  failure_ = nullptr;
  failed_at_ = -1;
  broker_.pending_.push_back(this);
  ++broker_.waiting_;
  broker_.work_.notify_one();
  ready_.wait(lock, [this] { return done_ == count_; });
  if (failure_) std::rethrow_exception(failure_);
  if (cancelled_) throw StopRun{Termination::cancelled};
}

// A round is worth starting when every live run waits (nothing more can join a part-full chunk) or
// when the full chunks pending give every thread one at least.
bool EvaluationBroker::ready() const {
  if (pending_.empty()) return false;
  if (waiting_ == live_) return true;
  long long items = 0;
  for (std::size_t i = 0; i < pending_.size(); ++i) {
    const Client& c = *pending_[i];
    bool first = true;
    for (std::size_t j = 0; j < i && first; ++j) first = pending_[j]->group() != c.group();
    if (!first) continue;
    long long untaken = 0;
    for (std::size_t j = i; j < pending_.size(); ++j)
      if (pending_[j]->group() == c.group()) untaken += pending_[j]->count_ - pending_[j]->taken_;
    items += untaken / std::max(1, c.problem_->batch_width()) * c.problem_->terms();
    if (items >= threads()) return true;
  }
  return false;
}

void EvaluationBroker::dispatch() {
  if (on_start_) on_start_();
  std::unique_lock lock(mutex_);
  while (true) {
    work_.wait(lock, [this] { return stopping_ || ready(); });
    if (!ready()) return;  // stopping, nothing pending (no client is left)
    const bool all_waiting = waiting_ == live_;

    // The round: each pending client's untaken candidates join the group of its problem (and cancel
    // flag, account and objective count), in arrival order; a group takes all of them when every
    // run waits, else its full chunks only (the rest waits for candidates to fill its chunk).
    std::size_t groups = 0;
    for (Client* c : pending_) {
      std::size_t g = 0;
      while (g < groups && groups_[g].key != c->group()) ++g;
      if (g == groups) {
        if (groups_.size() <= g) groups_.emplace_back(), segments_.emplace_back();
        Group& grp = groups_[g];
        grp.key = c->group();
        grp.untaken = 0;
        grp.xs.clear(), grp.out.clear(), grp.pieces.clear();
        ++groups;
      }
      groups_[g].untaken += c->count_ - c->taken_;
    }
    LaneCounts round;
    for (std::size_t g = 0; g < groups; ++g) {
      Group& grp = groups_[g];
      const Problem& problem = *grp.key.problem;
      const int width = std::max(1, problem.batch_width()), d = problem.dimension(), M = grp.key.objectives;
      long long take = all_waiting ? grp.untaken : grp.untaken / width * width;
      for (Client* c : pending_) {
        if (take == 0) break;
        if (c->group() != grp.key) continue;
        const long long k = std::min(take, c->count_ - c->taken_);
        if (k == 0) continue;
        grp.pieces.push_back(Piece{c, c->taken_, k, static_cast<long long>(grp.xs.size()) / d});
        grp.xs.insert(grp.xs.end(), c->xs_.begin() + c->taken_ * d, c->xs_.begin() + (c->taken_ + k) * d);
        c->taken_ += k;
        take -= k;
      }
      const long long n = static_cast<long long>(grp.xs.size()) / d;
      grp.out.assign(static_cast<std::size_t>(n * M), 0.0);
      BatchEvaluator::Segment& seg = segments_[g];
      seg.problem = &problem;
      seg.xs = grp.xs;
      seg.out = grp.out;
      seg.objectives = M;
      seg.cancel = grp.key.cancel;
      seg.cancelled = false;
      seg.failures.clear();
      const long long terms = problem.terms(), chunks = (n + width - 1) / width * terms;
      round.evaluations += n * terms, round.chunks += chunks, round.lanes += chunks * width;
      if (Account* a = grp.key.account) {
        a->evaluations_ += n * terms;
        a->chunks_ += chunks;
        a->lanes_ += chunks * width;
      }
    }
    std::erase_if(pending_, [](const Client* c) { return c->taken_ == c->count_; });

    lock.unlock();
    std::exception_ptr failure;
    try {
      evaluator_.evaluate_segments(std::span(segments_.data(), groups));
    } catch (...) {
      failure = std::current_exception();
    }
    lock.lock();

    for (std::size_t g = 0; g < groups; ++g) {
      const Group& grp = groups_[g];
      const BatchEvaluator::Segment& seg = segments_[g];
      const int M = seg.objectives;
      for (const Piece& p : grp.pieces) {
        Client& c = *p.client;
        if (seg.cancelled) {
          c.cancelled_ = true;
        } else {
          std::copy_n(grp.out.begin() + p.at * M, p.count * M, c.out_.begin() + p.first * M);
          for (long long i = 0; i < p.count && !seg.failures.empty(); ++i)
            if (const auto& f = seg.failures[static_cast<std::size_t>(p.at + i)]; f && (c.failed_at_ < 0 || p.first + i < c.failed_at_))
              c.failure_ = f, c.failed_at_ = p.first + i;
        }
        if (failure && !c.failure_) c.failure_ = failure;
        c.done_ += p.count;
        if (c.done_ == c.count_) {
          --waiting_;
          c.ready_.notify_one();
        }
      }
    }
    totals_.evaluations += round.evaluations, totals_.chunks += round.chunks, totals_.lanes += round.lanes;
    ++totals_.rounds;
    thread_work_ = evaluator_.thread_work();
  }
}

}  // namespace cdpr::opt
