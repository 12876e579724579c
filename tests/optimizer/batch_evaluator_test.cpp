#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <vector>

#include "optimizer/problem.hpp"

namespace cdpr::opt {
namespace {

// Three terms, batches of up to 8; records the size of every batch it is given.
class Recording : public Problem {
 public:
  int dimension() const override { return 2; }
  std::vector<double> lower_bounds() const override { return {-1, -1}; }
  std::vector<double> upper_bounds() const override { return {1, 1}; }
  int terms() const override { return 3; }
  int batch_width() const override { return 8; }
  double evaluate_term(std::span<const double> x, int t) const override { return x[0] * (t + 1) + x[1]; }
  void evaluate_term_batch(std::span<const double> xs, int count, int term, std::span<double> out) const override {
    {
      std::lock_guard lock(mutex_);
      sizes_.push_back(count);
    }
    Problem::evaluate_term_batch(xs, count, term, out);
  }
  std::vector<int> sizes() const {
    std::lock_guard lock(mutex_);
    std::vector<int> s = sizes_;
    std::sort(s.begin(), s.end());
    return s;
  }

 private:
  mutable std::mutex mutex_;
  mutable std::vector<int> sizes_;
};

// 100 candidates in batches of 8: twelve full chunks and one of 4 for each term, whatever the thread
// count (a part-full chunk costs nearly a full one, so there must not be one per thread); every
// thread's work is accounted for, and the costs do not depend on the thread count.
TEST(BatchEvaluator, OnePartFullChunkPerTermAndEveryEvaluationAccountedFor) {
  std::vector<double> xs(200);
  for (std::size_t i = 0; i < xs.size(); ++i) xs[i] = std::sin(0.37 * static_cast<double>(i));
  std::vector<double> reference;
  for (int threads : {1, 2}) {
    Recording problem;
    BatchEvaluator evaluator(threads);
    std::vector<double> costs(100);
    evaluator.evaluate(problem, xs, costs);
    evaluator.evaluate(problem, xs, costs);
    std::vector<int> expected(2 * 3 * 12, 8);
    expected.insert(expected.begin(), 2 * 3, 4);
    EXPECT_EQ(problem.sizes(), expected) << threads << " threads";
    ASSERT_EQ(evaluator.thread_work().size(), static_cast<std::size_t>(threads));
    long long total = 0;
    for (const auto& w : evaluator.thread_work()) {
      EXPECT_GE(w.seconds, 0.0);
      total += w.term_evaluations;
    }
    EXPECT_EQ(total, 2 * 100 * 3) << threads << " threads";
    if (reference.empty()) reference = costs;
    EXPECT_EQ(costs, reference) << threads << " threads";
  }
}

}  // namespace
}  // namespace cdpr::opt
