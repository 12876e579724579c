#include "optimizer/problem.hpp"

#include "optimizer/remote.hpp"

#include <omp.h>

#include <algorithm>
#include <condition_variable>
#include <thread>
#include <exception>
#include <limits>
#include <mutex>
#include <cmath>
#include <stdexcept>

namespace cdpr::opt {
namespace {
// Guards a segment's cancelled flag and failures, written by any thread of any evaluator. A
// std::mutex rather than an OpenMP named critical: under TSan (LLVM's libomp) two broker threads
// entering that critical for the first time at once crashed in __kmpc_end_critical.
std::mutex batch_failure_mutex;

// Which candidate of an item threw (the lowest term's exception for each).
void record_failure(BatchEvaluator::Segment& seg, int i, int term, std::exception_ptr failure) {
  const std::lock_guard<std::mutex> lock(batch_failure_mutex);
  seg.failures.resize(seg.out.size() / static_cast<std::size_t>(seg.objectives));
  seg.failed_terms.resize(seg.failures.size());
  const auto k = static_cast<std::size_t>(i);
  if (!seg.failures[k] || term < seg.failed_terms[k]) seg.failures[k] = std::move(failure), seg.failed_terms[k] = term;
}

}  // namespace

// Taker `taker` (< threads_: a local thread; else remote slot taker − threads_) takes items until
// none is left. Whoever finishes an item first claims it (Batch::claimed) and writes its values:
// every item is computed the same way wherever it is, so which copy wins changes no bit.
void BatchEvaluator::take_items(int taker, const Batch& batch) {
  const std::span<double> scratch(scratch_.data() + static_cast<std::size_t>(taker) * batch.slot, batch.slot);
  const bool local = taker < threads_;
  const int remote_slot = taker - threads_;
  ThreadWork work;
  RemoteEvaluator::Request request;
  const auto claim = [&](long long n) { return batch.claimed[n].exchange(1) == 0; };

  // Item n here. A backup (of an item a slow rank holds, or a lost rank held) only writes if it
  // finishes first; a chunk that throws is evaluated candidate by candidate to find which threw.
  const auto here = [&](long long n, int backup_of) {  // backup_of: the slot holding it, or -1
    const bool backup = backup_of >= 0;
    const Item item = items_[static_cast<std::size_t>(n)];
    Segment& seg = batch.segments[static_cast<std::size_t>(item.segment)];
    const Problem& problem = *seg.problem;
    const int M = seg.objectives, d = problem.dimension(), terms = problem.terms();
    const auto values_of = [&](int i) {  // candidate i's M values under this item's term
      return term_values_.data() + offsets_[static_cast<std::size_t>(item.segment)] +
             (static_cast<std::size_t>(i) * terms + item.term) * M;
    };
    const auto evaluate = [&](int first, int last, bool keep) {
      const auto chunk = seg.xs.subspan(static_cast<std::size_t>(first) * d, static_cast<std::size_t>(last - first) * d);
      const auto bounds = seg.bounds.empty() ? seg.bounds : seg.bounds.subspan(static_cast<std::size_t>(first));
      evaluate_chunk(problem, chunk, last - first, item.term, M, scratch, bounds);
      if (keep) for (int i = first; i < last; ++i) std::copy_n(scratch.data() + static_cast<std::size_t>(i - first) * M, M, values_of(i));
    };
    const double started = omp_get_wtime();
    bool threw = false;
    if (backup) {
      try {
        evaluate(item.first, item.last, false);
      } catch (...) {
        threw = true;
      }
      if (!claim(n)) {  // the rank answered first: the time was spent, the evaluations are its
        work.seconds += omp_get_wtime() - started;
        return;
      }
      if (!threw)
        for (int i = item.first; i < item.last; ++i) std::copy_n(scratch.data() + static_cast<std::size_t>(i - item.first) * M, M, values_of(i));
      remote_->wake(backup_of);  // the slot's taker stops waiting for it
    } else {
      claim(n);  // nobody else computes a local item
    }
    if (!backup || threw) {
      try {
        evaluate(item.first, item.last, true);
      } catch (...) {
        // Which candidate threw: each alone (a problem gives a candidate the same result alone).
        for (int i = item.first; i < item.last; ++i) try {
            evaluate(i, i + 1, true);
          } catch (...) {
            record_failure(seg, i, item.term, std::current_exception());
          }
      }
    }
    ++batch.done;
    const double seconds = omp_get_wtime() - started;
    work.term_evaluations += item.last - item.first;
    work.seconds += seconds;
    double& mean = item_seconds_[static_cast<std::size_t>(taker)];
    mean = mean > 0 ? 0.8 * mean + 0.2 * seconds : seconds;
  };

  // Item n on the slot's process: the values, or which candidates threw there. A process that
  // stops answering leaves the item to the local threads (their backup loop takes it at once).
  const auto there = [&](long long n) {
    const Item item = items_[static_cast<std::size_t>(n)];
    Segment& seg = batch.segments[static_cast<std::size_t>(item.segment)];
    const Problem& problem = *seg.problem;
    const int M = seg.objectives, d = problem.dimension(), terms = problem.terms();
    request.problem = &problem;
    request.xs = seg.xs.subspan(static_cast<std::size_t>(item.first) * d, static_cast<std::size_t>(item.last - item.first) * d);
    request.first_term = item.term, request.last_term = item.term + 1, request.objectives = M;
    request.bounds = seg.bounds.empty() ? seg.bounds
                                        : seg.bounds.subspan(static_cast<std::size_t>(item.first),
                                                             static_cast<std::size_t>(item.last - item.first));
    request.values = scratch.first(static_cast<std::size_t>(item.last - item.first) * M);
    request.claim = &batch.claimed[n];
    batch.inflight[remote_slot].since = omp_get_wtime();
    batch.inflight[remote_slot].item = n;
    std::exception_ptr lost;
    try {
      remote_->evaluate(remote_slot, request);
    } catch (...) {
      lost = std::current_exception();
    }
    if (lost) {  // the rank stopped answering: the item is a local thread's to do, at once
      batch.inflight[remote_slot].since = -1e300;
      return;
    }
    batch.inflight[remote_slot].item = -1;
    if (request.abandoned) return;  // a backup finished it first
    for (int i = item.first; i < item.last; ++i) {
      const auto k = static_cast<std::size_t>(i - item.first);
      if (k < request.failed_terms.size() && request.failed_terms[k] >= 0)
        record_failure(seg, i, item.term, std::make_exception_ptr(std::runtime_error(request.failures[k])));
      else std::copy_n(scratch.data() + k * M, M,
                       term_values_.data() + offsets_[static_cast<std::size_t>(item.segment)] +
                           (static_cast<std::size_t>(i) * terms + item.term) * M);
    }
    ++batch.done;
  };

  const bool prefetch = !local && remote_->prefetch(remote_slot);
  const long long evaluating = threads_ + (batch.slots > 0 ? remote_->threads() : 0);
  while (local || remote_->ready(remote_slot)) {  // a lost (or behind) slot takes no more items
    // A prefetch slot leaves the last chunks to the threads that come free.
    if (prefetch && batch.items - batch.next.load() <= evaluating) break;
    const long long n = batch.next++;
    if (n >= batch.items) break;
    Segment& seg = batch.segments[static_cast<std::size_t>(items_[static_cast<std::size_t>(n)].segment)];
    if (seg.cancel && seg.cancel->load(std::memory_order_relaxed)) {
      {
        const std::lock_guard<std::mutex> lock(batch_failure_mutex);
        seg.cancelled = true;
      }
      claim(n);
      ++batch.done;
      continue;
    }
    if (local) here(n, -1);
    else there(n);
  }

  // Nothing left to take: a local thread backs up an item a remote slot has held for more than
  // twice this thread's recent time an item (10 ms before it has one), or at once one a lost
  // rank held: a rank slowed down, swapped out, silent or lost does not hold the batch, and its
  // loss fails nothing. The first copy to finish is kept (the same bits either way); the other's
  // work is wasted.
  if (local && batch.slots > 0) {
    const double mean = item_seconds_[static_cast<std::size_t>(taker)];
    const double late = mean > 0 ? std::max(2 * mean, 1e-3) : 1e-2;
    while (batch.done.load() < batch.items) {
      long long pick = -1;
      int holder = -1;
      double oldest = omp_get_wtime() - late;
      for (int s = 0; s < batch.slots; ++s) {
        const long long n = batch.inflight[s].item.load();
        const double since = batch.inflight[s].since.load();
        if (n >= 0 && since < oldest && !batch.backed[n].load() && !batch.claimed[n].load()) pick = n, holder = s, oldest = since;
      }
      if (pick < 0 || batch.backed[pick].exchange(1)) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        continue;
      }
      here(pick, holder);
    }
  }
  if (local) {
    thread_work_[static_cast<std::size_t>(taker)].term_evaluations += work.term_evaluations;
    thread_work_[static_cast<std::size_t>(taker)].seconds += work.seconds;
  }
}

