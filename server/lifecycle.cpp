#include "server/lifecycle.hpp"

#include <pthread.h>

#include <atomic>
#include <thread>

namespace cdpr::server {

sigset_t stop_signals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  return signals;
}

void prepare_for_signals() {
  const sigset_t signals = stop_signals();
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
}

void serve_until_signalled(Service& service) {
  const sigset_t signals = stop_signals();
  std::atomic<bool> served{false};
  std::thread waiter([&] {
    int signal = 0;
    sigwait(&signals, &signal);
    if (!served) service.stop();
  });
  service.run();  // returns once stop() has stopped the listener
  served = true;
  pthread_kill(waiter.native_handle(), SIGTERM);  // wakes the waiter if run() ended by itself
  waiter.join();
  service.stop();  // joins the workers (a no-op when the waiter already stopped them)
}

}  // namespace cdpr::server
