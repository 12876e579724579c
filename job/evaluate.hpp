#pragma once
// `cdpr-tune evaluate` (issue 27): the cost of given candidates for any problem a document
// describes — what does this gain set cost, what is this bbob function's value here — through the
// same problem and batch evaluation an optimizer uses, so a point's cost is the one a run gives it.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "job/job_document.hpp"

namespace cdpr {

/// A problem's parameter: its name (optimizer.parameters' for the tuning problem, x1..xd for a
/// function) and its box.
struct ParameterInfo {
  std::string name;
  double lower = 0, upper = 0;
};
/// The parameters of the document's problem, in the optimizer's order.
std::vector<ParameterInfo> problem_parameters(const JobDocument& job);

/// The candidates' costs: {"problem", "parameters" (their names: optimizer.parameters for the tuning
/// problem, x1..xd for a function), "points": [{"x", "cost", "in_bounds"} …]} with, for a bbob
/// function, its "f_opt" and each point's "precision" f − f_opt, and for a multi-objective document
/// each point's "objectives" instead of "cost". Each point has the problem's dimension of finite values,
/// else a JobError at fields[i], the caller's name for the point (e.g. "--point[0]", "points.csv:7").
nlohmann::json evaluate_points(const JobDocument& job, const std::vector<std::vector<double>>& points,
                               const std::vector<std::string>& fields);

/// Points from CSV text: one point a line, values separated by commas; blank lines, lines starting
/// with '#' and a first line that is not numbers (a header) are skipped. A bad value is a JobError
/// at `file`:LINE; `fields` (if not null) receives "file:LINE" for each point.
std::vector<std::vector<double>> read_points_csv(const std::string& text, const std::string& file,
                                                 std::vector<std::string>* fields = nullptr);

}  // namespace cdpr
