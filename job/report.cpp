#include "job/report.hpp"

#include <cmath>
#include <iomanip>

#include "job/workspace_check.hpp"
#include "rollout/rollout.hpp"

namespace cdpr {

using nlohmann::json;

json metrics_json(const Metrics& m) {
  json j = {{"itae", m.itae},
            {"iae", m.iae},
            {"ise", m.ise},
            {"rmse", m.rmse},
            {"mae", m.mae},
            {"min_tension", m.min_tension ? json(*m.min_tension) : json(nullptr)},
            {"max_tension", m.max_tension ? json(*m.max_tension) : json(nullptr)},
            {"infeasible_fraction", m.infeasible_fraction},
            {"max_tension_rate", m.max_tension_rate},
            {"diverged", m.diverged}};
  if (m.diverged) j["diverged_at"] = m.diverged_at;
  return j;
}

json simulate_json(const JobDocument& job, std::vector<Sample>* first_series) {
  const json checks = run_checks(job);  // under "error" a trajectory out of the workspace throws here
  json scenarios = json::array();
  for (std::size_t i = 0; i < job.scenarios.size(); ++i) {
    // The closed loop optimize scores with; recording the series does not change a bit
    // (tests/rollout/closed_loop_test.cpp), so one rollout each suffices.
    const Metrics m =
        rollout(job.model, make_tables(job.model, job.scenarios[i]), job.controller, i == 0 ? first_series : nullptr);
    scenarios.push_back({{"name", job.scenarios[i].name}, {"metrics", metrics_json(m)}});
  }
  return {{"checks", checks}, {"scenarios", scenarios}};
}

std::string simulate_text(const JobDocument& job, bool series) {
  std::vector<Sample> samples;
  const json out = simulate_json(job, series ? &samples : nullptr);
  if (!series) return out.dump(-1, ' ', false, json::error_handler_t::replace);
  // The series is written straight into the answer's text, not built as a JSON tree (≈ 10× its
  // size in nodes). Same bytes as the tree's dump: keys in order, numbers as nlohmann writes them.
  std::string answer = out.dump(-1, ' ', false, json::error_handler_t::replace);
  answer.pop_back();  // the closing brace; "series" sorts after "checks" and "scenarios", the other keys
  const auto number = [&answer](double x) { answer += std::isfinite(x) ? json(x).dump() : "null"; };
  const auto column = [&](const char* key, auto&& write) {
    answer += std::string(answer.back() == '{' ? "\"" : ",\"") + key + "\":[";
    for (std::size_t k = 0; k < samples.size(); ++k) {
      if (k) answer += ',';
      write(samples[k]);
    }
    answer += ']';
  };
  const auto vec3 = [&](const Vec3& v) {
    answer += '[';
    for (int i = 0; i < 3; ++i) number(v(i)), answer += i < 2 ? "," : "]";
  };
  answer += ",\"series\":{";
  column("error", [&](const Sample& s) { number((s.reference - s.position).norm()); });
  column("position", [&](const Sample& s) { vec3(s.position); });
  column("reference", [&](const Sample& s) { vec3(s.reference); });
  column("t", [&](const Sample& s) { number(s.t); });
  column("tensions", [&](const Sample& s) {
    answer += '[';
    for (int i = 0; i < s.tensions.size(); ++i) answer += i ? "," : "", number(s.tensions(i));
    answer += ']';
  });
  answer += "}}";
  return answer;
}

void write_series_csv(std::ostream& out, const std::vector<Sample>& series, int cables) {
  out << "t,x,y,z,xd,yd,zd,ex,ey,ez,error";
  for (int i = 1; i <= cables; ++i) out << ",T" << i;
  out << ",infeasible\n";
  out << std::setprecision(17);
  for (const Sample& s : series) {
    const Vec3 e = s.reference - s.position;
    out << s.t;
    for (int i = 0; i < 3; ++i) out << ',' << s.position(i);
    for (int i = 0; i < 3; ++i) out << ',' << s.reference(i);
    for (int i = 0; i < 3; ++i) out << ',' << e(i);
    out << ',' << e.norm();
    for (int i = 0; i < cables; ++i) {
      out << ',';
      if (i < s.tensions.size()) out << s.tensions(i);
    }
    out << ',' << (s.infeasible ? 1 : 0) << '\n';
  }
}

}  // namespace cdpr
