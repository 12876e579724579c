// POST /v1/simulate (routes.cpp): a document's gains simulated synchronously, its work held to
// --max-simulate-steps and --max-series-samples before it starts.
#include "server/service.hpp"

#include <malloc.h>

#include "job/report.hpp"
#include "job/work.hpp"
#include "server/http_support.hpp"

namespace cdpr::server {

using nlohmann::json;

void Service::simulate(const Req&, Res& res, const Body& text) {
  json body;
  bool series = false;
  JobDocument job;
  try {
    body = parse_json_strict(text);
    if (body.is_object() && body.contains("series")) {
      if (!body["series"].is_boolean()) fail("series", "true or false", body["series"]);
      series = body["series"].get<bool>();
      body.erase("series");
    }
    job = parse_job_document(body);
  } catch (const JobError& e) {
    return send_error(res, 400, e.path(), e.what());
  }
  const long long K = job.model.simulation.steps();
  // A platform's step (its rollout and its 6-D workspace check) counts kPlatformSimulateCost.
  const long long weight = job.platform ? kPlatformSimulateCost : 1;
  const long long steps = saturating_mul(saturating_mul(saturating_mul(K, job.model.simulation.substeps),
                                                        static_cast<long long>(job.scenarios.size())), weight);
  if (steps > options_.max_simulate_steps)
    return send_error(res, 400, "simulation", "expected at most " + std::to_string(options_.max_simulate_steps) +
                                                  " steps × substeps × scenarios for a synchronous simulation" +
                                                  (job.platform ? " (a platform's step counts " + std::to_string(weight) + ")" : std::string()) +
                                                  ", found " + std::to_string(steps) + " (submit a job instead)");
  if (series && K + 1 > options_.max_series_samples)
    return send_error(res, 400, "series", "expected at most " + std::to_string(options_.max_series_samples) +
                                              " samples in a time series (--max-series-samples), found " +
                                              std::to_string(K + 1) + " (shorten simulation.duration or simulate from the CLI)");
  std::string answer;
  try {
    answer = simulate_text(job, series);  // the workspace check first (job/workspace_check.hpp)
  } catch (const JobError& e) {
    return send_error(res, 400, e.path(), e.what());
  }
  res.status = 200;
  res.set_content(answer, "application/json");
  malloc_trim(0);  // give the series' pages back to the system: repeated calls must not ratchet RSS up
}

}  // namespace cdpr::server
