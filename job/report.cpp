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

json metrics_json(const PlatformMetrics& m) {
  json j = metrics_json(m.position);
  j["itae_orientation"] = m.itae_orientation;
  j["iae_orientation"] = m.iae_orientation;
  j["rmse_orientation"] = m.rmse_orientation;
  j["mae_orientation"] = m.mae_orientation;
  return j;
}

json simulate_json(const JobDocument& job, std::vector<Sample>* first_series,
                   std::vector<PlatformSample>* first_platform_series) {
  const json checks = run_checks(job);  // under "error" a trajectory out of the workspace throws here
  json scenarios = json::array();
  if (job.platform) {  // §9's loop, the one optimize scores with
    const PlatformModel model = platform_model(job);
    const PlatformGains gains = platform_gains(job.controller, job.platform->rotation);
    for (std::size_t i = 0; i < job.scenarios.size(); ++i) {
      const PlatformMetrics m = platform_rollout(model, job.controller, gains, job.scenarios[i],
                                                 i == 0 ? first_platform_series : nullptr);
      scenarios.push_back({{"name", job.scenarios[i].name}, {"metrics", metrics_json(m)}});
    }
    return {{"checks", checks}, {"scenarios", scenarios}};
  }
  for (std::size_t i = 0; i < job.scenarios.size(); ++i) {
    // The closed loop optimize scores with; recording the series does not change a bit
    // (tests/rollout/closed_loop_test.cpp), so one rollout each suffices.
    const Metrics m =
        rollout(job.model, make_tables(job.model, job.scenarios[i]), job.controller, i == 0 ? first_series : nullptr);
    scenarios.push_back({{"name", job.scenarios[i].name}, {"metrics", metrics_json(m)}});
  }
  return {{"checks", checks}, {"scenarios", scenarios}};
}

namespace {

// The series straight into the answer's text, not built as a JSON tree (≈ 10× its size in nodes).
// Same bytes as the tree's dump: keys in sorted order, numbers as nlohmann writes them.
struct SeriesWriter {
  std::string& answer;
  void number(double x) { answer += std::isfinite(x) ? json(x).dump() : "null"; }
  template <class Samples, class Write>
  void column(const char* key, const Samples& samples, Write&& write) {
    answer += std::string(answer.back() == '{' ? "\"" : ",\"") + key + "\":[";
    for (std::size_t k = 0; k < samples.size(); ++k) {
      if (k) answer += ',';
      write(samples[k]);
    }
    answer += ']';
  }
  template <class V>
  void vector(const V& v) {
    answer += '[';
    for (int i = 0; i < v.size(); ++i) answer += i ? "," : "", number(v(i));
    answer += ']';
  }
};

}  // namespace

std::string simulate_text(const JobDocument& job, bool series) {
  std::vector<Sample> samples;
  std::vector<PlatformSample> platform;
  const json out = simulate_json(job, series ? &samples : nullptr, series ? &platform : nullptr);
  std::string answer = out.dump(-1, ' ', false, json::error_handler_t::replace);
  if (!series) return answer;
  answer.pop_back();  // the closing brace; "series" sorts after "checks" and "scenarios", the other keys
  answer += ",\"series\":{";
  SeriesWriter w{answer};
  if (job.platform) {  // §9: the orientations and θ besides the position's columns
    const auto& p = platform;
    using S = PlatformSample;
    w.column("error", p, [&](const S& s) { w.number((s.reference_position - s.position).norm()); });
    w.column("orientation", p, [&](const S& s) { w.vector(s.orientation); });
    w.column("position", p, [&](const S& s) { w.vector(s.position); });
    w.column("reference", p, [&](const S& s) { w.vector(s.reference_position); });
    w.column("reference_orientation", p, [&](const S& s) { w.vector(s.reference_orientation); });
    w.column("t", p, [&](const S& s) { w.number(s.t); });
    w.column("tensions", p, [&](const S& s) { w.vector(s.tensions); });
    w.column("theta", p, [&](const S& s) { w.number(s.theta); });
  } else {
    w.column("error", samples, [&](const Sample& s) { w.number((s.reference - s.position).norm()); });
    w.column("position", samples, [&](const Sample& s) { w.vector(s.position); });
    w.column("reference", samples, [&](const Sample& s) { w.vector(s.reference); });
    w.column("t", samples, [&](const Sample& s) { w.number(s.t); });
    w.column("tensions", samples, [&](const Sample& s) { w.vector(s.tensions); });
  }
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

namespace cdpr {

void write_series_csv(std::ostream& out, const std::vector<PlatformSample>& series, int cables) {
  out << "t,x,y,z,qw,qx,qy,qz,xd,yd,zd,qdw,qdx,qdy,qdz,ex,ey,ez,error,theta";
  for (int i = 1; i <= cables; ++i) out << ",T" << i;
  out << ",infeasible\n";
  out << std::setprecision(17);
  for (const PlatformSample& s : series) {
    const Vec3 e = s.reference_position - s.position;
    out << s.t;
    for (int i = 0; i < 3; ++i) out << ',' << s.position(i);
    for (int i = 0; i < 4; ++i) out << ',' << s.orientation(i);
    for (int i = 0; i < 3; ++i) out << ',' << s.reference_position(i);
    for (int i = 0; i < 4; ++i) out << ',' << s.reference_orientation(i);
    for (int i = 0; i < 3; ++i) out << ',' << e(i);
    out << ',' << e.norm() << ',' << s.theta;
    for (int i = 0; i < cables; ++i) {
      out << ',';
      if (i < s.tensions.size()) out << s.tensions(i);
    }
    out << ',' << (s.infeasible ? 1 : 0) << '\n';
  }
}

}  // namespace cdpr
