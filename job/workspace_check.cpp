#include "job/workspace_check.hpp"

#include <algorithm>
#include <cmath>
#include <bit>
#include <cstdio>

#include <Eigen/Geometry>

#include "job/json_reader.hpp"

namespace cdpr {

using nlohmann::json;

namespace {


// Cables (numbered from 1, as the series' T1…TN) set in `mask`, as "3", "1, 2 and 4".
std::string cable_list(unsigned mask, int n) {
  std::vector<int> cables;
  for (int k = 0; k < n; ++k)
    if (mask >> k & 1u) cables.push_back(k + 1);
  std::string s;
  for (std::size_t i = 0; i < cables.size(); ++i)
    s += (i == 0 ? "" : i + 1 == cables.size() ? " and " : ", ") + std::to_string(cables[i]);
  return s;
}

json cable_array(unsigned mask, int n) {
  json a = json::array();
  for (int k = 0; k < n; ++k)
    if (mask >> k & 1u) a.push_back(k + 1);
  return a;
}

}  // namespace

ForceBox required_forces(const JobDocument& job) {
  const Frame& f = job.model.frame;
  ForceBox box;
  box.center = Vec3(0, 0, f.mass * f.gravity);
  if (job.checks.force_box) {
    box.half_widths = *job.checks.force_box;
    return box;
  }
  const SimulationOptions& sim = job.model.simulation;
  Vec3 accel = Vec3::Zero();  // max_k |P̈_d,a(t_k)|
  for (long long k = 0, K = sim.steps(); k <= K; ++k)
    accel = accel.cwiseMax(job.model.trajectory.at(static_cast<double>(k) * sim.control_period).acceleration.cwiseAbs());
  for (const Scenario& s : job.scenarios) {
    Vec3 b = s.mass_scale * f.mass * accel;
    if (s.disturbed) b += s.disturbance.amplitude.cwiseAbs();
    b.z() += std::abs(s.mass_scale - 1.0) * f.mass * f.gravity;
    box.half_widths = box.half_widths.cwiseMax(b);
  }
  return box;
}

namespace {

// Every sample t_k = k Ts (as the rollout's tables take it) of the reference: margin_at(t, P_d(t)).
template <class Report, class MarginAt>
Report sample_margins(const JobDocument& job, Report r, MarginAt&& margin_at) {
  r.min_margin = INFINITY;
  const SimulationOptions& sim = job.model.simulation;
  for (long long k = 0, K = sim.steps(); k <= K; ++k) {
    const double t = static_cast<double>(k) * sim.control_period;
    const Vec3 p = job.model.trajectory.at(t).position;
    const auto m = margin_at(t, p);
    if (m.margin < r.min_margin) r.min_margin = m.margin, r.min_margin_t = t, r.min_margin_position = p;
    if (!m.feasible() && !r.first_violation) r.first_violation = typename Report::Violation{t, p, m};
  }
  return r;
}

}  // namespace

WorkspaceReport check_trajectory(const JobDocument& job) {
  const Frame& f = job.model.frame;
  CableGeometry g;
  WorkspaceReport r;
  r.box = required_forces(job);
  return sample_margins(job, r, [&](double, const Vec3& p) {
    cable_geometry(f, p, g);
    return capacity_margin(g.structure, f.tension_min, f.tension_max, r.box);
  });
}

WrenchBox required_wrenches(const JobDocument& job) {
  const ForceBox forces = required_forces(job);
  WrenchBox box;
  box.center.head<3>() = forces.center;
  box.half_widths.head<3>() = forces.half_widths;
  const PlatformSpec& p = *job.platform;
  const SimulationOptions& sim = job.model.simulation;
  Vec3 moment = Vec3::Zero();  // max_k |Î_w ω̇_d + ω_d × (Î_w ω_d)|_a at the nominal inertia
  Mat3 Rd;
  Vec3 w, w_dot;
  for (long long k = 0, K = sim.steps(); k <= K; ++k) {
    p.orientation.at(static_cast<double>(k) * sim.control_period, Rd, w, w_dot);
    const Mat3 Iw = Rd * p.platform.inertia * Rd.transpose();
    moment = moment.cwiseMax((Iw * w_dot + w.cross(Iw * w)).cwiseAbs());
  }
  for (const Scenario& s : job.scenarios) {
    Vec3 n = s.mass_scale * moment;
    if (s.disturbed) n += s.disturbance.moment_amplitude.cwiseAbs();
    box.half_widths.tail<3>() = box.half_widths.tail<3>().cwiseMax(n);
  }
  return box;
}

PlatformWorkspaceReport check_platform_trajectory(const JobDocument& job) {
  const Frame& f = job.model.frame;
  const PlatformSpec& p = *job.platform;
  const double radius = p.platform.radius();
  WrenchMatrix W;
  PlatformWorkspaceReport r;
  r.box = required_wrenches(job);
  return sample_margins(job, r, [&](double t, const Vec3& P) {  // at the reference orientation R_d(t)
    Mat3 Rd;
    Vec3 w, w_dot;
    p.orientation.at(t, Rd, w, w_dot);
    wrench_matrix(f, p.platform, P, Rd, W);
    return wrench_capacity_margin(W, f.tension_min, f.tension_max, radius, r.box);
  });
}

std::string describe_violation(const JobDocument& job, const PlatformWorkspaceReport& report) {
  const auto& v = *report.first_violation;
  const Frame& f = job.model.frame;
  const Vec6& c = report.box.center;
  const Vec6& b = report.box.half_widths;
  char s[700];
  std::snprintf(s, sizeof s,
                "expected a reference inside the wrench-feasible workspace at the reference orientation (every wrench of the "
                "box [%g, %g, %g] N ± [%g, %g, %g] N and ± [%g, %g, %g] N m feasible with T in [%g, %g] N), found it leaves "
                "at t = %.4g s, P_d = [%.4g, %.4g, %.4g] m",
                c(0), c(1), c(2), b(0), b(1), b(2), b(3), b(4), b(5), f.tension_min, f.tension_max, v.t, v.position.x(),
                v.position.y(), v.position.z());
  std::string out = s;
  if (!std::isfinite(v.margin.margin)) return out + ": the cables there do not span every wrench (rank W < 6)";
  const Vec6& w = v.margin.wrench;
  std::snprintf(s, sizeof s,
                ": the wrench [%.4g, %.4g, %.4g] N, [%.4g, %.4g, %.4g] N m lies %.4g N (moments scaled by 1/%.3g m) "
                "outside the wrenches the cables can apply",
                w(0), w(1), w(2), w(3), w(4), w(5), -v.margin.margin, job.platform->platform.radius());
  return out + s;
}

namespace {

json platform_checks(const JobDocument& job) {
  const PlatformWorkspaceReport r = check_platform_trajectory(job);
  if (r.first_violation && job.checks.workspace == WorkspaceCheck::error)
    throw JobError("trajectory", describe_violation(job, r) + " (checks.workspace \"warn\" runs it anyway)");
  const auto six = [](const Vec6& v) { return json::array({v(0), v(1), v(2), v(3), v(4), v(5)}); };
  json w = {{"status", r.first_violation ? "failed" : "passed"},
            {"wrench_box", {{"center", six(r.box.center)}, {"half_widths", six(r.box.half_widths)}}},
            {"min_margin", std::isfinite(r.min_margin) ? json(r.min_margin) : json(nullptr)},
            {"min_margin_at", {{"t", r.min_margin_t}, {"position", vec3_json(r.min_margin_position)}}}};
  if (r.first_violation) {
    const auto& v = *r.first_violation;
    w["message"] = "trajectory: " + describe_violation(job, r);
    w["violation"] = {{"t", v.t}, {"position", vec3_json(v.position)}, {"wrench", six(v.margin.wrench)}};
  }
  return w;
}

}  // namespace

std::string describe_violation(const JobDocument& job, const WorkspaceReport& report) {
  const auto& v = *report.first_violation;
  const Frame& f = job.model.frame;
  const int n = f.cables();
  char head[400];
  std::snprintf(head, sizeof head,
                "expected a reference inside the wrench-feasible workspace (every force of the box [%g, %g, %g] ± [%g, %g, %g] N "
                "feasible with T in [%g, %g] N), found it leaves at t = %.4g s, P_d = [%.4g, %.4g, %.4g] m",
                report.box.center.x(), report.box.center.y(), report.box.center.z(), report.box.half_widths.x(), report.box.half_widths.y(), report.box.half_widths.z(),
                f.tension_min, f.tension_max, v.t, v.position.x(), v.position.y(), v.position.z());
  std::string s = head;
  if (!std::isfinite(v.margin.margin)) {
    s += ": the cables there do not span every direction (a flat or degenerate pose)";
  } else {
    char force[160];
    std::snprintf(force, sizeof force, ": the force [%.4g, %.4g, %.4g] N lies %.4g N outside the facet where ",
                  v.margin.force.x(), v.margin.force.y(), v.margin.force.z(), -v.margin.margin);
    s += force;
    char limit[64];
    std::string parts;
    if (v.margin.at_min) {
      std::snprintf(limit, sizeof limit, " at T_min = %g N", f.tension_min);
      parts += (std::popcount(v.margin.at_min) > 1 ? "cables " : "cable ") + cable_list(v.margin.at_min, n) +
               (std::popcount(v.margin.at_min) > 1 ? " are" : " is") + limit;
    }
    if (v.margin.at_max) {
      std::snprintf(limit, sizeof limit, " at T_max = %g N", f.tension_max);
      parts += (parts.empty() ? "" : " and ") + std::string(std::popcount(v.margin.at_max) > 1 ? "cables " : "cable ") +
               cable_list(v.margin.at_max, n) + (std::popcount(v.margin.at_max) > 1 ? " are" : " is") + limit;
    }
    s += parts.empty() ? "no cable is at a limit" : parts;
  }
  return s;
}

json run_checks(const JobDocument& job) {
  json w;
  if (job.problem.function || job.model.frame.actuation != Actuation::cables) {
    w = {{"status", "not_applicable"}};
  } else if (job.checks.workspace == WorkspaceCheck::off) {
    w = {{"status", "off"}};
  } else if (job.platform) {
    w = platform_checks(job);
  } else {
    const WorkspaceReport r = check_trajectory(job);
    if (r.first_violation && job.checks.workspace == WorkspaceCheck::error)
      throw JobError("trajectory", describe_violation(job, r) + " (checks.workspace \"warn\" runs it anyway)");
    w = {{"status", r.first_violation ? "failed" : "passed"},
         {"force_box", {{"center", vec3_json(r.box.center)}, {"half_widths", vec3_json(r.box.half_widths)}}},
         {"min_margin", std::isfinite(r.min_margin) ? json(r.min_margin) : json(nullptr)},
         {"min_margin_at", {{"t", r.min_margin_t}, {"position", vec3_json(r.min_margin_position)}}}};
    if (r.first_violation) {
      const auto& v = *r.first_violation;
      const int n = job.model.frame.cables();
      w["message"] = "trajectory: " + describe_violation(job, r);
      w["violation"] = {{"t", v.t},
                        {"position", vec3_json(v.position)},
                        {"force", vec3_json(v.margin.force)},
                        {"cables_at_min", cable_array(v.margin.at_min, n)},
                        {"cables_at_max", cable_array(v.margin.at_max, n)}};
    }
  }
  return {{"workspace", w}};
}

}  // namespace cdpr
