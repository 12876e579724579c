// The evaluation broker (optimizer/broker.hpp): every algorithm computes the same bits under it as
// alone; part-full chunks only when every live run waits; cancel, failures and bounds per run.
#include "optimizer/broker.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <latch>
#include <memory>
#include <mutex>
#include <thread>

#include "optimizer/algorithms.hpp"
#include "optimizer/tracker.hpp"

namespace cdpr::opt {
namespace {

// A shifted Rastrigin in 3-D, two terms (the second scaled), chunks of 8 like the kernel's. It
// records every chunk it is given, with whether every live run was waiting at that moment.
class Lanes8 : public Problem {
 public:
  int dimension() const override { return 3; }
  std::vector<double> lower_bounds() const override { return {-5, -5, -5}; }
  std::vector<double> upper_bounds() const override { return {5, 5, 5}; }
  int terms() const override { return 2; }
  int batch_width() const override { return 8; }
  double evaluate_term(std::span<const double> x, int term) const override {
    double f = 30;
    for (int j = 0; j < 3; ++j) {
      const double z = x[j] - 0.7 * (j + 1);
      f += z * z - 10 * std::cos(2 * M_PI * z);
    }
    return (term + 1) * f;
  }
  double combine(std::span<const double> v) const override { return v[0] + 0.25 * v[1]; }
  void evaluate_term_batch(std::span<const double> xs, int count, int term, std::span<double> out) const override {
    if (on_chunk) on_chunk(count);
    Problem::evaluate_term_batch(xs, count, term, out);
  }
  std::function<void(int)> on_chunk;
};

// Two objectives for nsga2: the Rastrigin above and the distance to the origin.
class TwoObjectives : public Lanes8 {
 public:
  int objectives() const override { return 2; }
  void evaluate_term_objectives_batch(std::span<const double> xs, int count, int term, std::span<double> out) const override {
    for (int i = 0; i < count; ++i) {
      const auto x = xs.subspan(static_cast<std::size_t>(i) * 3, 3);
      out[2 * i] = evaluate_term(x, term);
      out[2 * i + 1] = std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    }
  }
  void combine_objectives(std::span<const double> v, std::span<double> out) const override {
    out[0] = v[0] + 0.25 * v[2];
    out[1] = v[1];
  }
};

AlgorithmOptions options_for(const std::string& algorithm, std::uint64_t seed) {
  AlgorithmOptions o;
  o.algorithm = algorithm;
  o.run.population = 12;
  o.run.iterations = 25;  // 300 evaluations
  o.run.seed = seed;
  return o;
}

void expect_same_run(const Summary& alone, const Summary& brokered, const std::string& what) {
  EXPECT_EQ(alone.best_cost, brokered.best_cost) << what;
  EXPECT_EQ(alone.best_x, brokered.best_x) << what;
  EXPECT_EQ(alone.evaluations, brokered.evaluations) << what;
  EXPECT_EQ(alone.termination, brokered.termination) << what;
  ASSERT_EQ(alone.convergence.size(), brokered.convergence.size()) << what;
  for (std::size_t k = 0; k < alone.convergence.size(); ++k) {
    EXPECT_EQ(alone.convergence[k].iteration, brokered.convergence[k].iteration) << what << " point " << k;
    EXPECT_EQ(alone.convergence[k].evaluations, brokered.convergence[k].evaluations) << what << " point " << k;
    EXPECT_EQ(alone.convergence[k].best_cost, brokered.convergence[k].best_cost) << what << " point " << k;
  }
  ASSERT_EQ(alone.pareto.size(), brokered.pareto.size()) << what;
  for (std::size_t k = 0; k < alone.pareto.size(); ++k) {
    EXPECT_EQ(alone.pareto[k].x, brokered.pareto[k].x) << what;
    EXPECT_EQ(alone.pareto[k].f, brokered.pareto[k].f) << what;
  }
}

// Every algorithm of the registry, two seeds each, all at once on one broker (so serial runs share
// chunks with batch runs and with each other), against each run alone on its own evaluator: the same
// final cost, best point, evaluations, termination, curve and Pareto front, on 1 and 2 threads.
TEST(EvaluationBroker, EveryAlgorithmComputesTheSameBitsAsAlone) {
  const Lanes8 single;
  const TwoObjectives multi;
  for (int threads : {1, 2}) {
    struct Job {
      std::string algorithm;
      std::uint64_t seed;
      const Problem* problem;
      Summary alone, brokered;
    };
    std::vector<Job> jobs;
    for (const AlgorithmInfo& info : algorithm_registry())
      for (std::uint64_t seed : {1u, 2u}) jobs.push_back({info.name, seed, info.multi_objective ? &multi : &single, {}, {}});
    for (Job& j : jobs) {
      BatchEvaluator alone(threads);
      j.alone = run_algorithm(*j.problem, alone, options_for(j.algorithm, j.seed));
    }
    EvaluationBroker broker(threads);
    EvaluationBroker::Account account;
    std::vector<std::thread> runs;
    for (Job& j : jobs)
      runs.emplace_back([&broker, &account, &j] {
        EvaluationBroker::Client client(broker, nullptr, &account);
        j.brokered = run_algorithm(*j.problem, client, options_for(j.algorithm, j.seed));
      });
    for (auto& t : runs) t.join();
    for (const Job& j : jobs) expect_same_run(j.alone, j.brokered, j.algorithm + " seed " + std::to_string(j.seed) + ", " +
                                                                         std::to_string(threads) + " threads");
    long long evaluations = 0;
    for (const Job& j : jobs) evaluations += j.brokered.evaluations * 2;  // two terms each
    EXPECT_EQ(account.counts().evaluations, evaluations);
    EXPECT_EQ(broker.counts().evaluations, evaluations);
    EXPECT_LE(account.counts().evaluations, account.counts().lanes);  // how full: timing, not checked
  }
}

// Ten serial runs of one point at a time on chunks of 8: a part-full chunk is evaluated only while
// every live run waits (none is between evaluations), and every evaluation is accounted for. (Checked
// while the chunk computes, which on one thread is the moment it was taken; on two, the other
// thread may answer runs meanwhile, so there only the counts are checked.)
TEST(EvaluationBroker, APartFullChunkOnlyWhenEveryLiveRunWaits) {
  for (int threads : {1, 2}) {
    Lanes8 problem;
    EvaluationBroker broker(threads);
    constexpr int kRuns = 10, kEvaluations = 61;  // 610 candidates: no schedule fills chunks of 8 exactly
    std::atomic<int> evaluating{0}, part_full{0}, violations{0};
    problem.on_chunk = [&](int count) {
      if (count == 8) return;
      ++part_full;
      if (threads == 1 && evaluating.load() < broker.live()) ++violations;
    };
    std::latch all_live(kRuns);
    std::vector<std::thread> runs;
    for (int r = 0; r < kRuns; ++r)
      runs.emplace_back([&, r] {
        EvaluationBroker::Client client(broker);
        all_live.arrive_and_wait();  // no run joins while a round is computed
        for (int k = 0; k < kEvaluations; ++k) {
          const double x[3] = {0.01 * r, 0.02 * k, -0.5};
          double cost = 0;
          ++evaluating;
          client.evaluate(problem, x, std::span(&cost, 1));
          --evaluating;
          EXPECT_EQ(cost, problem.combine(std::vector<double>{problem.evaluate_term(x, 0), problem.evaluate_term(x, 1)}));
        }
      });
    for (auto& t : runs) t.join();
    EXPECT_EQ(violations.load(), 0) << threads << " threads";
    const LaneCounts c = broker.counts();
    EXPECT_EQ(c.evaluations, 2LL * kRuns * kEvaluations);
    // How full the chunks are depends on timing (runs that wait a chunk longer fall behind and end
    // alone, with fewer live runs to share with); the rule above is what holds. At scale the
    // lanes are full: 0.9999 in the paper-budget comparison (results/comparison-paper-scenario.md).
    EXPECT_LE(c.occupancy(), 1.0);
    EXPECT_GT(part_full.load(), 0) << "610 candidates never fill chunks of 8 exactly";
  }
}

// A cancelled request that waits in a part-full chunk (another run of its group is still computing)
// is answered without being evaluated, within the 20 ms the broker's threads look again; the chunk
// rule then goes on as before.
TEST(EvaluationBroker, ACancelledRequestInAPartFullChunkIsAnsweredUnevaluated) {
  Lanes8 problem;
  std::atomic<int> chunks{0};
  problem.on_chunk = [&](int) { ++chunks; };
  EvaluationBroker broker(1);
  std::atomic<bool> cancel{false};
  auto thinking = std::make_unique<EvaluationBroker::Client>(broker, &cancel);  // live, never submits
  std::atomic<bool> stopped{false};
  std::thread run([&] {
    EvaluationBroker::Client client(broker, &cancel);
    const double x[3] = {0.1, 0.2, 0.3};
    double cost = 0;
    try {
      client.evaluate(problem, x, std::span(&cost, 1));
    } catch (const StopRun& s) {
      stopped = s.reason == Termination::cancelled;
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(chunks.load(), 0) << "a part-full chunk went while a run of its group was computing";
  cancel = true;
  run.join();
  EXPECT_TRUE(stopped.load());
  EXPECT_EQ(chunks.load(), 0) << "the cancelled candidate was evaluated";
  thinking.reset();
  EvaluationBroker::Client alone(broker);  // the only live run: its part-full chunk goes at once
  const double x[3] = {0.4, 0.5, 0.6};
  double cost = 0;
  alone.evaluate(problem, x, std::span(&cost, 1));
  EXPECT_EQ(cost, problem.combine(std::vector<double>{problem.evaluate_term(x, 0), problem.evaluate_term(x, 1)}));
  EXPECT_EQ(chunks.load(), 2);  // one chunk, two terms
}

// Eight runs in lockstep share every chunk; one of them evaluates a candidate that throws: that run
// alone gets the exception (traced to its candidate by evaluating the chunk's candidates alone),
// the others get their costs, bit-identical to evaluating them directly.
TEST(EvaluationBroker, AFailureInASharedChunkStaysWithItsRun) {
  class Throwing : public Lanes8 {
   public:
    double evaluate_term(std::span<const double> x, int term) const override {
      if (x[0] > 4) throw std::runtime_error("candidate " + std::to_string(x[0]));
      return Lanes8::evaluate_term(x, term);
    }
  } problem;
  std::atomic<int> full{0};
  problem.on_chunk = [&](int count) { full += count == 8; };
  EvaluationBroker broker(1);
  std::atomic<int> failed{0}, finished{0}, wrong{0};
  std::latch all_live(8);
  std::vector<std::thread> runs;
  for (int r = 0; r < 8; ++r)
    runs.emplace_back([&, r] {
      EvaluationBroker::Client client(broker);
      all_live.arrive_and_wait();
      try {
        for (int k = 0; k < 20; ++k) {
          const double x[3] = {r == 3 && k == 10 ? 4.5 : 0.05 * k - 0.1 * r, 0.3, -0.2};
          double cost = 0;
          client.evaluate(problem, x, std::span(&cost, 1));
          if (cost != problem.combine(std::vector<double>{problem.evaluate_term(x, 0), problem.evaluate_term(x, 1)})) ++wrong;
        }
        ++finished;
      } catch (const std::runtime_error& e) {
        EXPECT_EQ(r, 3);
        EXPECT_STREQ(e.what(), "candidate 4.500000");
        ++failed;
      }
    });
  for (auto& t : runs) t.join();
  EXPECT_EQ(failed.load(), 1);
  EXPECT_EQ(finished.load(), 7);
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_GT(full.load(), 0) << "the runs shared chunks";
  EXPECT_EQ(broker.live(), 0);
}

// A one-run job beside a 64-run job on one thread: the large job always has a full chunk pending,
// but the small one's request is served in its turn (within a few chunks), not when the large job
// ends: its part-full chunk waits only for runs that could add to it.
TEST(EvaluationBroker, ASmallJobBesideALargeOneIsServedInItsTurn) {
  Lanes8 problem;
  EvaluationBroker broker(1);
  EvaluationBroker::Account large, small;
  constexpr int kRuns = 64, kEvaluations = 100;  // always 8 or more of its candidates pending
  std::atomic<int> done{0};
  std::latch started(kRuns + 1);
  std::vector<std::thread> runs;
  for (int r = 0; r < kRuns; ++r)
    runs.emplace_back([&, r] {
      EvaluationBroker::Client client(broker, nullptr, &large);
      started.arrive_and_wait();
      for (int k = 0; k < kEvaluations; ++k) {
        const double x[3] = {0.01 * r, 0.001 * k, 0};
        double cost = 0;
        client.evaluate(problem, x, std::span(&cost, 1));
        ++done;
      }
    });
  Lanes8 other;  // another job: its own problem, never in the large job's chunks
  int done_when_served = 0;
  {
    EvaluationBroker::Client client(broker, nullptr, &small);
    started.arrive_and_wait();
    while (done.load() < 200) std::this_thread::yield();  // the large job is under way
    const double x[3] = {1, 2, 3};
    double cost = 0;
    client.evaluate(other, x, std::span(&cost, 1));
    done_when_served = done.load();
  }
  for (auto& t : runs) t.join();
  EXPECT_LT(done_when_served, kRuns * kEvaluations / 2) << "the small job waited for the large one";
  EXPECT_EQ(small.counts().evaluations, 2);
  EXPECT_EQ(large.counts().evaluations, 2LL * kRuns * kEvaluations);
}

// A batch with one throwing candidate among eight: the run gets that candidate's exception, the
// first one's when several throw (as BatchEvaluator alone does).
TEST(EvaluationBroker, TheFirstFailedCandidatesExceptionAsAlone) {
  class Throwing : public Lanes8 {
   public:
    double evaluate_term(std::span<const double> x, int term) const override {
      if (x[0] > 1) throw std::runtime_error("candidate " + std::to_string(static_cast<int>(x[0])));
      return Lanes8::evaluate_term(x, term);
    }
  } problem;
  std::vector<double> xs(3 * 20, 0.0);
  xs[3 * 13] = 13, xs[3 * 17] = 17;
  std::vector<double> costs(20);
  for (int which = 0; which < 2; ++which) {
    try {
      if (which == 0) {
        BatchEvaluator alone(2);
        alone.evaluate(problem, xs, costs);
      } else {
        EvaluationBroker broker(2);
        EvaluationBroker::Client client(broker);
        client.evaluate(problem, xs, costs);
      }
      ADD_FAILURE() << "no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "candidate 13") << which;
    }
  }
}

}  // namespace
}  // namespace cdpr::opt
