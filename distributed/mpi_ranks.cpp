// A process's MPI session (distributed/mpi_ranks.hpp): MPI's start and end, and the role the rank
// takes — rank 0's view of the workers (rank0.cpp) or a worker's loop (worker.cpp); the messages
// between them are wire.hpp's, the polling and sends transport.hpp's.
#include "distributed/mpi_ranks.hpp"

#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "distributed/roles.hpp"

namespace cdpr::mpi {

bool launched() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}

Session::Session(int& argc, char**& argv, const RanksOptions& options) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_SERIALIZED, &provided);
  if (provided < MPI_THREAD_SERIALIZED) {
    MPI_Finalize();
    throw std::runtime_error("MPI: this MPI library does not allow calls from a thread other than the main one");
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  if (rank_ == 0 && size_ > 1) ranks_ = connect_workers(size_, options);
}

int Session::end(int code) {
  if (ended_) return code;
  ended_ = true;
  auto* ranks = static_cast<Rank0*>(ranks_.get());
  if (ranks) ranks->stop();  // the workers stop (or are lost), then the communication thread
  const bool lost = ranks && ranks->lost_any();
  ranks_.reset();
  // MPI_Finalize waits for every rank, and a lost one may never come: exit without it, and mpirun
  // ends the others (they exit 5 s after its SIGTERM). (MPI_Abort would do the same, but Open MPI
  // 4.1's mpirun was seen to hang in its abort report.)
  if (lost) {
    std::fflush(nullptr);
    std::_Exit(code == 0 ? 3 : code);
  }
  MPI_Finalize();
  return code;
}

Session::~Session() { end(1); }

opt::RemoteEvaluator* Session::ranks() { return ranks_.get(); }

int Session::serve(const ProblemFactory& factory) { return serve_rank(rank_, factory); }

}  // namespace cdpr::mpi
