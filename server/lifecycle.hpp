#pragma once
// A service process's life between start and stop (server/): SIGINT and SIGTERM stop the service
// in order — jobs checkpointed and re-queued, the store closed — instead of killing it.
#include <csignal>

#include "server/service.hpp"

namespace cdpr::server {

/// SIGINT and SIGTERM, the signals that stop a service.
sigset_t stop_signals();

/// Blocks stop_signals() in the calling thread, so that every thread started after it inherits the
/// mask and only serve_until_signalled's waiter takes them; and ignores SIGPIPE (a client that hangs
/// up mid-answer is an error on that connection's write, not the end of the service). Call it before
/// any thread exists (under mpirun: before MPI starts its threads).
void prepare_for_signals();

/// Runs `service` (bound) until it ends by itself or a stop signal comes, then stops it and returns.
/// The signal is taken by a sigwait thread, not a handler: it calls stop() (which no signal handler
/// may), and it is joined before this returns, so a signal during a job ends the process with exit 0.
void serve_until_signalled(Service& service);

}  // namespace cdpr::server
