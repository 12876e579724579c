#include "job/workspace_map.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "job/json_reader.hpp"
#include "job/svg_plot.hpp"
#include "job/work.hpp"
#include "job/workspace_check.hpp"

namespace cdpr {

using nlohmann::json;

namespace {
json margin_json(double m) { return std::isfinite(m) ? json(m) : json(nullptr); }
}  // namespace

void WorkspaceMapOptions::validate(const std::string& step_field, const std::string& slices_field) const {
  if (step && (!(*step > 0) || !std::isfinite(*step))) fail(step_field, "a grid step > 0 (metres)", json(*step));
  if (slices.size() > 12) fail(slices_field, "at most 12 slice heights", json(slices));
  for (double z : slices)
    if (!std::isfinite(z)) fail(slices_field, "finite heights (metres)", json(slices));
}

void workspace_bounds(const Frame& frame, Vec3& lower, Vec3& upper) {
  lower = upper = frame.anchors[0];
  for (const Vec3& a : frame.anchors) lower = lower.cwiseMin(a), upper = upper.cwiseMax(a);
  lower.z() = std::min(lower.z(), 0.0);
}

WorkspaceMap workspace_map(const JobDocument& job, const WorkspaceMapOptions& options, const std::string& step_field) {
  WorkspaceMap map;
  const double step = options.step.value_or(job.platform ? 0.5 : 0.1);
  map.box = required_forces(job);
  workspace_bounds(job.model.frame, map.lower, map.upper);
  Mat3 R = Mat3::Identity();
  if (job.platform) {  // §9: the constant-orientation workspace at R_d(0), for the wrench box
    map.wrench_box = required_wrenches(job);
    Vec3 w, w_dot;
    job.platform->orientation.at(0.0, R, w, w_dot);
    map.orientation = quaternion_of(R);
  }
  const auto grid = [&](const Vec3& from, const Vec3& to) {
    return map.wrench_box ? workspace_grid(job.model.frame, job.platform->platform, R, *map.wrench_box, from, to, step)
                          : workspace_grid(job.model.frame, map.box, from, to, step);
  };
  const auto fraction = [&](const Vec3& from, const Vec3& to) {
    return map.wrench_box
               ? feasible_volume_fraction(job.model.frame, job.platform->platform, R, *map.wrench_box, from, to, step)
               : feasible_volume_fraction(job.model.frame, map.box, from, to, step);
  };
  // The 3-D grid and every slice's nx × ny points count against the cap.
  const long long slices = options.slices.empty() ? 4 : static_cast<long long>(options.slices.size());
  const Vec3 flat_upper(map.upper.x(), map.upper.y(), map.lower.z());
  // (and the cell centres of the volume fractions: about as many again)
  const long long per_slice = saturating_add(workspace_points(map.lower, flat_upper, step),
                                             cells_of(map.lower, flat_upper, step));
  const long long points = saturating_mul(
      saturating_add(saturating_add(workspace_points(map.lower, map.upper, step), cells_of(map.lower, map.upper, step)),
                     saturating_mul(slices, per_slice)),
      job.platform ? kPlatformPointCost : 1);
  if (points > options.max_points)
    throw JobError(step_field, "expected a grid of at most " + std::to_string(options.max_points) +
                                   " points over the frame's bounding box and its slices, found " +
                                   (points > kMaxWorkspacePoints ? "more than " + std::to_string(kMaxWorkspacePoints)
                                                                 : std::to_string(points)) +
                                   (job.platform ? " (a platform's points count " + std::to_string(kPlatformPointCost) +
                                                       " each; a larger step)"
                                                 : " (a larger step)"));
  map.grid = grid(map.lower, map.upper);
  map.feasible_fraction = fraction(map.lower, map.upper);
  JobDocument warned = job;  // the map reports the check, it does not refuse the job
  if (warned.checks.workspace == WorkspaceCheck::error) warned.checks.workspace = WorkspaceCheck::warn;
  map.checks = run_checks(warned);
  const SimulationOptions& sim = job.model.simulation;
  const long long K = sim.steps();
  const long long every = std::max(1LL, (K + 399) / 400);  // at most 401 points
  double mean_z = 0;
  for (long long k = 0; k <= K; k += every) {
    map.path.push_back(job.model.trajectory.at(static_cast<double>(k) * sim.control_period).position);
    mean_z += map.path.back().z();
  }
  mean_z /= static_cast<double>(map.path.size());
  std::vector<double> heights = options.slices;
  if (heights.empty()) {  // the trajectory's height and three more spread over the box
    heights.push_back(mean_z);
    for (int i = 1; i <= 3; ++i) heights.push_back(map.lower.z() + (map.upper.z() - map.lower.z()) * i / 4.0);
    std::sort(heights.begin(), heights.end());
    // One slice per height: the trajectory may sit at one of the quarter heights.
    heights.erase(std::unique(heights.begin(), heights.end(), [&](double a, double b) { return b - a < step / 2; }),
                  heights.end());
  }
  for (double z : heights) {
    const Vec3 from(map.lower.x(), map.lower.y(), z), to(map.upper.x(), map.upper.y(), z);
    map.slices.push_back(grid(from, to));
    map.slice_fractions.push_back(fraction(from, to));
  }
  return map;
}

json workspace_json(const JobDocument& job, const WorkspaceMap& map) {
  json anchors = json::array();
  for (const Vec3& a : job.model.frame.anchors) anchors.push_back(vec3_json(a));
  json margins = json::array();
  double lo = INFINITY, hi = -INFINITY;
  for (double m : map.grid.margin) {
    margins.push_back(margin_json(m));
    if (std::isfinite(m)) lo = std::min(lo, m), hi = std::max(hi, m);
  }
  const WorkspaceGrid& g = map.grid;
  json out = {{"frame", {{"anchors", anchors}, {"mass", job.model.frame.mass},
                     {"tension_limits", {job.model.frame.tension_min, job.model.frame.tension_max}}}},
          {"force_box", {{"center", vec3_json(map.box.center)}, {"half_widths", vec3_json(map.box.half_widths)}}},
          {"margin", "capacity margin [N]: the smallest distance from a required force to the boundary of the available "
                     "force set (negative: outside); plant/workspace.hpp"},
          {"grid", {{"lower", vec3_json(g.lower)}, {"upper", vec3_json(map.upper)}, {"step", g.step}, {"nx", g.nx},
                    {"ny", g.ny}, {"nz", g.nz}, {"order", "x fastest, then y, then z"}}},
          // The share of the box's volume (Halton points, one per cell of the grid's step); the share of
          // grid nodes is lower and falls as the grid coarsens: the box's faces are infeasible.
          {"feasible_fraction", map.feasible_fraction},
          {"feasible_fraction_of", "volume: the share of Halton points over the box, one per cell of the grid's step, with margin >= 0"},
          {"feasible_node_fraction", g.feasible_fraction()},
          {"margin_min", margin_json(lo)},
          {"margin_max", margin_json(hi)},
          {"checks", map.checks},
          {"margins", margins}};
  if (map.wrench_box) {  // §9: the 6-D box and the orientation the map holds
    const auto six = [](const Vec6& v) { return json::array({v(0), v(1), v(2), v(3), v(4), v(5)}); };
    out["wrench_box"] = {{"center", six(map.wrench_box->center)}, {"half_widths", six(map.wrench_box->half_widths)}};
    out["orientation"] = {map.orientation(0), map.orientation(1), map.orientation(2), map.orientation(3)};
    out["margin"] = "capacity margin [N] of a rigid platform at the reference orientation R_d(0) (orientation, [w, x, y, z]): "
                    "the smallest distance from a required wrench to the boundary of the available wrench set, moments "
                    "scaled by 1/l (l the attachments' radius; negative: outside); plant/workspace.hpp, model.md §9";
  }
  return out;
}

void write_workspace_csv(std::ostream& out, const WorkspaceMap& map) {
  const WorkspaceGrid& g = map.grid;
  out << "x,y,z,margin\n" << std::setprecision(10);
  for (int k = 0; k < g.nz; ++k)
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx; ++i) {
        const Vec3 p = g.point(i, j, k);
        out << p.x() << ',' << p.y() << ',' << p.z() << ',';
        if (std::isfinite(g.at(i, j, k))) out << g.at(i, j, k);
        out << '\n';
      }
}

