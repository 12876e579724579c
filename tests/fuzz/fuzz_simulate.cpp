// `simulate` on any document the parser accepts, bounded to 4 000 steps in all so that a run stays
// fast: a rollout never crashes, never trips a sanitizer, and reports finite or null metrics.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "job/job_document.hpp"
#include "job/report.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cdpr::JobDocument job;
  try {
    job = cdpr::parse_job_text(std::string_view(reinterpret_cast<const char*>(data), size));
  } catch (const cdpr::JobError&) {
    return 0;
  }
  if (job.problem.function) return 0;
  const long long steps = static_cast<long long>(job.model.simulation.steps()) * job.model.simulation.substeps *
                          static_cast<long long>(job.scenarios.size());
  if (steps > 4000) return 0;
  const nlohmann::json out = cdpr::simulate_json(job);
  if (out["scenarios"].size() != job.scenarios.size()) std::abort();
  (void)out.dump();  // serialisable: no invalid UTF-8, NaN written as null
  return 0;
}
