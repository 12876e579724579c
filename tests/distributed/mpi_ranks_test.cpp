// The MPI backend (distributed/mpi_ranks.hpp) under a real mpirun: rank 0 runs these tests, every
// other rank serves. The truth for every cost is the same problem evaluated in this process alone.
// ctest runs it with 3 ranks (--oversubscribe on 2 cores); LostRank.* runs on its own (it stops
// ranks, and the session then exits without MPI_Finalize: a lost rank may never reach it).
#include <gtest/gtest.h>

#include <algorithm>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <random>
#include <stdexcept>
#include <thread>

#include "distributed/mpi_ranks.hpp"
#include "optimizer/broker.hpp"
#include "optimizer/remote.hpp"
#include "optimizer/tracker.hpp"

namespace {

using cdpr::opt::BatchEvaluator;
using cdpr::opt::EvaluationBroker;
using cdpr::opt::Problem;

cdpr::opt::RemoteEvaluator* ranks = nullptr;
int my_rank = 0;

// A problem of 3 terms, 4 lanes, each candidate ~0.1 ms of work, 0.1 ms more on rank 0 (so that
// every taker gets chunks):
// term t of x is Σ (x_i − t)² · (1 + i) with a sine, in a fixed order: any process gives it the
// same bits. "faulty": a candidate with x0 > 0.5 throws at term 1 ("candidate x0=…"). objectives 2:
// the second objective is the first's square root. `dimension` may depend on the rank ("mismatch").
class TestProblem final : public Problem {
 public:
  TestProblem(int dimension, bool faulty, int objectives) : d_(dimension), faulty_(faulty), m_(objectives) {}
  int dimension() const override { return d_; }
  std::vector<double> lower_bounds() const override { return std::vector<double>(static_cast<std::size_t>(d_), -1.0); }
  std::vector<double> upper_bounds() const override { return std::vector<double>(static_cast<std::size_t>(d_), 1.0); }
  int terms() const override { return 3; }
  int batch_width() const override { return 4; }
  int objectives() const override { return m_; }
  double evaluate_term(std::span<const double> x, int term) const override {
    // Rank 0 is slower (the value is the same): the other ranks' slots surely take chunks.
    if (my_rank == 0) std::this_thread::sleep_for(std::chrono::microseconds(100));
    if (faulty_ && term == 1 && x[0] > 0.5) throw std::runtime_error("candidate x0=" + std::to_string(x[0]) + " fails");
    double s = 0;
    for (int k = 0; k < 400; ++k)
      for (int i = 0; i < d_; ++i) s += std::sin(k * 1e-3 + (x[static_cast<std::size_t>(i)] - term) * (x[static_cast<std::size_t>(i)] - term) * (1 + i));
    return s;
  }
  double combine(std::span<const double> v) const override { return v[0] + 2 * v[1] + 3 * v[2]; }
  void evaluate_term_objectives_batch(std::span<const double> xs, int count, int term, std::span<double> out) const override {
    for (int i = 0; i < count; ++i) {
      const double f = evaluate_term(xs.subspan(static_cast<std::size_t>(i * d_), static_cast<std::size_t>(d_)), term);
      out[static_cast<std::size_t>(i * m_)] = f;
      for (int j = 1; j < m_; ++j) out[static_cast<std::size_t>(i * m_ + j)] = std::sqrt(std::abs(f)) * j;
    }
  }
  // Early stop's plumbing ("stopping"): a term whose value exceeds the candidate's bound is marked +∞.
  bool stops_early() const override { return true; }
  void evaluate_term_batch_bounded(std::span<const double> xs, int count, int term, std::span<const double> bounds,
                                   std::span<double> out) const override {
    evaluate_term_batch(xs, count, term, out);
    for (int i = 0; i < count; ++i)
      if (out[static_cast<std::size_t>(i)] > bounds[static_cast<std::size_t>(i)]) out[static_cast<std::size_t>(i)] = INFINITY;
  }
  void combine_objectives(std::span<const double> v, std::span<double> out) const override {
    for (int j = 0; j < m_; ++j) out[static_cast<std::size_t>(j)] = v[static_cast<std::size_t>(j)] + v[static_cast<std::size_t>(m_ + j)] * v[static_cast<std::size_t>(2 * m_ + j)];
  }

