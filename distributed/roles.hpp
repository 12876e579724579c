#pragma once
// The two roles of a rank (distributed/, internal): rank 0's view of the workers (rank0.cpp) and a
// worker's loop (worker.cpp). mpi_ranks.cpp's Session starts one or the other.
#include <memory>

#include "distributed/mpi_ranks.hpp"

namespace cdpr::mpi {

/// The other ranks as a RemoteEvaluator, with its end.
class Rank0 : public opt::RemoteEvaluator {
 public:
  /// Tells every rank to stop and waits (at most the timeout) for each to say it has: one that does
  /// not is lost (MPI_Finalize would wait for it). Then the communication thread ends.
  virtual void stop() = 0;
  /// Whether a rank was lost (it may never reach MPI_Finalize).
  virtual bool lost_any() const = 0;
};

/// Rank 0 of `size` ranks: waits for every worker's hello, then starts its communication thread.
std::unique_ptr<Rank0> connect_workers(int size, const RanksOptions& options);

/// A worker rank: answers rank 0's requests until it says stop; returns the exit code.
int serve_rank(int rank, const ProblemFactory& factory);

}  // namespace cdpr::mpi
