#pragma once
// Every optimizer the project offers, behind one interface and one registry: DA (dragonfly.md), the
// NLopt and pagmo2 baselines, and uniform random sampling. All see the same Problem, evaluate through
// the same Tracker (optimizer/tracker.hpp) and obey the same budget. Names, validation and budgets
// come from here; the CLI (`cdpr-tune algorithms`), the OpenAPI enum, the job document and the
// scripts read the list from the registry.
//
// Adding an optimizer: its runner (its own .cpp, added to CMakeLists.txt) and its registry entry in
// algorithms.cpp.
#include <memory>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "optimizer/dragonfly.hpp"
#include "optimizer/problem.hpp"
#include "optimizer/run.hpp"

namespace cdpr::opt {

/// What a run needs besides the problem: the algorithm, the run's options that every algorithm
/// takes (its budget run.budget(): no algorithm evaluates more), and each algorithm's own.
struct AlgorithmOptions {
  std::string algorithm = "da";
  RunOptions run;                 // population, iterations, seed, stop
  DragonflyOwnOptions dragonfly;  // DA's variant
};

/// A saved run of an algorithm that checkpoints: everything it carries between iterations. An
/// algorithm that learns to checkpoint adds its state type here (and its JSON in job/checkpoint.cpp).
using AlgorithmState = std::variant<DragonflyState>;

/// One run of one algorithm on one problem (make_algorithm). Checkpointing is an optional
/// capability: checkpoints() says whether state() and restore() work.
class Algorithm {
 public:
  virtual ~Algorithm() = default;
  /// Runs (from the restored state, if any) until a stop condition. Throws std::invalid_argument for
  /// invalid options; lets an evaluation's exception through after the algorithm has stopped.
  virtual Summary run(Evaluator& evaluator, const RunControl& control) = 0;
  virtual bool checkpoints() const { return false; }
  /// The state after the last completed iteration; valid in RunControl::on_iteration.
  virtual AlgorithmState state() const;
  /// Continues from a saved state; std::invalid_argument when it does not fit (or cannot checkpoint).
  virtual void restore(const AlgorithmState& state);
};

/// The size of one run, for its own cost (OwnCost): the population, the problem's dimension and
/// objectives, and the evaluations it may use (its budget).
struct RunShape {
  long long population = 0, dimension = 0, evaluations = 0, objectives = 1;
};

/// What a run of an algorithm spends besides its evaluations, estimated before it starts so that a
/// service can refuse what it cannot afford (issue 29, D1): NSGA-II's sorting is O(M·P²) a
/// generation in time and O(P²) in memory, CMA-ES's eigen-decomposition O(d³). Times are
/// nanoseconds of one core of the project's machine, pessimistic fits of what
/// scripts/algorithm-costs.sh measures; values are 8 bytes each. Saturated at LLONG_MAX.
struct OwnCost {
  long long state_values = 0;   // what the run holds at once
  long long run_ns = 0;         // its own arithmetic over the whole budget
  long long generation_ns = 0;  // between two batches of evaluations: how long a cancel may wait
};

/// What optimizer.early_stop (StopOptions::early_stop) does with an algorithm: it supplies no bound
/// (the option is refused), or bounds under which its run is exactly the run without (the tests
/// compare them bit for bit), or bounds that change the run (documented where they are made).
enum class EarlyStopKind { none, exact, approximate };
const char* to_string(EarlyStopKind k);

struct AlgorithmInfo {
  const char* name;         // optimizer.algorithm, compare --algorithms
  const char* library;      // "cdpr-tune", "NLopt", "pagmo2"
  const char* description;  // one line for people
  bool checkpoints;         // resumes bit-identically from a checkpoint after a restart
  bool multi_objective;     // takes a problem with objectives() ≥ 2 (and only such)
  std::unique_ptr<Algorithm> (*make)(const Problem& problem, const AlgorithmOptions& options);
  OwnCost (*own_cost)(const RunShape& shape);  // its cost model (algorithms.cpp)
  /// Its own rules on the options beyond RunOptions::validate() (e.g. NSGA-II's population), the
  /// field named as in the job document's `optimizer`; nullptr: none. make_algorithm() and the job
  /// document both ask it, so each rule is written once.
  std::optional<OptionError> (*validate)(const AlgorithmOptions& options) = nullptr;
  EarlyStopKind early_stop = EarlyStopKind::none;  // what optimizer.early_stop does with it
};

/// The registry, in the order lists show it.
const std::vector<AlgorithmInfo>& algorithm_registry();
/// The entry named `name`, or nullptr.
const AlgorithmInfo* find_algorithm(std::string_view name);

/// The registry's names: "da", "random", NLopt's "crs2", "direct", "direct_l", "isres", "esch", "mlsl",
/// "sbplx", "bobyqa", pagmo2's "pso", "cmaes", "de", "sade", "abc", "gwo".
const std::vector<std::string>& algorithm_names();
/// The same names joined by ", " for messages.
std::string algorithm_list();
/// The names of the algorithms that take early stop, with its kind: "da (approximate), random (exact), …".
std::string early_stop_list();


/// Validates the options and the name (std::invalid_argument naming the field) and binds the
/// algorithm; a multi-objective problem goes only to a multi-objective algorithm and back.
std::unique_ptr<Algorithm> make_algorithm(const Problem& problem, const AlgorithmOptions& options);

/// make_algorithm(…)->run(…).
Summary run_algorithm(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& options,
                      const RunControl& control = {});

}  // namespace cdpr::opt
