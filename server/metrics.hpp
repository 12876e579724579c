#pragma once
// GET /metrics: the Prometheus text exposition (version 0.0.4), without HTTP. Jobs by status,
// evaluations and rollouts run, each running job's rate, the evaluation broker's lanes, and the
// requests answered.
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include "optimizer/broker.hpp"
#include "optimizer/remote.hpp"
#include "server/job_store.hpp"

namespace cdpr::server {

/// A Prometheus label value: backslash, double quote and newline escaped (the text format's rule).
/// Values come from the route table and the store, never from a request; this is the second line.
std::string label_value(std::string_view text);

/// Requests answered, by method, route template and status code; thread-safe.
class RequestCounter {
 public:
  void count(const std::string& method, const std::string& route, int code);
  std::map<std::tuple<std::string, std::string, int>, long long> snapshot();

 private:
  std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, long long> counts_;
};

struct ServiceCounters {
  std::map<JobStatus, long long> jobs;
  long long evaluations_total = 0, rollouts_total = 0;
  std::vector<std::pair<std::string, double>> running_rates;  // job id, rollouts per second
  std::map<std::tuple<std::string, std::string, int>, long long> requests;
  opt::LaneCounts lanes;  // the evaluation broker's
  int live_runs = 0;      // optimizer runs evaluating through it now
  std::vector<opt::RankWork> ranks;  // the other MPI ranks (none in a plain process)
  long long connections_open = 0, connections_evicted = 0, requests_timed_out = 0;  // (HttpServer's)
};

std::string prometheus_text(const ServiceCounters& counters);

}  // namespace cdpr::server
