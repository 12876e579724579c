#include "optimizer/problem.hpp"

#include <omp.h>

#include <exception>
#include <stdexcept>

namespace cdpr::opt {

BatchEvaluator::BatchEvaluator(int threads) : threads_(threads > 0 ? threads : omp_get_num_procs()) {}

void BatchEvaluator::evaluate(const Problem& problem, std::span<const double> xs, std::span<double> costs) {
  const int d = problem.dimension();
  const int terms = problem.terms();
  const long long count = static_cast<long long>(costs.size());
  if (static_cast<long long>(xs.size()) != count * d) throw std::invalid_argument("batch: xs.size() != count * dimension");
  const long long pairs = count * terms;
  term_values_.resize(static_cast<std::size_t>(pairs));
  std::exception_ptr failure;
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads_)
  for (long long p = 0; p < pairs; ++p) {
    const long long i = p / terms;
    const int t = static_cast<int>(p % terms);
    try {
      term_values_[static_cast<std::size_t>(p)] = problem.evaluate_term(xs.subspan(static_cast<std::size_t>(i * d), d), t);
    } catch (...) {
#pragma omp critical(cdpr_batch_failure)
      if (!failure) failure = std::current_exception();
    }
  }
  if (failure) std::rethrow_exception(failure);
  for (long long i = 0; i < count; ++i)
    costs[static_cast<std::size_t>(i)] =
        problem.combine(std::span<const double>(term_values_).subspan(static_cast<std::size_t>(i * terms), terms));
  evaluations_ += count;
}

}  // namespace cdpr::opt
