#pragma once
// The messages between rank 0 and the workers (distributed/, internal): one MPI tag each, a flat byte
// string each (the ranks run one binary, so no byte order or padding question arises). Each message's
// encode and decode sit side by side in wire.cpp, so the two cannot drift apart; rank0.cpp and
// worker.cpp only call them.
#include <span>
#include <string>
#include <vector>

namespace cdpr::mpi::wire {

enum Tag : int {
  tag_hello = 1,  // worker → 0: Hello
  tag_publish,    // 0 → worker: Publish
  tag_ready,      // worker → 0: Ready
  tag_retire,     // 0 → worker: Retire
  tag_evaluate,   // 0 → worker: Evaluate
  tag_result,     // worker → 0: Result
  tag_ping,       // 0 → worker: empty
  tag_pong,       // worker → 0: empty
  tag_stop,       // 0 → worker: empty
  tag_stopped,    // worker → 0: empty, its last message
};

using Bytes = std::vector<char>;

/// A worker's first message: its evaluating threads, pid and host.
struct Hello {
  int threads = 0;
  long long pid = 0;
  std::string host;
};
Bytes encode(const Hello& m);
Hello decode_hello(const Bytes& bytes);

/// A problem for every worker to build from its description (ProblemFactory).
struct Publish {
  long long problem = 0;
  std::string description;
};
Bytes encode(const Publish& m);
Publish decode_publish(const Bytes& bytes);

/// A worker's answer to Publish: "" and the problem's fingerprint when built, or why not.
struct Ready {
  long long problem = 0;
  std::string error;
  std::vector<double> fingerprint;
};
Bytes encode(const Ready& m);
Ready decode_ready(const Bytes& bytes);

/// A problem the workers may forget.
struct Retire {
  long long problem = 0;
};
Bytes encode(const Retire& m);
Retire decode_retire(const Bytes& bytes);

/// A chunk to evaluate: candidates xs (count × dimension) on terms [first_term, last_term).
struct Evaluate {
  long long request = 0, problem = 0;
  int first_term = 0, last_term = 1, objectives = 1;
  std::vector<double> xs;
  std::vector<double> bounds;  // early stop: empty, or one a candidate (RemoteEvaluator::Request)
};
/// (From the request's own span: rank 0 sends without a copy into an Evaluate.)
Bytes encode_evaluate(long long request, long long problem, int first_term, int last_term, int objectives,
                      std::span<const double> xs, std::span<const double> bounds = {});
Evaluate decode_evaluate(const Bytes& bytes);

/// A candidate whose evaluation threw, at its lowest failing term.
struct Failure {
  int candidate = 0, term = 0;
  std::string what;
};
/// A chunk's answer: the worker's own seconds, its term evaluations, the values and the failures.
struct Result {
  long long request = 0;
  double seconds = 0;
  long long term_evaluations = 0;
  std::vector<double> values;
  std::vector<Failure> failures;
  /// Set when the message is cut short past its head (request, seconds, evaluations): why. The head
  /// itself is always read (decode_result throws when it is not there).
  std::string malformed;
};
Bytes encode_result(long long request, double seconds, long long term_evaluations, std::span<const double> values,
                    std::span<const Failure> failures);
Result decode_result(const Bytes& bytes);

}  // namespace cdpr::mpi::wire
