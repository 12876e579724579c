#pragma once
// The job document (shared/spec/job-document.md): parsed and validated in one place for the CLI and
// the HTTP service. Every field is optional and defaults to the paper's setup (scenario one).
#include <nlohmann/json.hpp>
#include <string_view>
#include <vector>

#include "job/json_reader.hpp"
#include "rollout/rollout.hpp"

namespace cdpr {

/// Largest number of control steps K one rollout may have.
inline constexpr long long kMaxSteps = 10'000'000;

struct CostOptions {
  Metric metric = Metric::itae;
  Aggregate aggregate = Aggregate::mean;
};

struct JobDocument {
  RolloutModel model;             // plant, trajectory, initial state, simulation
  ControllerModel controller;     // bound to the model (nominal mass, gravity, Ts)
  std::vector<Scenario> scenarios = {Scenario{}};
  CostOptions cost;
  nlohmann::json source;          // the document as submitted
};

/// Parses and validates a job document. Throws JobError naming the JSON path of the first problem.
JobDocument parse_job_text(std::string_view text);
JobDocument parse_job_document(const nlohmann::json& document);

}  // namespace cdpr
