#pragma once
// A job request as the service accepts, stores and runs it, without HTTP: the service-level fields
// ("kind", "algorithms", "seeds") around a job document, the checks it passes before it is accepted
// (the document, then its cost against the caps), and the job resource's JSON.
#include <nlohmann/json.hpp>
#include <string>

#include "job/benchmark.hpp"
#include "job/compare.hpp"
#include "job/job_document.hpp"
#include "job/work.hpp"
#include "server/job_store.hpp"

namespace cdpr::server {

/// Service-level fields of a job request, removed before the rest is read as a job document.
struct Request {
  std::string kind = "optimize";
  /// A name and a free-text description the submitter gives the job (issue 28), shown with it.
  std::string name, description;
  CompareOptions compare;
  BenchmarkOptions benchmark;  // kind "benchmark": the runs of `cdpr-tune benchmark`
  nlohmann::json document;
};

/// Reads the service-level fields; JobError naming the field. Stored requests are re-read by it too.
Request read_request(const nlohmann::json& body);

/// The request's job document, parsed, and what running it costs checked against `caps`.
JobDocument parse_checked(const Request& request, const WorkCaps& caps);

/// GET /v1/jobs/{id}: id, kind, name, description, status, times, progress, document, result or error, note.
nlohmann::json resource(const JobRecord& r);

nlohmann::json progress_json(int iteration, int iterations, long long evaluations, long long budget, double best,
                             double elapsed);

}  // namespace cdpr::server
