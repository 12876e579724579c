#include "optimizer/problem.hpp"

#include <omp.h>

#include <algorithm>
#include <exception>
#include <stdexcept>

namespace cdpr::opt {

BatchEvaluator::BatchEvaluator(int threads) : threads_(threads > 0 ? threads : omp_get_num_procs()) {}

void BatchEvaluator::evaluate(const Problem& problem, std::span<const double> xs, std::span<double> costs) {
  const int d = problem.dimension();
  const int terms = problem.terms();
  const long long count = static_cast<long long>(costs.size());
  if (static_cast<long long>(xs.size()) != count * d) throw std::invalid_argument("batch: xs.size() != count * dimension");
  const int width = std::max(1, problem.batch_width());
  term_values_.resize(static_cast<std::size_t>(count * terms));
  // Even shares per thread, each cut into chunks of at most `width` candidates. The full chunks are
  // queued before the shares' part-full tails: the threads take items in queue order, so the short
  // tails fill in at the end for whichever thread is ahead (longest first balances best). Which
  // thread runs a chunk, and in what order, changes no result: lanes are independent.
  chunks_.clear();
  for (int pass = 0; pass < 2; ++pass)
    for (int share = 0; share < threads_; ++share) {
      const int first = static_cast<int>(count * share / threads_), last = static_cast<int>(count * (share + 1) / threads_);
      for (int c = first; c < last; c += width) {
        const bool full = last - c >= width;
        if (full == (pass == 0)) chunks_.emplace_back(c, std::min(last, c + width));
      }
    }
  const long long items = static_cast<long long>(chunks_.size()) * terms;
  std::exception_ptr failure;
  if (scratch_.size() < static_cast<std::size_t>(threads_ * width)) scratch_.resize(static_cast<std::size_t>(threads_ * width));
#pragma omp parallel num_threads(threads_)
  {
    const std::span<double> out(scratch_.data() + static_cast<std::size_t>(omp_get_thread_num() * width),
                                static_cast<std::size_t>(width));
#pragma omp for schedule(dynamic, 1)
    for (long long item = 0; item < items; ++item) {
      const auto [first, last] = chunks_[static_cast<std::size_t>(item / terms)];
      const int t = static_cast<int>(item % terms);
      try {
        problem.evaluate_term_batch(xs.subspan(static_cast<std::size_t>(first) * d, static_cast<std::size_t>(last - first) * d),
                                    last - first, t, out);
        for (int i = first; i < last; ++i)
          term_values_[static_cast<std::size_t>(i) * terms + t] = out[static_cast<std::size_t>(i - first)];
      } catch (...) {
#pragma omp critical(cdpr_batch_failure)
        if (!failure) failure = std::current_exception();
      }
    }
  }
  if (failure) std::rethrow_exception(failure);
  for (long long i = 0; i < count; ++i)
    costs[static_cast<std::size_t>(i)] =
        problem.combine(std::span<const double>(term_values_).subspan(static_cast<std::size_t>(i * terms), terms));
  evaluations_ += count;
}

}  // namespace cdpr::opt
