// What an operator reads (routes.cpp): liveness, Prometheus metrics, the OpenAPI document.
#include "server/service.hpp"

#include "server/http_support.hpp"

namespace cdpr::server {

using nlohmann::json;

void Service::healthz(const Req&, Res& res, const Body&) {
  send_json(res, 200, {{"status", "ok"}});
}

void Service::metrics(const Req&, Res& res, const Body&) {
  const ConnectionCounts connections = http_->connection_counts();
  const ServiceCounters counters{store_.count_by_status(), runner_.evaluations_total(), runner_.rollouts_total(),
                                 runner_.running_rates(), requests_.snapshot(), broker_.counts(), broker_.live(),
                                 broker_.remote() ? broker_.remote()->rank_work() : std::vector<opt::RankWork>{},
                                 connections.open, connections.evicted, connections.timed_out};
  res.set_content(prometheus_text(counters), "text/plain; version=0.0.4");
}

void Service::openapi(const Req&, Res& res, const Body&) {
  res.set_content(openapi_document(), "application/json");
}

}  // namespace cdpr::server
