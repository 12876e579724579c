#pragma once
// JSON and CSV renderings of results, shared by the CLI and the HTTP service.
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "job/job_document.hpp"

namespace cdpr {

/// model.md §6 metrics as JSON; min/max_tension are null under ideal actuation.
nlohmann::json metrics_json(const Metrics& m);

/// A platform's (model.md §9): metrics_json of the position, with itae/iae/rmse/mae_orientation.
nlohmann::json metrics_json(const PlatformMetrics& m);

/// `cdpr-tune simulate`'s output: {"scenarios": [{"name", "metrics"}]} for the document's own gains;
/// the first scenario's series into `first_series`, or, for a platform, `first_platform_series`.
nlohmann::json simulate_json(const JobDocument& job, std::vector<Sample>* first_series = nullptr,
                             std::vector<PlatformSample>* first_platform_series = nullptr);

/// POST /v1/simulate's answer: simulate_json's text, with "series" (columns error, position,
/// reference, t, tensions; one entry per sample of the first scenario; a platform adds orientation,
/// reference_orientation as [w, x, y, z] and theta) when asked. The series is
/// written straight into the text, not built as a JSON tree (≈ 10× its size in nodes): the same
/// bytes as the tree's dump.
std::string simulate_text(const JobDocument& job, bool series);

/// The time series as CSV: t, x, y, z, xd, yd, zd, ex, ey, ez, error, T1..TN, infeasible.
void write_series_csv(std::ostream& out, const std::vector<Sample>& series, int cables);
/// A platform's (§9): t, x, y, z, qw, qx, qy, qz (true), xd, yd, zd, qdw, qdx, qdy, qdz (reference),
/// ex, ey, ez, error, theta [rad], T1..TN (applied over [t_k, t_{k+1})), infeasible.
void write_series_csv(std::ostream& out, const std::vector<PlatformSample>& series, int cables);

}  // namespace cdpr
