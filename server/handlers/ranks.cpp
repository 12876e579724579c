// GET /v1/ranks (routes.cpp): the processes that evaluate (this one and, under mpirun, the other
// ranks), with what each has done since the service started and, for a lost one, why.
#include "server/service.hpp"

#include <unistd.h>

#include "job/optimize.hpp"
#include "server/http_support.hpp"

namespace cdpr::server {

using nlohmann::json;

void Service::ranks(const Req&, Res& res, const Body&) {
  std::vector<opt::RankWork> ranks = per_rank_since(broker_.remote(), {}, broker_.threads(), broker_.thread_work());
  json list = per_rank_json(ranks);
  list[0]["pid"] = static_cast<long long>(getpid());
  send_json(res, 200, {{"ranks", list}});
}

}  // namespace cdpr::server
