#pragma once
// What an optimizer sees: a box-bounded problem and a batch evaluation. Nothing here knows about
// robots (pagmo2's split of problem and batch evaluator).
#include <atomic>
#include <cstddef>
#include <exception>
#include <memory>
#include <span>
#include <vector>

namespace cdpr::opt {

/// A box-bounded minimisation problem. One evaluation of a candidate x is `terms()` independent
/// pieces (for a tuning problem: one rollout per scenario) that `combine` reduces to the cost.
/// evaluate_term must be safe to call concurrently from many threads.
class Problem {
 public:
  virtual ~Problem() = default;
  virtual int dimension() const = 0;
  virtual std::vector<double> lower_bounds() const = 0;
  virtual std::vector<double> upper_bounds() const = 0;
  virtual int terms() const { return 1; }
  virtual double evaluate_term(std::span<const double> x, int term) const = 0;
  virtual double combine(std::span<const double> term_values) const { return term_values[0]; }

  /// How many candidates evaluate_term_batch takes at once (SIMD lanes); 1: one at a time.
  virtual int batch_width() const { return 1; }
  /// out[i] = evaluate_term(candidate i, term) for i < count ≤ batch_width(); xs is count × dimension.
  /// A problem that overrides it must give every candidate the same result it gives alone.
  virtual void evaluate_term_batch(std::span<const double> xs, int count, int term, std::span<double> out) const {
    const int d = dimension();
    for (int i = 0; i < count; ++i) out[i] = evaluate_term(xs.subspan(static_cast<std::size_t>(i) * d, d), term);
  }

  /// Early stop (optimizer.early_stop, issue 26): whether evaluate_term_batch_bounded can stop a
  /// candidate before its evaluation ends. A problem that says so keeps its term values ≥ 0.
  virtual bool stops_early() const { return false; }
  /// As evaluate_term_batch, except that candidate i may stop as soon as its partial value under this
  /// term alone proves its combined cost above bounds[i] (count entries; +∞: never). out[i] is then
  /// +∞, the mark of a stopped term: the evaluator reports such a candidate's cost as
  /// nextafter(bounds[i], +∞), a lower bound on its true cost. Candidates that do not stop get
  /// exactly evaluate_term_batch's values. Default: none stops.
  virtual void evaluate_term_batch_bounded(std::span<const double> xs, int count, int term,
                                           std::span<const double> bounds, std::span<double> out) const {
    (void)bounds;
    evaluate_term_batch(xs, count, term, out);
  }

  // Multi-objective problems (nsga2). A problem with objectives() = M > 1 gives, per term, M values
  // per candidate, and combines a candidate's terms × M values into its M objectives.
  virtual int objectives() const { return 1; }
  /// out[i·M + j] = objective j of candidate i < count under `term`. Default: the single cost.
  virtual void evaluate_term_objectives_batch(std::span<const double> xs, int count, int term,
                                              std::span<double> out) const {
    evaluate_term_batch(xs, count, term, out);
  }
  /// The M objectives from term_values[t·M + j]. Default: the single cost, combine().
  virtual void combine_objectives(std::span<const double> term_values, std::span<double> out) const {
    out[0] = combine(term_values);
  }
};

/// One chunk of `count` candidates under one term: M values each (evaluate_term_objectives_batch
/// when M > 1, else evaluate_term_batch, or evaluate_term_batch_bounded with `bounds`). out is count × M.
void evaluate_chunk(const Problem& problem, std::span<const double> xs, int count, int term, int M, std::span<double> out,
                    std::span<const double> bounds = {});
/// Early stop: the cost of a candidate whose evaluation stopped under `bound`, the least double above
/// it (an algorithm that keeps a candidate only when its cost is ≤ bound never keeps it).
double stopped_cost(double bound);
/// Early stop's combine of one candidate's terms: stopped (a term marked +∞): out = stopped_cost(bound),
/// true; else out = combine_terms' cost, false.
bool combine_bounded(const Problem& problem, std::span<const double> term_values, double bound, double& out);
/// A candidate's M values from its terms × M term values (combine_objectives when M > 1, else combine).
void combine_terms(const Problem& problem, int M, std::span<const double> term_values, std::span<double> out);

class RemoteEvaluator;  // optimizer/remote.hpp

/// What an optimizer evaluates through (Tracker): the candidates' costs or objectives. Two
/// implementations: BatchEvaluator (a run alone, on its own threads) and EvaluationBroker::Client
/// (optimizer/broker.hpp: many runs gathered into shared chunks). Either gives every candidate the
/// bits it gets alone. One thread uses an evaluator at a time.
class Evaluator {
 public:
  virtual ~Evaluator() = default;
  /// costs[i] = cost of the candidate xs[i·d .. i·d + d) (row-major, d = problem.dimension()).
  /// An exception thrown by an evaluation is rethrown here after the batch (the first failed
  /// candidate's); StopRun (optimizer/tracker.hpp) when the run was cancelled meanwhile.
  virtual void evaluate(const Problem& problem, std::span<const double> xs, std::span<double> costs) = 0;
  /// fs[i·M + j] = objective j of candidate i (M = problem.objectives()); otherwise as evaluate().
  virtual void evaluate_objectives(const Problem& problem, std::span<const double> xs, std::span<double> fs) = 0;
  /// As evaluate(), with early stop (Problem::evaluate_term_batch_bounded): candidate i may stop once
  /// its cost is proven above bounds[i]; its cost is then stopped_cost(bounds[i]) and stopped[i] = 1
  /// (else 0). bounds[i] = +∞: it never stops. The other candidates' costs are evaluate()'s, bit for bit.
  virtual void evaluate_bounded(const Problem& problem, std::span<const double> xs, std::span<const double> bounds,
                                std::span<double> costs, std::span<char> stopped) = 0;
};

/// Evaluates batches of candidates in parallel with OpenMP over (chunk of candidates × term) items.
/// The candidates are cut into chunks of batch_width() (the last may be part-full), which the threads
/// take as they come free; every item writes its own slots and the terms are combined in order
/// afterwards, so the costs are bit-identical for any thread count.
/// With a RemoteEvaluator (other processes, optimizer/remote.hpp), one more thread a remote slot
/// takes items as they come free too and sends each to its slot: a slower process takes fewer. A
/// batch goes there only when every problem in it is published; the bits do not change.
class BatchEvaluator final : public Evaluator {
 public:
  /// threads = 0: all cores.
  explicit BatchEvaluator(int threads = 0, RemoteEvaluator* remote = nullptr);
  ~BatchEvaluator() override;
  BatchEvaluator(const BatchEvaluator&) = delete;
  BatchEvaluator& operator=(const BatchEvaluator&) = delete;

