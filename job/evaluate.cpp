#include "job/evaluate.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "job/compare.hpp"
#include "job/tuning_problem.hpp"

namespace cdpr {

namespace {

using nlohmann::json;

// A whole cell as a finite number, or nothing.
std::optional<double> number_of(const std::string& cell) {
  std::size_t a = cell.find_first_not_of(" \t\r"), b = cell.find_last_not_of(" \t\r");
  if (a == std::string::npos) return std::nullopt;
  const std::string t = cell.substr(a, b - a + 1);
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

}  // namespace

std::vector<std::vector<double>> read_points_csv(const std::string& text, const std::string& file,
                                                 std::vector<std::string>* fields) {
  std::vector<std::vector<double>> points;
  std::istringstream in(text);
  int number = 0;
  bool first = true;
  for (std::string line; std::getline(in, line);) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[line.find_first_not_of(" \t\r")] == '#') continue;
    std::vector<double> x;
    std::istringstream cells(line);
    bool numbers = true;
    std::string bad;
    for (std::string cell; std::getline(cells, cell, ',');) {
      if (const auto v = number_of(cell)) x.push_back(*v);
      else numbers = false, bad = bad.empty() ? cell : bad;
    }
    const bool header = first && x.empty();  // a header has no number at all: "1.0,2.x" is a bad point
    first = false;
    if (header) continue;
    const std::string at = std::string(file).append(":").append(std::to_string(number));
    if (!numbers) throw JobError(at, "expected finite numbers separated by commas, found \"" + bad + "\"");
    points.push_back(std::move(x));
    if (fields) fields->push_back(at);
  }
  return points;
}

std::vector<ParameterInfo> problem_parameters(const JobDocument& job) {
  std::vector<ParameterInfo> out;
  if (job.problem.function) {
    const std::unique_ptr<opt::Problem> problem = make_problem(job);
    const auto lower = problem->lower_bounds(), upper = problem->upper_bounds();
    for (int j = 0; j < problem->dimension(); ++j)
      out.push_back({std::string("x").append(std::to_string(j + 1)), lower[static_cast<std::size_t>(j)], upper[static_cast<std::size_t>(j)]});
  } else {
    for (const TunedParameter& p : job.optimizer.parameters) out.push_back({p.name, p.lower, p.upper});
  }
  return out;
}

json evaluate_points(const JobDocument& job, const std::vector<std::vector<double>>& points,
                     const std::vector<std::string>& fields) {
  const std::unique_ptr<opt::Problem> problem = make_problem(job);
  const int d = problem->dimension(), M = problem->objectives();
  json names = json::array();
  for (const ParameterInfo& p : problem_parameters(job)) names.push_back(p.name);
  std::vector<double> xs;
  xs.reserve(points.size() * static_cast<std::size_t>(d));
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::string& at = fields.at(i);
    if (static_cast<int>(points[i].size()) != d) {
      std::string expected = "expected ";  // (appended: GCC 12 misreads "…" + std::to_string as an overflow)
      expected.append(std::to_string(d)).append(" values (").append(names.dump()).append(" in that order), found ");
      throw JobError(at, expected.append(std::to_string(points[i].size())));
    }
    for (double v : points[i]) {
      if (!std::isfinite(v)) throw JobError(at, "expected finite values");
      xs.push_back(v);
    }
  }
  std::vector<double> values(points.size() * static_cast<std::size_t>(M));
  opt::BatchEvaluator evaluator(job.optimizer.threads);
  if (M > 1) evaluator.evaluate_objectives(*problem, xs, values);
  else evaluator.evaluate(*problem, xs, values);
  std::optional<double> fopt;
  if (const auto& b = job.problem.bbob) fopt = opt::BbobFunction(b->function, b->instance, d).optimum_value();
  const auto lb = problem->lower_bounds(), ub = problem->upper_bounds();
  json out_points = json::array();
  for (std::size_t i = 0; i < points.size(); ++i) {
    bool inside = true;
    for (int j = 0; j < d; ++j) inside = inside && points[i][j] >= lb[j] && points[i][j] <= ub[j];
    json p = {{"x", points[i]}, {"in_bounds", inside}};
    if (M > 1) {
      json objectives = json::object();
      for (int j = 0; j < M; ++j) objectives[to_string(job.optimizer.objectives[j])] = values[i * M + j];
      p["objectives"] = objectives;
    } else {
      p["cost"] = values[i];
      if (fopt) p["precision"] = values[i] - *fopt;
    }
    out_points.push_back(p);
  }
  json out = {{"problem", describe_problem(job)}, {"parameters", names}, {"points", out_points}};
  if (fopt) out["f_opt"] = *fopt;
  return out;
}

}  // namespace cdpr
