#include "distributed/transport.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <csignal>
#include <cstdint>

namespace cdpr::mpi::transport {

std::vector<double> fingerprint(const opt::Problem& p) {
  std::vector<double> f = {double(p.dimension()), double(p.terms()), double(p.batch_width()), double(p.objectives())};
  for (double b : p.lower_bounds()) f.push_back(b);
  for (double b : p.upper_bounds()) f.push_back(b);
  return f;
}

std::string host_name() {
  char name[256] = {};
  gethostname(name, sizeof(name) - 1);
  return name;
}

void prompt_wakeups() {
  prctl(PR_SET_TIMERSLACK, 1000UL, 0UL, 0UL, 0UL);  // 1 µs
  // Linux ≥ 6.12 (EEVDF): a thread that asks for a short slice preempts a running one when it
  // wakes; with the default 3 ms slice it may wait for the evaluator's slice to end, on a core
  // mpirun bound both to. Older kernels refuse or ignore it; either is fine.
  struct {
    std::uint32_t size, policy;
    std::uint64_t flags;
    std::int32_t nice;
    std::uint32_t priority;
    std::uint64_t runtime, deadline, period;
  } attr{};
  attr.size = sizeof attr;
  attr.policy = SCHED_OTHER;
  attr.nice = getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
  attr.runtime = 100000;  // ns: the shortest slice Linux accepts
  syscall(SYS_sched_setattr, 0, &attr, 0U);
}

void communication_thread() {
  prompt_wakeups();
  sigset_t all;
  sigfillset(&all);
  pthread_sigmask(SIG_BLOCK, &all, nullptr);
}

}  // namespace cdpr::mpi::transport