// The remote slots' takers: started once, woken for each batch that uses them.
struct BatchEvaluator::RemoteTakers {
  std::mutex mutex;
  std::condition_variable start, done;
  long long generation = 0;
  int running = 0;
  bool stop = false;
  const Batch* batch = nullptr;
  std::vector<std::thread> threads;
};

void BatchEvaluator::start_remote_takers(int slots, const Batch& batch) {
  if (!takers_) takers_ = std::make_unique<RemoteTakers>();
  RemoteTakers& t = *takers_;
  std::lock_guard lock(t.mutex);
  while (static_cast<int>(t.threads.size()) < slots) {
    const int taker = threads_ + static_cast<int>(t.threads.size());
    t.threads.emplace_back([this, taker, &t] {
      remote_->taker_started();
      std::unique_lock lock(t.mutex);
      for (long long seen = 0;;) {
        t.start.wait(lock, [&] { return t.stop || t.generation != seen; });
        if (t.stop) return;
        seen = t.generation;
        const Batch& batch = *t.batch;
        lock.unlock();
        take_items(taker, batch);
        lock.lock();
        if (--t.running == 0) t.done.notify_one();
      }
    });
  }
  t.batch = &batch;
  t.running = static_cast<int>(t.threads.size());
  ++t.generation;
  t.start.notify_all();
}

