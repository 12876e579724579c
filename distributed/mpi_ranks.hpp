#pragma once
// Batches across MPI ranks (issue 16). Under `mpirun -np K cdpr-tune …` rank 0 runs the command as
// a plain process would; ranks 1 … K−1 only evaluate (distributed/worker.cpp). Rank 0's MpiRanks
// (distributed/rank0.cpp; the messages: distributed/wire.hpp) is a RemoteEvaluator
// (optimizer/remote.hpp): BatchEvaluator and EvaluationBroker hand it chunks as its slots come free,
// so a slower rank takes fewer, and the costs are the bits a plain process computes (a candidate's
// cost depends on nothing but the candidate; every ISA clone of the kernel gives the same bits).
//
// One thread a process makes every MPI call after MPI_Init (MPI_THREAD_SERIALIZED suffices): rank
// 0's communication thread, a worker's main thread. Neither blocks inside MPI (Open MPI's blocking
// calls spin on a core the ranks' evaluating threads need): they poll, and sleep between polls.
//
// Fault model. Open MPI 4.1 (Debian 12) has no fault tolerance: when a rank dies, mpirun ends every
// rank, rank 0 with it, and a service's running job resumes from its checkpoint when the service is
// started again (server/job_runner.cpp). A rank that stops answering without dying (stopped, swapped
// out, cut off) is found by heartbeats: rank 0 pings a rank that holds requests and has been silent
// for `heartbeat`; silent for `timeout`, the rank is lost and gets no more work; the other ranks go
// on. What becomes of the requests it held depends on who sent them: `optimize`'s BatchEvaluator
// computes them again on rank 0's threads (the same bits, nothing fails); through the service's
// EvaluationBroker they fail (RankFailure), so the job that sent them fails naming the rank.
#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "optimizer/remote.hpp"

namespace cdpr::mpi {

/// Whether this process was started by mpirun (Open MPI's or a PMI launcher's environment).
bool launched();

/// Builds the problem a published description describes (on a worker rank).
using ProblemFactory = std::function<std::unique_ptr<opt::Problem>(const std::string& description)>;

struct RanksOptions {
  /// A rank holding requests that has been silent this long is pinged.
  std::chrono::milliseconds heartbeat{1000};
  /// Silent this long (no answer, no pong), it is lost. `--rank-timeout` of the CLI.
  std::chrono::milliseconds timeout{10000};
  /// Requests a rank holds beyond its threads: it starts the next chunk without waiting for the
  /// round trip (near a batch's end they take nothing, RemoteEvaluator::prefetch).
  int prefetch = 1;
};

/// MPI_Init_thread on construction, MPI_Finalize on destruction. On rank 0, ranks() is the other
/// ranks' evaluator (null with one rank); on any other rank, serve() evaluates until rank 0 stops.
class Session {
 public:
  Session(int& argc, char**& argv, const RanksOptions& options = {});
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  /// Rank 0: the other ranks (null when there are none).
  opt::RemoteEvaluator* ranks();
  /// Ranks other than 0: answer rank 0's requests until it says stop; returns the exit code.
  int serve(const ProblemFactory& factory);
  /// Stops the other ranks and finalizes; returns `code`. With a rank lost (which may never reach
  /// MPI_Finalize), exits the process at once instead, with `code` (3 when it is 0).
  int end(int code);

 private:
  int rank_ = 0, size_ = 1;
  std::unique_ptr<opt::RemoteEvaluator> ranks_;
  bool ended_ = false;
};

}  // namespace cdpr::mpi