  int threads() const { return threads_; }
  RemoteEvaluator* remote() const { return remote_; }

  void evaluate(const Problem& problem, std::span<const double> xs, std::span<double> costs) override;
  void evaluate_objectives(const Problem& problem, std::span<const double> xs, std::span<double> fs) override;
  void evaluate_bounded(const Problem& problem, std::span<const double> xs, std::span<const double> bounds,
                        std::span<double> costs, std::span<char> stopped) override;

  /// One problem's part of a gathered batch (EvaluationBroker): `out` is count × objectives
  /// (objectives = 1: the costs, as evaluate(); problem.objectives(): as evaluate_objectives()).
  struct Segment {
    const Problem* problem = nullptr;
    std::span<const double> xs;
    std::span<double> out;
    int objectives = 1;
    /// Early stop (objectives = 1 only): empty, or one bound a candidate (Evaluator::evaluate_bounded),
    /// and then `stopped`, one flag a candidate, written with `out`.
    std::span<const double> bounds;
    std::span<char> stopped;
    /// Set before a chunk of this segment starts: the chunk is skipped and `cancelled` set.
    const std::atomic<bool>* cancel = nullptr;
    bool cancelled = false;
    /// Empty, or one entry a candidate: the exception its evaluation threw (alone, so that it is
    /// the candidate's and not a neighbour's in the chunk), null for those that did not throw; of
    /// several terms that threw, the lowest's (`failed_terms`), whichever thread came first.
    std::vector<std::exception_ptr> failures;
    std::vector<int> failed_terms;
  };
  /// Evaluates every segment in one parallel region: each segment is cut into its own chunks (so a
  /// chunk holds one problem's candidates), and the threads take the chunks of all segments as they
  /// come free. A chunk that throws is evaluated again candidate by candidate to find which threw.
  void evaluate_segments(std::span<Segment> segments);

  /// Candidates evaluated by this evaluator so far.
  long long evaluations() const { return evaluations_; }

  /// What each thread has done: term evaluations (a candidate of a problem with S terms counts S;
  /// a backup of a remote slot's chunk counts if it finished first) and the wall seconds spent. Evaluations per second that differ between threads show a
  /// core slower than another; unequal seconds show load imbalance. Depends on timing (the schedule
  /// is dynamic), so it is not part of any result.
  struct ThreadWork {
    long long term_evaluations = 0;
    double seconds = 0;
  };
  const std::vector<ThreadWork>& thread_work() const { return thread_work_; }

 private:
  void run(const Problem& problem, std::span<const double> xs, std::span<double> out, int M,
           std::span<const double> bounds = {}, std::span<char> stopped = {});

  struct Item {  // a chunk of one segment under one term
    int segment, first, last, term;
  };
  struct InFlight {  // a remote slot's item in flight (-1: none), and since when (omp_get_wtime)
    std::atomic<long long> item{-1};
    std::atomic<double> since{0};
  };
  struct Batch {  // what the takers of one evaluate_segments share
    std::span<Segment> segments;
    std::atomic<long long>& next;  // the next item to take
    std::atomic<long long>& done;  // items finished (or skipped)
    std::size_t slot;              // scratch doubles a taker
    long long items;
    int slots;                     // remote slots taking part
    std::atomic<char>* claimed;    // per item: its values are written (by the first to finish it)
    std::atomic<char>* backed;     // per item: a local thread backs it up
    InFlight* inflight;            // per remote slot
  };
  void take_items(int taker, const Batch& batch);
  struct RemoteTakers;  // one thread a remote slot (problem.cpp)
  void start_remote_takers(int slots, const Batch& batch);
  void join_remote_takers();
  std::unique_ptr<RemoteTakers> takers_;
  std::unique_ptr<std::atomic<char>[]> claimed_, backed_;
  std::size_t flags_capacity_ = 0;
  std::unique_ptr<InFlight[]> inflight_;
  int inflight_capacity_ = 0;
  std::vector<double> item_seconds_;  // each local thread's recent seconds an item
  int threads_;
  RemoteEvaluator* remote_;
  long long evaluations_ = 0;
  std::vector<ThreadWork> thread_work_;  // threads_ entries, each written by its own thread only
  std::vector<double> term_values_;      // every segment's candidates × terms × M, segment after segment
  std::vector<std::size_t> offsets_;     // where each segment's term values start
  std::vector<Item> items_;
  std::vector<double> scratch_;          // per-thread results of one chunk ((threads + slots) × width × M)
  std::vector<Segment> one_;             // evaluate()'s single segment
  // All keep their capacity: after the first batch, evaluate() allocates nothing.
};

}  // namespace cdpr::opt