void BatchEvaluator::join_remote_takers() {
  RemoteTakers& t = *takers_;
  std::unique_lock lock(t.mutex);
  t.done.wait(lock, [&] { return t.running == 0; });
}

BatchEvaluator::~BatchEvaluator() {
  if (!takers_) return;
  {
    std::lock_guard lock(takers_->mutex);
    takers_->stop = true;
  }
  takers_->start.notify_all();
  for (auto& thread : takers_->threads) thread.join();
}

void evaluate_chunk(const Problem& problem, std::span<const double> xs, int count, int term, int M, std::span<double> out,
                    std::span<const double> bounds) {
  if (M > 1) problem.evaluate_term_objectives_batch(xs, count, term, out);
  else if (!bounds.empty()) {
    if (bounds.size() < static_cast<std::size_t>(count)) throw std::invalid_argument("batch: fewer bounds than candidates");
    problem.evaluate_term_batch_bounded(xs, count, term, bounds.first(static_cast<std::size_t>(count)), out);
  } else problem.evaluate_term_batch(xs, count, term, out);
}

double stopped_cost(double bound) { return std::nextafter(bound, std::numeric_limits<double>::infinity()); }

bool combine_bounded(const Problem& problem, std::span<const double> term_values, double bound, double& out) {
  const bool stopped =
      std::find(term_values.begin(), term_values.end(), std::numeric_limits<double>::infinity()) != term_values.end();
  if (stopped) out = stopped_cost(bound);
  else combine_terms(problem, 1, term_values, std::span(&out, 1));
  return stopped;
}

void combine_terms(const Problem& problem, int M, std::span<const double> term_values, std::span<double> out) {
  if (M > 1) problem.combine_objectives(term_values, out);
  else out[0] = problem.combine(term_values);
}

BatchEvaluator::BatchEvaluator(int threads, RemoteEvaluator* remote)
    : threads_(threads > 0 ? threads : omp_get_num_procs()),
      remote_(remote),
      thread_work_(static_cast<std::size_t>(threads_)) {}

void BatchEvaluator::evaluate(const Problem& problem, std::span<const double> xs, std::span<double> costs) {
  run(problem, xs, costs, 1);
}

void BatchEvaluator::evaluate_objectives(const Problem& problem, std::span<const double> xs, std::span<double> fs) {
  run(problem, xs, fs, problem.objectives());
}

void BatchEvaluator::evaluate_bounded(const Problem& problem, std::span<const double> xs, std::span<const double> bounds,
                                      std::span<double> costs, std::span<char> stopped) {
  if (bounds.size() != costs.size() || stopped.size() != costs.size())
    throw std::invalid_argument("batch: bounds and stopped need one entry a candidate");
  run(problem, xs, costs, 1, bounds, stopped);
}

// A run alone: one segment; the first failed candidate's exception, if any, is rethrown.
void BatchEvaluator::run(const Problem& problem, std::span<const double> xs, std::span<double> out, int M,
                         std::span<const double> bounds, std::span<char> stopped) {
  one_.resize(1);
  Segment& s = one_[0];
  s.problem = &problem;
  s.xs = xs;
  s.out = out;
  s.objectives = M;
  s.bounds = bounds;
  s.stopped = stopped;
  s.cancel = nullptr;
  s.cancelled = false;
  s.failures.clear();
  s.failed_terms.clear();
  evaluate_segments(one_);
  for (const std::exception_ptr& f : s.failures)
    if (f) std::rethrow_exception(f);
}

