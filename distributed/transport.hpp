#pragma once
// What rank 0 and the workers share besides the messages (distributed/, internal): polling with
// back-off, the communication thread's set-up, sends in flight, receiving what has come, and what
// makes two processes' problems the same.
#include <mpi.h>

#include <chrono>
#include <deque>
#include <string>
#include <vector>

#include "optimizer/problem.hpp"

namespace cdpr::mpi::transport {

using Clock = std::chrono::steady_clock;

constexpr std::chrono::microseconds kTightPoll{20};
constexpr std::chrono::microseconds kSpinAfterResult{5000};

/// What two processes must agree on to call a problem the same: dimension, terms, batch width,
/// objectives and bounds.
std::vector<double> fingerprint(const opt::Problem& p);

std::string host_name();

/// Polling between MPI calls: after a message, every 20 µs for half a millisecond (the answer to it
/// usually comes within that), then at intervals doubling to `longest` (a sleeping thread leaves its
/// core to the evaluating ones).
class Backoff {
 public:
  explicit Backoff(std::chrono::microseconds longest) : longest_(longest) {}
  void reset() { tight_ = 25, next_ = kTightPoll; }
  std::chrono::microseconds next() {
    if (tight_ > 0) return --tight_, kTightPoll;
    const auto d = next_;
    next_ = std::min(longest_, next_ * 2);
    return d;
  }

 private:
  std::chrono::microseconds longest_, next_{kTightPoll};
  int tight_ = 25;
};

/// A communication thread's sleeps end within microseconds of their time (Linux lets a normal
/// thread's timers slip by 50 µs, a round trip's worth).
void prompt_wakeups();
/// prompt_wakeups(), and the calling thread takes no signal (they are for the threads that wait
/// for them).
void communication_thread();

/// The sends in flight of one process's communication thread (their buffers live until done).
class Sends {
 public:
  void start(int rank, int tag, std::vector<char> bytes) {
    auto& s = sends_.emplace_back(Send{MPI_REQUEST_NULL, rank, std::move(bytes)});
    MPI_Isend(s.bytes.data(), static_cast<int>(s.bytes.size()), MPI_BYTE, rank, tag, MPI_COMM_WORLD, &s.request);
  }
  /// Completes what it can; whether any send to a rank `waited_for` accepts is still in flight.
  template <class Pred>
  bool progress(Pred waited_for) {
    bool open = false;
    for (auto it = sends_.begin(); it != sends_.end();) {
      int done = 0;
      MPI_Test(&it->request, &done, MPI_STATUS_IGNORE);
      if (done) {
        it = sends_.erase(it);
      } else {
        open = open || waited_for(it->rank);
        ++it;
      }
    }
    return open;
  }

 private:
  struct Send {
    MPI_Request request;
    int rank;
    std::vector<char> bytes;
  };
  std::deque<Send> sends_;
};

/// Receives every message waiting; `handle(source, tag, bytes)`. Returns whether there was one.
template <class Handle>
bool receive_all(std::vector<char>& buffer, Handle handle) {
  bool any = false;
  while (true) {
    int flag = 0;
    MPI_Status status;
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status);
    if (!flag) return any;
    int n = 0;
    MPI_Get_count(&status, MPI_BYTE, &n);
    buffer.resize(static_cast<std::size_t>(n));
    MPI_Recv(buffer.data(), n, MPI_BYTE, status.MPI_SOURCE, status.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    handle(status.MPI_SOURCE, status.MPI_TAG, buffer);
    any = true;
  }
}

}  // namespace cdpr::mpi::transport
