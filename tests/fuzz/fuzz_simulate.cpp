// `simulate` on any document the parser accepts, bounded to 4 000 steps in all so that a run stays
// fast: a rollout never crashes, never trips a sanitizer, and reports finite or null metrics; the
// workspace check before it refuses only at "trajectory".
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
  nlohmann::json out;
  try {
    out = cdpr::simulate_json(job);
  } catch (const cdpr::JobError& e) {
    // The one refusal simulate may add to the parser's: a trajectory out of the workspace. The
    // rollout is still fuzzed, as "warn" runs it; any other JobError escapes and is a finding.
    if (e.path() != "trajectory") throw;
    job.checks.workspace = cdpr::WorkspaceCheck::warn;
    out = cdpr::simulate_json(job);
    if (out["checks"]["workspace"]["status"] != "failed") std::abort();
  }
  if (out["scenarios"].size() != job.scenarios.size()) std::abort();
  (void)out.dump();  // serialisable: no invalid UTF-8, NaN written as null
  return 0;
}