// M = 1: the single-objective path (evaluate_term_batch, combine); M > 1: the objectives' (every
// slot M wide). Every item writes its own slots and the terms are combined in order afterwards: the
// same bits on any thread count, and for any neighbours a candidate has in its chunk.
void BatchEvaluator::evaluate_segments(std::span<Segment> segments) {
  // Chunks of `width` candidates in order, each segment's one part-full chunk last; the threads take
  // them as they come free. A part-full chunk costs nearly what a full one does (a vector
  // instruction costs the same whatever the lanes hold), so there is at most one a segment, whatever
  // the thread count; and a faster core simply takes more chunks. Which thread runs a chunk changes
  // no result: lanes are independent.
  items_.clear();
  offsets_.clear();
  std::size_t values = 0, slot = 1;
  for (std::size_t k = 0; k < segments.size(); ++k) {
    const Segment& seg = segments[k];
    const int M = seg.objectives, d = seg.problem->dimension(), terms = seg.problem->terms();
    if (M < 1 || seg.out.size() % static_cast<std::size_t>(M) != 0)
      throw std::invalid_argument("batch: output size is not count × objectives");
    const long long count = static_cast<long long>(seg.out.size()) / M;
    if (static_cast<long long>(seg.xs.size()) != count * d) throw std::invalid_argument("batch: xs.size() != count * dimension");
    if (!seg.bounds.empty() && (M != 1 || static_cast<long long>(seg.bounds.size()) != count ||
                                static_cast<long long>(seg.stopped.size()) != count))
      throw std::invalid_argument("batch: early stop needs one objective, one bound and one flag a candidate");
    const int width = std::max(1, seg.problem->batch_width());
    offsets_.push_back(values);
    values += static_cast<std::size_t>(count * terms * M);
    slot = std::max(slot, static_cast<std::size_t>(width * M));
    for (int c = 0; c < count; c += width)
      for (int t = 0; t < terms; ++t)
        items_.push_back(Item{static_cast<int>(k), c, static_cast<int>(std::min<long long>(count, c + width)), t});
  }
  // The remote slots take part when every problem of the batch is published there.
  int slots = remote_ ? remote_->slots() : 0;
  for (const Segment& seg : segments)
    if (slots > 0 && !remote_->serves(*seg.problem)) slots = 0;
  if (term_values_.size() < values) term_values_.resize(values);
  const std::size_t takers = static_cast<std::size_t>(threads_ + slots);
  if (scratch_.size() < takers * slot) scratch_.resize(takers * slot);
  // The items in order, each to whichever taker is free first: the local threads (OpenMP's, as
  // schedule(dynamic, 1) would), and one thread a remote slot. Those are plain threads of this
  // evaluator's, asleep between batches: in the OpenMP team they would spin at its barriers on the
  // core the local threads need (mpirun binds a rank to its cores).
  std::atomic<long long> next{0}, done{0};
  const std::size_t n_items = items_.size();
  if (flags_capacity_ < n_items) {
    flags_capacity_ = std::max(n_items, 2 * flags_capacity_);
    claimed_ = std::make_unique<std::atomic<char>[]>(flags_capacity_);
    backed_ = std::make_unique<std::atomic<char>[]>(flags_capacity_);
  }
  for (std::size_t n = 0; n < n_items; ++n) claimed_[n] = 0, backed_[n] = 0;
  if (inflight_capacity_ < slots) {
    inflight_capacity_ = slots;
    inflight_ = std::make_unique<InFlight[]>(static_cast<std::size_t>(slots));
  }
  for (int s = 0; s < slots; ++s) inflight_[s].item = -1;
  if (item_seconds_.size() < static_cast<std::size_t>(threads_)) item_seconds_.resize(static_cast<std::size_t>(threads_));
  const Batch batch{segments, next, done, slot, static_cast<long long>(n_items), slots, claimed_.get(), backed_.get(),
                    inflight_.get()};
  if (slots > 0) start_remote_takers(slots, batch);
#pragma omp parallel num_threads(threads_)
  take_items(omp_get_thread_num(), batch);
  if (slots > 0) join_remote_takers();
  for (std::size_t k = 0; k < segments.size(); ++k) {
    Segment& seg = segments[k];
    if (seg.cancelled) continue;
    const int M = seg.objectives, terms = seg.problem->terms();
    const long long count = static_cast<long long>(seg.out.size()) / M;
    for (long long i = 0; i < count; ++i) {
      if (!seg.failures.empty() && seg.failures[static_cast<std::size_t>(i)]) continue;
      const auto values = std::span<const double>(term_values_).subspan(offsets_[k] + static_cast<std::size_t>(i * terms * M),
                                                                        static_cast<std::size_t>(terms * M));
      if (!seg.bounds.empty()) {  // early stop: a term marked +∞ proves the cost above the bound
        const auto at = static_cast<std::size_t>(i);
        seg.stopped[at] = combine_bounded(*seg.problem, values, seg.bounds[at], seg.out[at]) ? 1 : 0;
        continue;
      }
      combine_terms(*seg.problem, M, values, seg.out.subspan(static_cast<std::size_t>(i * M), static_cast<std::size_t>(M)));
    }
    evaluations_ += count;
  }
}

}  // namespace cdpr::opt