namespace {

// Margin bands as fractions of the largest margin on the slices: the structure shows whether the
// margins are a share of the weight (a suspended frame) or thousands of newtons (a fully constrained
// one with strong motors).
constexpr double kBands[] = {0.0, 0.05, 0.1, 0.25, 0.5, 0.75};
const char* kBandColors[] = {"#edf8e9", "#c7e9c0", "#a1d99b", "#74c476", "#31a354", "#006d2c"};
const char* kInfeasible = "#d9d9d9";

int band(double margin, double largest) {
  if (!(margin >= 0)) return -1;
  int b = 0;
  for (int i = 0; i < 6; ++i)
    if (margin >= kBands[i] * largest) b = i;
  return b;
}

const char* band_color(int b) { return b < 0 ? kInfeasible : kBandColors[b]; }

}  // namespace

std::string workspace_svg(const JobDocument& job, const WorkspaceMap& map) {
  const Frame& frame = job.model.frame;
  double largest = 1e-9;  // the largest margin on the slices, N
  for (const WorkspaceGrid& g : map.slices)
    for (double m : g.margin)
      if (std::isfinite(m)) largest = std::max(largest, m);
  const double spanx = std::max(map.upper.x() - map.lower.x(), 1e-9), spany = std::max(map.upper.y() - map.lower.y(), 1e-9);
  const double margin_px = 28, panel = 300, scale = panel / std::max(spanx, spany);
  const double pw = spanx * scale, ph = spany * scale;
  const int count = static_cast<int>(map.slices.size());
  const int columns = std::min(count, 4), rows = (count + columns - 1) / std::max(columns, 1);
  const double cell_w = pw + 2 * margin_px + 20, cell_h = ph + 2 * margin_px + 30;
  const double W = std::max(columns * cell_w + 20, 1080.0), H = rows * cell_h + 150;
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << svg_number(W, "%.0f") << "\" height=\""
    << svg_number(H, "%.0f") << "\" font-family=\"sans-serif\" font-size=\"11\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  const json& check = map.checks["workspace"];
  std::string status = check["status"].get<std::string>();
  if (check.contains("min_margin") && check["min_margin"].is_number())
    status += ", smallest margin " + svg_number(check["min_margin"].get<double>(), "%.3g") + " N";
  o << "<text x=\"10\" y=\"20\" font-size=\"14\">" << svg_escape("Wrench-feasible workspace: " +
         std::to_string(frame.cables()) + " cables, " + svg_number(frame.mass, "%g") + " kg, T in [" +
         svg_number(frame.tension_min, "%g") + ", " + svg_number(frame.tension_max, "%g") + "] N; required forces [" +
         svg_number(map.box.center.x(), "%g") + ", " + svg_number(map.box.center.y(), "%g") + ", " +
         svg_number(map.box.center.z(), "%.4g") + "] ± [" + svg_number(map.box.half_widths.x(), "%.3g") + ", " +
         svg_number(map.box.half_widths.y(), "%.3g") + ", " + svg_number(map.box.half_widths.z(), "%.3g") + "] N" +
         (map.wrench_box ? ", moments ± [" + svg_number(map.wrench_box->half_widths(3), "%.3g") + ", " +
                               svg_number(map.wrench_box->half_widths(4), "%.3g") + ", " +
                               svg_number(map.wrench_box->half_widths(5), "%.3g") + "] N m at the reference orientation"
                         : std::string()))
    << "</text>\n<text x=\"10\" y=\"38\">" << svg_escape("trajectory check: " + status + "; whole box " +
         svg_number(100 * map.feasible_fraction, "%.1f") + " % of its volume feasible at a " + svg_number(map.grid.step, "%g") +
         " m grid") << "</text>\n";
  const bool violated = check.contains("violation");
  Vec3 violation = Vec3::Zero();
  if (violated)
    for (int a = 0; a < 3; ++a) violation(a) = check["violation"]["position"][a].get<double>();
  for (int s = 0; s < count; ++s) {
    const WorkspaceGrid& g = map.slices[s];
    const double z = g.lower.z();
    const double ox = 10 + (s % columns) * cell_w + margin_px, oy = 50 + (s / columns) * cell_h + margin_px;
    auto X = [&](double x) { return ox + (x - map.lower.x()) * scale; };
    auto Y = [&](double y) { return oy + ph - (y - map.lower.y()) * scale; };  // y up
    o << "<text x=\"" << svg_number(ox) << "\" y=\"" << svg_number(oy - 12) << "\" font-size=\"12\">"
      << svg_escape("z = " + svg_number(z, "%.2f") + " m: " + svg_number(100 * map.slice_fractions[s], "%.0f") +
                    " % of the area feasible") << "</text>\n";
    // Cells, one rect per run of equal band along x (the file stays small at fine grids).
    const double cell = g.step * scale;
    o << "<g shape-rendering=\"crispEdges\">\n";  // no antialiased seams between the cells
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx;) {
        const int b = band(g.at(i, j, 0), largest);
        int end = i + 1;
        while (end < g.nx && band(g.at(end, j, 0), largest) == b) ++end;
        const double x0 = std::max(X(g.point(i, j, 0).x()) - cell / 2, ox), x1 = std::min(X(g.point(end - 1, j, 0).x()) + cell / 2, ox + pw);
        const double yc = Y(g.point(i, j, 0).y());
        const double y0 = std::max(yc - cell / 2, oy), y1 = std::min(yc + cell / 2, oy + ph);
        o << "<rect x=\"" << svg_number(x0, "%.2f") << "\" y=\"" << svg_number(y0, "%.2f") << "\" width=\""
          << svg_number(x1 - x0 + 0.3, "%.2f") << "\" height=\"" << svg_number(y1 - y0 + 0.3, "%.2f") << "\" fill=\""
          << band_color(b) << "\"/>\n";
        i = end;
      }
    o << "</g>\n";
    o << "<rect x=\"" << svg_number(ox) << "\" y=\"" << svg_number(oy) << "\" width=\"" << svg_number(pw) << "\" height=\""
      << svg_number(ph) << "\" fill=\"none\" stroke=\"#444\"/>\n";
    // Axis labels at the box's ends.
    o << "<text x=\"" << svg_number(ox) << "\" y=\"" << svg_number(oy + ph + 14) << "\">" << svg_number(map.lower.x(), "%g")
      << "</text><text x=\"" << svg_number(ox + pw) << "\" y=\"" << svg_number(oy + ph + 14) << "\" text-anchor=\"end\">"
      << svg_escape("x = " + svg_number(map.upper.x(), "%g") + " m") << "</text>\n"
      << "<text x=\"" << svg_number(ox - 8) << "\" y=\"" << svg_number(oy + ph) << "\" text-anchor=\"end\">"
      << svg_number(map.lower.y(), "%g") << "</text><text x=\"" << svg_number(ox - 8) << "\" y=\"" << svg_number(oy + 12)
      << "\" text-anchor=\"end\">" << svg_escape("y " + svg_number(map.upper.y(), "%g")) << "</text>\n";
    // The trajectory's projection.
    o << "<polyline fill=\"none\" stroke=\"#1f4e9c\" stroke-width=\"1.6\" points=\"";
    for (const Vec3& p : map.path) o << svg_number(X(p.x()), "%.1f") << ',' << svg_number(Y(p.y()), "%.1f") << ' ';
    o << "\"/>\n";
    if (violated)
      o << "<text x=\"" << svg_number(X(violation.x())) << "\" y=\"" << svg_number(Y(violation.y()) + 5)
        << "\" text-anchor=\"middle\" font-size=\"16\" fill=\"#c00\">&#215;</text>\n";
    // Anchors: filled above the slice, open below, numbered as the cables (T1…TN); anchors above one
    // another share a marker (a ring around a filled one: above and below) and a label.
    std::vector<bool> drawn(frame.cables(), false);
    for (int a = 0; a < frame.cables(); ++a) {
      if (drawn[a]) continue;
      const Vec3& p = frame.anchors[a];
      bool above = false, below = false;
      std::string label;
      for (int b = a; b < frame.cables(); ++b) {
        const Vec3& q = frame.anchors[b];
        if (drawn[b] || std::abs(q.x() - p.x()) > 1e-9 || std::abs(q.y() - p.y()) > 1e-9) continue;
        drawn[b] = true;
        (q.z() > z ? above : below) = true;
        label += (label.empty() ? "" : ", ") + std::to_string(b + 1);
      }
      const std::string cx = svg_number(X(p.x())), cy = svg_number(Y(p.y()));
      if (above && below) o << "<circle cx=\"" << cx << "\" cy=\"" << cy << "\" r=\"8\" stroke=\"#000\" fill=\"#fff\"/>";
      o << "<circle cx=\"" << cx << "\" cy=\"" << cy << "\" r=\"5\" stroke=\"#000\" fill=\"" << (above ? "#000" : "#fff") << "\"/>";
      // The label on the panel's inner side of the anchor (off the frame's edge and the title).
      const bool left = p.x() < (map.lower.x() + map.upper.x()) / 2, low = p.y() < (map.lower.y() + map.upper.y()) / 2;
      o << "<text x=\"" << svg_number(X(p.x()) + (left ? 10 : -10)) << "\" y=\"" << svg_number(Y(p.y()) + (low ? -9 : 18))
        << "\" text-anchor=\"" << (left ? "start" : "end") << "\" font-weight=\"bold\">" << label << "</text>\n";
    }
  }
  // Legend.
  const double ly = H - 85;
  o << "<text x=\"10\" y=\"" << svg_number(ly) << "\">capacity margin: how far every required force stays inside what "
       "the cables can apply (largest on these slices: " << svg_number(largest, "%.4g") << " N)</text>\n";
  for (int b = -1; b < 6; ++b) {
    const double x = 10 + (b + 1) * 150;
    const char* f = largest >= 100 ? "%.0f" : "%.3g";
    const std::string label = b < 0 ? "infeasible"
                              : b < 5 ? svg_number(kBands[b] * largest, f) + "-" + svg_number(kBands[b + 1] * largest, f) + " N"
                                      : "> " + svg_number(kBands[b] * largest, f) + " N";
    o << "<rect x=\"" << svg_number(x) << "\" y=\"" << svg_number(ly + 8) << "\" width=\"16\" height=\"12\" fill=\""
      << band_color(b) << "\" stroke=\"#999\"/><text x=\"" << svg_number(x + 20) << "\" y=\"" << svg_number(ly + 18)
      << "\">" << label << "</text>\n";
  }
  o << "<text x=\"10\" y=\"" << svg_number(ly + 42) << "\">"
    << svg_escape("anchors (cable numbers): filled above the slice, open below, ringed: one above and one below; blue: the trajectory seen from above" +
                  std::string(violated ? "; red x: its first infeasible point" : ""))
    << "</text>\n</svg>\n";
  return o.str();
}

}  // namespace cdpr