 private:
  int d_;
  bool faulty_;
  int m_;
};

// The worker ranks' factory: "sphere", "faulty", "objectives", "mismatch" (another dimension off
// rank 0), "unbuildable" (throws off rank 0).
std::unique_ptr<Problem> build(const std::string& description) {
  if (description == "sphere") return std::make_unique<TestProblem>(3, false, 1);
  if (description == "faulty") return std::make_unique<TestProblem>(3, true, 1);
  if (description == "objectives") return std::make_unique<TestProblem>(3, false, 2);
  if (description == "mismatch") return std::make_unique<TestProblem>(my_rank == 0 ? 3 : 4, false, 1);
  if (description == "unbuildable") {
    if (my_rank != 0) throw std::runtime_error("no such problem here");
    return std::make_unique<TestProblem>(3, false, 1);
  }
  throw std::runtime_error("unknown test problem " + description);
}

std::vector<double> candidates(int count, int dimension, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> xs(static_cast<std::size_t>(count * dimension));
  for (double& x : xs) x = u(rng);
  return xs;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

long long bytes_to_ranks() {
  long long n = 0;
  for (const auto& w : ranks->rank_work()) n += w.bytes_sent;
  return n;
}

long long remote_evaluations() {
  long long n = 0;
  for (const auto& w : ranks->rank_work()) n += w.term_evaluations;
  return n;
}

TEST(MpiRanks, EveryOtherRankSaysHello) {
  ASSERT_NE(ranks, nullptr);
  const auto work = ranks->rank_work();
  ASSERT_GE(work.size(), 1u);
  int rank = 1;
  for (const auto& w : work) {
    EXPECT_EQ(w.rank, rank++);
    EXPECT_GE(w.threads, 1);
    EXPECT_GT(w.pid, 0);
    EXPECT_TRUE(w.alive);
  }
  EXPECT_GE(ranks->slots(), static_cast<int>(work.size()));
}

TEST(MpiRanks, BatchEvaluatorGivesTheBitsOfOneProcess) {
  const auto problem = build("sphere");
  const auto xs = candidates(37, 3, 1);
  std::vector<double> alone(37), spread(37);
  BatchEvaluator(1).evaluate(*problem, xs, alone);
  EXPECT_FALSE(ranks->serves(*problem));
  {
    const cdpr::opt::Publication published(ranks, *problem, "sphere");
    EXPECT_TRUE(ranks->serves(*problem));
    const auto before = ranks->rank_work();
    BatchEvaluator evaluator(1, ranks);
    for (int round = 0; round < 3; ++round) {  // the takers sleep between batches and wake for the next
      std::fill(spread.begin(), spread.end(), 0.0);
      evaluator.evaluate(*problem, xs, spread);
      EXPECT_TRUE(same_bits(alone, spread)) << "round " << round;
    }
    // Every rank was sent chunks (each slot takes one as the batch starts; whose copy is used
    // depends on timing: a slow rank's are backed up here), and every chunk was counted once:
    // 37 candidates × 3 terms, 3 rounds, here or there.
    const auto after = ranks->rank_work();
    long long there = 0;
    for (std::size_t r = 0; r < after.size(); ++r) {
      EXPECT_GT(after[r].bytes_sent, before[r].bytes_sent) << "rank " << after[r].rank;
      there += after[r].term_evaluations - before[r].term_evaluations;
    }
    long long here = 0;
    for (const auto& t : evaluator.thread_work()) here += t.term_evaluations;
    EXPECT_EQ(here + there, 3 * 37 * 3);
  }
  EXPECT_FALSE(ranks->serves(*problem));  // retired with its publication
}

TEST(MpiRanks, ObjectivesTravelToo) {
  const auto problem = build("objectives");
  const auto xs = candidates(21, 3, 2);
  std::vector<double> alone(42), spread(42);
  BatchEvaluator(1).evaluate_objectives(*problem, xs, alone);
  const cdpr::opt::Publication published(ranks, *problem, "objectives");
  const long long sent = bytes_to_ranks();
  BatchEvaluator(1, ranks).evaluate_objectives(*problem, xs, spread);
  EXPECT_TRUE(same_bits(alone, spread));
  EXPECT_GT(bytes_to_ranks(), sent);  // chunks went out (whose copy was used is timing)
}

TEST(MpiRanks, BrokerGivesTheBitsOfOneProcess) {
  const auto problem = build("sphere");
  const cdpr::opt::Publication published(ranks, *problem, "sphere");
  EvaluationBroker broker(1, {}, ranks);
  EXPECT_EQ(broker.remote_threads(), ranks->threads());
  const long long before = remote_evaluations();
  // Four runs at once, each a few batches of its own candidates (serial optimizers ask for 1).
  std::vector<std::thread> runs;
  std::atomic<int> wrong{0};
  for (int k = 0; k < 4; ++k)
    runs.emplace_back([&, k] {
      EvaluationBroker::Client client(broker, nullptr, nullptr, problem.get());
      for (int batch = 0; batch < 5; ++batch) {
        const int count = 1 + (k * 5 + batch) % 7;
        const auto xs = candidates(count, 3, static_cast<unsigned>(100 + 10 * k + batch));
        std::vector<double> alone(static_cast<std::size_t>(count)), spread(static_cast<std::size_t>(count));
        BatchEvaluator(1).evaluate(*problem, xs, alone);
        client.evaluate(*problem, xs, spread);
        if (!same_bits(alone, spread)) ++wrong;
      }
    });
  for (auto& r : runs) r.join();
  EXPECT_EQ(wrong, 0);
  EXPECT_GT(remote_evaluations(), before);
}

// Early stop's bounds go to the ranks with the candidates and its marks come back: the costs and the
// stopped flags are one process's, through the batch evaluator and the broker (where a run without
// bounds shares the chunks).
TEST(MpiRanks, EarlyStopBoundsTravelToo) {
  const auto problem = build("sphere");
  const int n = 37;
  const auto xs = candidates(n, 3, 9);
  std::vector<double> full(n);
  BatchEvaluator(1).evaluate(*problem, xs, full);
  std::vector<double> bounds(n);
  for (int i = 0; i < n; ++i) bounds[static_cast<std::size_t>(i)] = i % 3 == 0 ? INFINITY : full[static_cast<std::size_t>(i)] - 1.0;
  std::vector<double> alone(n), spread(n), shared(n), plain(n);
  std::vector<char> stopped_alone(n), stopped_spread(n), stopped_shared(n);
  BatchEvaluator(1).evaluate_bounded(*problem, xs, bounds, alone, stopped_alone);
  EXPECT_GT(std::count(stopped_alone.begin(), stopped_alone.end(), char{1}), 0);
  const cdpr::opt::Publication published(ranks, *problem, "sphere");
  const long long sent = bytes_to_ranks();
  BatchEvaluator(1, ranks).evaluate_bounded(*problem, xs, bounds, spread, stopped_spread);
  EXPECT_TRUE(same_bits(alone, spread));
  EXPECT_EQ(stopped_alone, stopped_spread);
  EXPECT_GT(bytes_to_ranks(), sent);
  // Through the broker, two candidates a request (half a chunk): with both clients live, a part-full
  // chunk waits for both, so every chunk holds a bounded and a plain run's candidates.
  EvaluationBroker broker(1, {}, ranks);
  const long long before = bytes_to_ranks();
  {
    EvaluationBroker::Client bounded(broker, nullptr, nullptr, problem.get()), unbounded(broker, nullptr, nullptr, problem.get());
    std::thread other([&] {
      for (int i = 0; i + 2 <= n; i += 2)
        unbounded.evaluate(*problem, std::span(xs).subspan(static_cast<std::size_t>(i) * 3, 6), std::span(plain).subspan(static_cast<std::size_t>(i), 2));
    });
    for (int i = 0; i + 2 <= n; i += 2)
      bounded.evaluate_bounded(*problem, std::span(xs).subspan(static_cast<std::size_t>(i) * 3, 6), std::span(bounds).subspan(static_cast<std::size_t>(i), 2),
                               std::span(shared).subspan(static_cast<std::size_t>(i), 2), std::span(stopped_shared).subspan(static_cast<std::size_t>(i), 2));
    other.join();
  }
  EXPECT_GT(bytes_to_ranks(), before);
  for (int i = 0; i + 2 <= n; ++i) {  // (candidate n − 1, odd, was not sent)
    EXPECT_EQ(std::memcmp(&alone[i], &shared[i], sizeof(double)), 0) << i;
    EXPECT_EQ(stopped_alone[i], stopped_shared[i]) << i;
    EXPECT_EQ(std::memcmp(&full[i], &plain[i], sizeof(double)), 0) << "the run without bounds in the same chunks is not cut: " << i;
  }
}

// A candidate that throws on another rank fails as it would here: the first failed candidate's
// message, and its neighbours' costs are kept.
TEST(MpiRanks, ACandidateThatThrowsThereFailsAsHere) {
  const auto problem = build("faulty");
  auto xs = candidates(24, 3, 3);
  for (int i = 0; i < 24; ++i) xs[static_cast<std::size_t>(i * 3)] = i == 13 || i == 22 ? 0.75 : -0.5;
  std::string here, there;
  std::vector<double> costs(24);
  try {
    BatchEvaluator(1).evaluate(*problem, xs, costs);
  } catch (const std::exception& e) {
    here = e.what();
  }
  ASSERT_EQ(here, "candidate x0=0.750000 fails");
  const cdpr::opt::Publication published(ranks, *problem, "faulty");
  const long long sent = bytes_to_ranks();
  for (int round = 0; round < 3; ++round) {
    try {
      BatchEvaluator(1, ranks).evaluate(*problem, xs, costs);
    } catch (const std::exception& e) {
      there = e.what();
    }
    EXPECT_EQ(there, here);
  }
  EXPECT_GT(bytes_to_ranks(), sent);
  // Through the broker: the run's evaluate throws it.
  EvaluationBroker broker(1, {}, ranks);
  EvaluationBroker::Client client(broker, nullptr, nullptr, problem.get());
  for (int round = 0; round < 3; ++round) {
    there.clear();
    try {
      client.evaluate(*problem, xs, costs);
    } catch (const std::exception& e) {
      there = e.what();
    }
    EXPECT_EQ(there, here);
  }
}

// What publishing `problem` throws ("" if it does not).
std::string publication_error(const Problem& problem, const std::string& description) {
  try {
    ranks->publish(problem, description);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ranks->retire(problem);
  return "";
}

TEST(MpiRanks, APublicationARankCannotBuildFailsNamingIt) {
  const auto problem = build("unbuildable");
  const std::string error = publication_error(*problem, "unbuildable");
  EXPECT_NE(error.find("rank 1 cannot evaluate the problem: no such problem here"), std::string::npos) << error;
  EXPECT_FALSE(ranks->serves(*problem));
  // Not published: a batch of it is evaluated here alone, with the same bits.
  const auto xs = candidates(9, 3, 4);
  std::vector<double> alone(9), spread(9);
  BatchEvaluator(1).evaluate(*problem, xs, alone);
  BatchEvaluator(1, ranks).evaluate(*problem, xs, spread);
  EXPECT_TRUE(same_bits(alone, spread));
}

TEST(MpiRanks, APublicationThatBuildsAnotherProblemThereFails) {
  const auto problem = build("mismatch");
  const std::string error = publication_error(*problem, "mismatch");
  EXPECT_NE(error.find("another dimension"), std::string::npos) << error;
  EXPECT_FALSE(ranks->serves(*problem));
}

// A rank that stops answering (SIGSTOP: alive to MPI, silent to us) holds no batch: a local thread
// backs up what it held, with the same bits; it is lost within the timeout and gets no more work.
// Through the broker (no backups), the chunks it held fail after the timeout, naming it. Runs
// alone (ctest MPI.LostRank, 3 ranks): the session then exits without MPI_Finalize.
TEST(LostRank, ASilentRankHoldsNoBatchAndIsLeftOut) {
  const auto work = ranks->rank_work();
  ASSERT_EQ(work.size(), 2u) << "run with 3 ranks";
  const auto problem = build("sphere");
  const cdpr::opt::Publication published(ranks, *problem, "sphere");
  const auto xs = candidates(40, 3, 5);
  std::vector<double> alone(40), spread(40);
  BatchEvaluator(1).evaluate(*problem, xs, alone);
  const auto seconds_since = [](auto t) { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(); };

  // Rank 2 silent under the broker: the run fails with RankFailure naming it, after the 2 s.
  const auto& second = work[1];
  ASSERT_EQ(kill(static_cast<pid_t>(second.pid), SIGSTOP), 0);
  {
    EvaluationBroker broker(1, {}, ranks);
    EvaluationBroker::Client client(broker, nullptr, nullptr, problem.get());
    const auto started = std::chrono::steady_clock::now();
    std::string failure;
    try {
      client.evaluate(*problem, xs, spread);
    } catch (const cdpr::opt::RankFailure& e) {
      failure = e.what();
    }
    EXPECT_NE(failure.find("rank 2 (host"), std::string::npos) << failure;
    EXPECT_NE(failure.find("did not answer for 2 s"), std::string::npos) << failure;
    EXPECT_LT(seconds_since(started), 10.0);  // the 2 s timeout, not a hang
    EXPECT_FALSE(ranks->rank_work()[1].alive);
    EXPECT_TRUE(ranks->rank_work()[0].alive);
  }

  // Rank 1 silent under BatchEvaluator: its chunks are backed up here, the batches finish with
  // the bits of one process long before the timeout, and it is lost by the timeout.
  const auto& first = work[0];
  ASSERT_EQ(kill(static_cast<pid_t>(first.pid), SIGSTOP), 0);
  const auto stopped = std::chrono::steady_clock::now();
  BatchEvaluator evaluator(1, ranks);
  for (int round = 0; round < 3; ++round) {
    std::fill(spread.begin(), spread.end(), 0.0);
    evaluator.evaluate(*problem, xs, spread);
    EXPECT_TRUE(same_bits(alone, spread)) << "round " << round;
  }
  EXPECT_LT(seconds_since(stopped), 2.0);
  while (ranks->rank_work()[0].alive && seconds_since(stopped) < 10) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_FALSE(ranks->rank_work()[0].alive);
  EXPECT_NE(ranks->rank_work()[0].lost.find("did not answer"), std::string::npos);
  std::fill(spread.begin(), spread.end(), 0.0);
  evaluator.evaluate(*problem, xs, spread);  // no rank left: this process alone
  EXPECT_TRUE(same_bits(alone, spread));
  kill(static_cast<pid_t>(first.pid), SIGCONT);
  kill(static_cast<pid_t>(second.pid), SIGCONT);
}

}  // namespace

int main(int argc, char** argv) {
  cdpr::mpi::RanksOptions options;
  options.timeout = std::chrono::milliseconds(2000);
  options.heartbeat = std::chrono::milliseconds(250);
  cdpr::mpi::Session session(argc, argv, options);
  my_rank = session.rank();
  if (session.rank() != 0) return session.serve(build);
  ranks = session.ranks();
  if (!ranks) {
    std::fprintf(stderr, "mpi_ranks_tests: run under mpirun with at least 2 ranks\n");
    return 1;
  }
  ::testing::InitGoogleTest(&argc, argv);
  return session.end(RUN_ALL_TESTS());
}
