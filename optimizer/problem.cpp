#include "optimizer/problem.hpp"

#include <omp.h>

#include <algorithm>
#include <exception>
#include <mutex>
#include <stdexcept>

namespace cdpr::opt {
namespace {
// Guards a segment's cancelled flag and failures, written by any thread of any evaluator. A
// std::mutex rather than an OpenMP named critical: under TSan (LLVM's libomp) two broker threads
// entering that critical for the first time at once crashed in __kmpc_end_critical.
std::mutex batch_failure_mutex;
}  // namespace

BatchEvaluator::BatchEvaluator(int threads)
    : threads_(threads > 0 ? threads : omp_get_num_procs()), thread_work_(static_cast<std::size_t>(threads_)) {}

void BatchEvaluator::evaluate(const Problem& problem, std::span<const double> xs, std::span<double> costs) {
  run(problem, xs, costs, 1);
}

void BatchEvaluator::evaluate_objectives(const Problem& problem, std::span<const double> xs, std::span<double> fs) {
  run(problem, xs, fs, problem.objectives());
}

// A run alone: one segment; the first failed candidate's exception, if any, is rethrown.
void BatchEvaluator::run(const Problem& problem, std::span<const double> xs, std::span<double> out, int M) {
  one_.resize(1);
  Segment& s = one_[0];
  s.problem = &problem;
  s.xs = xs;
  s.out = out;
  s.objectives = M;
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
    const int width = std::max(1, seg.problem->batch_width());
    offsets_.push_back(values);
    values += static_cast<std::size_t>(count * terms * M);
    slot = std::max(slot, static_cast<std::size_t>(width * M));
    for (int c = 0; c < count; c += width)
      for (int t = 0; t < terms; ++t)
        items_.push_back(Item{static_cast<int>(k), c, static_cast<int>(std::min<long long>(count, c + width)), t});
  }
  if (term_values_.size() < values) term_values_.resize(values);
  if (scratch_.size() < threads_ * slot) scratch_.resize(threads_ * slot);
  const long long items = static_cast<long long>(items_.size());
#pragma omp parallel num_threads(threads_)
  {
    const int thread = omp_get_thread_num();
    const std::span<double> scratch(scratch_.data() + thread * slot, slot);
    ThreadWork work;
#pragma omp for schedule(dynamic, 1)
    for (long long n = 0; n < items; ++n) {
      const Item item = items_[static_cast<std::size_t>(n)];
      Segment& seg = segments[static_cast<std::size_t>(item.segment)];
      if (seg.cancel && seg.cancel->load(std::memory_order_relaxed)) {
        const std::lock_guard<std::mutex> lock(batch_failure_mutex);
        seg.cancelled = true;
        continue;
      }
      const double started = omp_get_wtime();
      const Problem& problem = *seg.problem;
      const int M = seg.objectives, d = problem.dimension(), terms = problem.terms();
      const auto values_of = [&](int i) {  // candidate i's M values under this item's term
        return term_values_.data() + offsets_[static_cast<std::size_t>(item.segment)] +
               (static_cast<std::size_t>(i) * terms + item.term) * M;
      };
      const auto evaluate = [&](int first, int last) {
        const auto chunk = seg.xs.subspan(static_cast<std::size_t>(first) * d, static_cast<std::size_t>(last - first) * d);
        if (M > 1) problem.evaluate_term_objectives_batch(chunk, last - first, item.term, scratch);
        else problem.evaluate_term_batch(chunk, last - first, item.term, scratch);
        for (int i = first; i < last; ++i) std::copy_n(scratch.data() + static_cast<std::size_t>(i - first) * M, M, values_of(i));
      };
      try {
        evaluate(item.first, item.last);
      } catch (...) {
        // Which candidate threw: each alone (a problem gives a candidate the same result alone).
        for (int i = item.first; i < item.last; ++i) try {
            evaluate(i, i + 1);
          } catch (...) {
            const std::lock_guard<std::mutex> lock(batch_failure_mutex);
            {
              seg.failures.resize(seg.out.size() / static_cast<std::size_t>(M));
              seg.failed_terms.resize(seg.failures.size());
              const auto k = static_cast<std::size_t>(i);
              if (!seg.failures[k] || item.term < seg.failed_terms[k])
                seg.failures[k] = std::current_exception(), seg.failed_terms[k] = item.term;
            }
          }
      }
      work.term_evaluations += item.last - item.first;
      work.seconds += omp_get_wtime() - started;
    }
    thread_work_[static_cast<std::size_t>(thread)].term_evaluations += work.term_evaluations;
    thread_work_[static_cast<std::size_t>(thread)].seconds += work.seconds;
  }
  for (std::size_t k = 0; k < segments.size(); ++k) {
    Segment& seg = segments[k];
    if (seg.cancelled) continue;
    const int M = seg.objectives, terms = seg.problem->terms();
    const long long count = static_cast<long long>(seg.out.size()) / M;
    for (long long i = 0; i < count; ++i) {
      if (!seg.failures.empty() && seg.failures[static_cast<std::size_t>(i)]) continue;
      const auto values = std::span<const double>(term_values_).subspan(offsets_[k] + static_cast<std::size_t>(i * terms * M),
                                                                        static_cast<std::size_t>(terms * M));
      if (M > 1) seg.problem->combine_objectives(values, seg.out.subspan(static_cast<std::size_t>(i * M), static_cast<std::size_t>(M)));
      else seg.out[static_cast<std::size_t>(i)] = seg.problem->combine(values);
    }
    evaluations_ += count;
  }
}

}  // namespace cdpr::opt
