#include "server/metrics.hpp"

#include <sstream>

namespace cdpr::server {

std::string label_value(std::string_view text) {
  std::string out;
  for (char c : text) {
    if (c == '\\' || c == '"') out += '\\', out += c;
    else if (c == '\n') out += "\\n";
    else out += c;
  }
  return out;
}


void RequestCounter::count(const std::string& method, const std::string& route, int code) {
  std::lock_guard lock(mutex_);
  ++counts_[{method, route, code}];
}

std::map<std::tuple<std::string, std::string, int>, long long> RequestCounter::snapshot() {
  std::lock_guard lock(mutex_);
  return counts_;
}

std::string prometheus_text(const ServiceCounters& c) {
  std::ostringstream m;
  m << "# HELP cdpr_jobs Jobs in the store by status.\n# TYPE cdpr_jobs gauge\n";
  for (const auto& [status, n] : c.jobs) m << "cdpr_jobs{status=\"" << to_string(status) << "\"} " << n << "\n";
  m << "# HELP cdpr_evaluations_total Candidate evaluations run by this process.\n# TYPE cdpr_evaluations_total counter\n"
    << "cdpr_evaluations_total " << c.evaluations_total << "\n"
    << "# HELP cdpr_rollouts_total Closed-loop rollouts run by this process.\n# TYPE cdpr_rollouts_total counter\n"
    << "cdpr_rollouts_total " << c.rollouts_total << "\n"
    << "# HELP cdpr_running_job_rollouts_per_second Rollouts per second of each running job (last iteration).\n"
    << "# TYPE cdpr_running_job_rollouts_per_second gauge\n";
  for (const auto& [id, rate] : c.running_rates)
    m << "cdpr_running_job_rollouts_per_second{job=\"" << id << "\"} " << rate << "\n";
  m << "# HELP cdpr_lane_evaluations_total Rollouts (candidate x scenario) the evaluation broker ran.\n"
    << "# TYPE cdpr_lane_evaluations_total counter\ncdpr_lane_evaluations_total " << c.lanes.evaluations << "\n"
    << "# HELP cdpr_lane_chunks_total Kernel calls (chunks of up to batch_width candidates) the broker ran.\n"
    << "# TYPE cdpr_lane_chunks_total counter\ncdpr_lane_chunks_total " << c.lanes.chunks << "\n"
    << "# HELP cdpr_lanes_total Lanes those kernel calls offered (occupancy = evaluations / lanes).\n"
    << "# TYPE cdpr_lanes_total counter\ncdpr_lanes_total " << c.lanes.lanes << "\n"
    << "# HELP cdpr_lane_occupancy Evaluations over lanes offered since the start (1 before any).\n"
    << "# TYPE cdpr_lane_occupancy gauge\ncdpr_lane_occupancy " << c.lanes.occupancy() << "\n"
    << "# HELP cdpr_broker_live_runs Optimizer runs evaluating through the broker now.\n"
    << "# TYPE cdpr_broker_live_runs gauge\ncdpr_broker_live_runs " << c.live_runs << "\n";
  if (!c.ranks.empty()) {
    m << "# HELP cdpr_rank_alive Whether each other MPI rank still answers (0: lost, see GET /v1/ranks).\n"
      << "# TYPE cdpr_rank_alive gauge\n";
    for (const auto& r : c.ranks) m << "cdpr_rank_alive{rank=\"" << r.rank << "\"} " << (r.alive ? 1 : 0) << "\n";
    m << "# HELP cdpr_rank_term_evaluations_total Rollouts each other MPI rank ran.\n"
      << "# TYPE cdpr_rank_term_evaluations_total counter\n";
    for (const auto& r : c.ranks) m << "cdpr_rank_term_evaluations_total{rank=\"" << r.rank << "\"} " << r.term_evaluations << "\n";
  }
  m << "# HELP cdpr_http_connections Open HTTP connections.\n# TYPE cdpr_http_connections gauge\n"
    << "cdpr_http_connections " << c.connections_open << "\n"
    << "# HELP cdpr_http_connections_evicted_total Connections closed while waiting for a request, to admit a newer one"
       " (--max-connections).\n# TYPE cdpr_http_connections_evicted_total counter\n"
    << "cdpr_http_connections_evicted_total " << c.connections_evicted << "\n"
    << "# HELP cdpr_http_request_timeouts_total Requests whose headers and body did not arrive within --request-timeout.\n"
    << "# TYPE cdpr_http_request_timeouts_total counter\ncdpr_http_request_timeouts_total " << c.requests_timed_out << "\n";
  m << "# HELP cdpr_http_requests_total HTTP requests by method, route and status code.\n"
    << "# TYPE cdpr_http_requests_total counter\n";
  for (const auto& [key, n] : c.requests) {
    const auto& [method, route, code] = key;
    m << "cdpr_http_requests_total{method=\"" << label_value(method) << "\",route=\"" << label_value(route) << "\",code=\"" << code << "\"} " << n
      << "\n";
  }
  return m.str();
}

}  // namespace cdpr::server
