#include "job/job_document.hpp"

#include "job/presets.hpp"
#include "optimizer/algorithms.hpp"
#include "plant/tension_distribution.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>

namespace cdpr {

using nlohmann::json;

double penalty_limit(const JobDocument& job) {
  return job.model.simulation.divergence_limit + (job.platform ? job.platform->orientation_weight * M_PI : 0.0);
}

// The document only says where the field was; the rule is the struct's.
void check_field(const std::optional<FieldError>& error, const std::string& base) {
  if (!error) return;
  const FieldError e = error->within(base);
  if (!e.found_text.empty()) throw JobError(e.field, "expected " + e.expected + ", found " + e.found_text);
  fail(e.field, e.expected, e.found.size() == 1 ? json(e.found[0]) : json(e.found));
}

namespace {

// model.md §8.1–§8.2 (`sensing`); its rules are SensingOptions::validate's, which needs Ts.
void parse_sensing(ObjectReader r, SensingOptions& s) {
  s.position_noise = r.number("position_noise", s.position_noise);
  s.position_resolution = r.number("position_resolution", s.position_resolution);
  s.velocity = r.choice("velocity", s.velocity,
                        {{"exact", VelocityEstimate::exact}, {"difference", VelocityEstimate::difference}});
  s.velocity_noise = r.number("velocity_noise", s.velocity_noise);
  if (const json* c = r.get_nullable("velocity_cutoff")) s.velocity_cutoff = read_number(*c, r.path("velocity_cutoff"));
  s.orientation_noise = r.number("orientation_noise", s.orientation_noise);
  r.finish();
}

// model.md §9, Body and Cables: plant.platform's attachments b_i and inertia Î_b, over a preset's.
void parse_platform(ObjectReader r, Platform& p) {
  if (const json* a = r.get("attachments")) {
    const std::string path = r.path("attachments");
    if (!a->is_array()) fail(path, "an array of attachment points [x, y, z] (body frame, relative to the CoM), one per anchor", *a);
    p.attachments.clear();
    for (std::size_t i = 0; i < a->size(); ++i) p.attachments.push_back(read_vec3((*a)[i], index_path(path, i)));
  }
  if (const json* i = r.get("inertia")) {
    const auto v = read_numbers(*i, r.path("inertia"), 3, 6);
    if (v.size() != 3 && v.size() != 6)
      fail(r.path("inertia"), "[Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (kg m^2, about the CoM)", *i);
    p.inertia = inertia_tensor(v);
  }
  r.finish();
}

// plant.preset first (job/presets.hpp), then every other plant field over it. Returns the preset.
const FramePreset* parse_plant(ObjectReader r, Frame& f, std::optional<Platform>& platform) {
  const FramePreset* preset = nullptr;
  if (const json* p = r.get("preset")) {
    if (p->is_string()) preset = find_preset(p->get<std::string>());
    if (!preset) fail(r.path("preset"), preset_names() + " (cdpr-tune presets lists them)", *p);
    f = preset->frame;
    platform = preset->platform;
  }
  if (const json* p = r.get("platform")) {  // §9: the checks that need the pose are PlatformModel::validate's
    if (!platform) platform = Platform{};
    parse_platform(ObjectReader(*p, r.path("platform")), *platform);
  }
  if (const json* a = r.get("anchors")) {
    const std::string path = r.path("anchors");
    if (!a->is_array()) fail(path, "an array of 3 to " + std::to_string(kMaxCables) + " anchor positions [x, y, z]", *a);
    f.anchors.clear();
    for (std::size_t i = 0; i < a->size(); ++i) f.anchors.push_back(read_vec3((*a)[i], index_path(path, i)));
  }
  f.mass = r.number("mass", f.mass);
  f.gravity = r.number("gravity", f.gravity);
  f.actuation = r.choice("actuation", f.actuation, {{"cables", Actuation::cables}, {"ideal", Actuation::ideal}});
  if (const json* t = r.get("tension_limits")) {
    const auto v = read_numbers(*t, r.path("tension_limits"), 2, 2);
    f.tension_min = v[0];
    f.tension_max = v[1];
  }
  if (const json* m = r.get("motor")) {  // model.md §8.5
    ObjectReader mr(*m, r.path("motor"));
    f.motor.time_constant = mr.number("time_constant", f.motor.time_constant);
    mr.finish();
  }
  r.finish();
  check_field(f.validate(), r.path());
  return preset;
}

// §9, Reference: a platform's trajectory.orientation (R_0) and trajectory.rotation (null: none).
void parse_orientation(ObjectReader& r, PlatformSpec* platform) {
  for (const char* key : {"orientation", "rotation"})
    if ((r.has(key) || r.has_null(key)) && !platform)
      throw JobError(r.path(key), "expected no orientation for a point-mass end-effector (plant.platform or a platform preset makes it a rigid platform, model.md §9)");
  if (!platform) return;
  OrientationReference& o = platform->orientation;
  if (const json* q = r.get("orientation")) {
    const auto v = read_numbers(*q, r.path("orientation"), 4, 4);
    o.orientation = Quat(v[0], v[1], v[2], v[3]);
    if (!(o.orientation.norm() > 0)) fail(r.path("orientation"), "a non-zero quaternion [w, x, y, z] (normalised)", *q);
  }
  if (r.has_null("rotation")) o.amplitude = 0.0, o.frequency = 0.0;  // null: a constant orientation
  if (const json* rot = r.get_nullable("rotation")) {
    ObjectReader rr(*rot, r.path("rotation"));
    o.axis = rr.vec3("axis", o.axis);
    if (!(o.axis.norm() > 0)) fail(rr.path("axis"), "a non-zero axis [x, y, z] (world frame, normalised)", vec3_json(o.axis));
    o.amplitude = rr.number("amplitude", o.amplitude);
    o.frequency = rr.non_negative("frequency", o.frequency);
    rr.finish();
  }
}

void parse_trajectory(ObjectReader r, Trajectory& traj, PlatformSpec* platform) {
  enum class Kind { circle, line, waypoints };
  const Kind kind = r.choice("type", Kind::circle,
                             {{"circle", Kind::circle}, {"line", Kind::line}, {"waypoints", Kind::waypoints}});
  if (kind == Kind::circle) {
    // Fields not given keep the circle in place: the paper's, or the plant preset's.
    CircleTrajectory c = std::get<CircleTrajectory>(traj.shape);
    c.center = r.vec3("center", c.center);
    c.radius = r.non_negative("radius", c.radius);
    c.angular_rate = r.number("angular_rate", c.angular_rate);
    c.phase = r.number("phase", c.phase);
    traj.shape = c;
  } else if (kind == Kind::line) {
    MinimumJerkPath p;
    const json* start = r.get("start");
    const json* end = r.get("end");
    if (!start) throw JobError(r.path("start"), "expected the line's start [x, y, z], found nothing");
    if (!end) throw JobError(r.path("end"), "expected the line's end [x, y, z], found nothing");
    p.points = {read_vec3(*start, r.path("start")), read_vec3(*end, r.path("end"))};
    const json* d = r.get("duration");
    if (!d) throw JobError(r.path("duration"), "expected the line's duration in seconds (> 0), found nothing");
    const double T = read_number(*d, r.path("duration"));
    if (!(T > 0)) fail(r.path("duration"), "a number > 0", *d);
    p.times = {0.0, T};
    traj.shape = p;
  } else {
    MinimumJerkPath p;
    const json* pts = r.get("points");
    const std::string pp = r.path("points");
    if (!pts || !pts->is_array() || pts->size() < 2)
      fail(pp, "an array of at least 2 waypoints [x, y, z]", pts ? *pts : json());
    for (std::size_t i = 0; i < pts->size(); ++i) p.points.push_back(read_vec3((*pts)[i], index_path(pp, i)));
    const json* d = r.get("durations");
    const std::string dp = r.path("durations");
    if (!d) fail(dp, "an array of " + std::to_string(pts->size() - 1) + " segment durations (> 0)", json());
    const auto durations = read_numbers(*d, dp, pts->size() - 1, pts->size() - 1);
    p.times = {0.0};
    for (std::size_t i = 0; i < durations.size(); ++i) {
      if (!(durations[i] > 0)) fail(index_path(dp, i), "a segment duration > 0", (*d)[i]);
      p.times.push_back(p.times.back() + durations[i]);
    }
    traj.shape = p;
  }
  parse_orientation(r, platform);
  r.finish();
}

void parse_simulation(ObjectReader r, SimulationOptions& s) {
  s.duration = r.number("duration", s.duration);
  s.control_period = r.number("control_period", s.control_period);
  s.substeps = r.integer("substeps", s.substeps, 1, 1000);  // (the range also keeps it an int)
  s.divergence_limit = r.number("divergence_limit", s.divergence_limit);
  s.delay_steps = r.integer("delay_steps", s.delay_steps, 0, kMaxDelaySteps);  // model.md §8.4
  r.finish();
  check_field(s.validate(), r.path());
}

std::array<double, kMembership> five(ObjectReader& r, std::string_view key, const std::array<double, kMembership>& d) {
  const json* v = r.get(key);
  if (!v) return d;
  const auto x = read_numbers(*v, r.path(key), kMembership, kMembership);
  std::array<double, kMembership> out{};
  std::copy(x.begin(), x.end(), out.begin());
  return out;
}

void parse_fuzzy(ObjectReader& r, FuzzyOptions& f) {
  f.centers = five(r, "centers", f.centers);
  f.width = r.number("width", f.width);
  f.output_centers = five(r, "output_centers", f.output_centers);
  f.input_scale = r.number("input_scale", f.input_scale);
}

// A platform's per-axis group: six entries, translation x, y, z then rotation about x, y, z (§9); the
// rotational three in `rotation`, each under the group's value rule (the first three: validate's).
void read_six(ObjectReader& r, const GainGroup& g, ControllerModel& c, ControllerModel& rotation) {
  const json* v = r.get(g.name);
  if (!v) return;
  const std::string path = r.path(g.name);
  if (!v->is_array() || v->size() != 6)
    fail(path, "6 entries for a platform (translation x, y, z, then rotation about x, y, z; model.md §9)", *v);
  const auto x = read_numbers(*v, path, 6, 6);
  for (int a = 0; a < 3; ++a) {
    *g.slot(c, a) = x[a];
    if (!g.accepts(x[3 + a])) fail(index_path(path, 3 + a), std::string("a number ") + g.rule(), (*v)[3 + a]);
    *g.slot(rotation, a) = x[3 + a];
  }
}

// The gain groups (controller/controller.cpp) kept in `section` of the controller object; their
// rules are ControllerModel::validate's. Every type's groups are accepted whatever the type. On a
// platform (`rotation` set) a per-axis group has six entries.
void read_gain_groups(ObjectReader& r, std::string_view section, ControllerModel& c, ControllerModel* rotation) {
  for (const GainGroup& g : all_gain_groups()) {
    if (section != g.section) continue;
    if (g.per_axis && rotation) {
      read_six(r, g, c, *rotation);
    } else if (g.per_axis) {
      const Vec3 v = r.vec3(g.name, Vec3(*g.slot(c, 0), *g.slot(c, 1), *g.slot(c, 2)));
      for (int a = 0; a < 3; ++a) *g.slot(c, a) = v(a);
    } else {
      double& x = *g.slot(c, -1);
      x = r.number(g.name, x);
    }
  }
}

void parse_controller(ObjectReader r, ControllerModel& c, ControllerModel* rotation) {
  if (const json* t = r.get("type")) {
    const ControllerInfo* info = t->is_string() ? find_controller(t->get<std::string>()) : nullptr;
    if (!info) {
      fail(r.path("type"), one_of(controller_registry(), [](const ControllerInfo& k) { return k.name; }), *t);
    }
    c.type = info->type;
  }
  c.gain_convention = r.choice("gain_convention", c.gain_convention,
                               {{"rate", GainConvention::rate}, {"time_constant", GainConvention::time_constant}});
  read_gain_groups(r, "", c, rotation);
  if (const json* f = r.get("fuzzy")) {
    ObjectReader fr(*f, r.path("fuzzy"));
    parse_fuzzy(fr, c.fuzzy);
    read_gain_groups(fr, "fuzzy", c, rotation);
    fr.finish();
  }
  // The other sections ("sliding", "pd", …), each an object of its groups.
  std::vector<std::string_view> sections;
  for (const GainGroup& g : all_gain_groups()) {
    const std::string_view sec = g.section;
    if (sec.empty() || sec == "fuzzy" || std::find(sections.begin(), sections.end(), sec) != sections.end()) continue;
    sections.push_back(sec);
    if (const json* o = r.get(sec)) {
      ObjectReader sr(*o, r.path(sec));
      read_gain_groups(sr, sec, c, rotation);
      sr.finish();
    }
  }
  r.finish();
  check_field(c.validate(), r.path());
}

Scenario parse_scenario(ObjectReader r, bool platform) {
  Scenario s;
  s.name = r.string("name", s.name);
  if (s.name.empty()) fail(r.path("name"), "a non-empty name", json(s.name));
  s.mass_scale = r.positive("mass_scale", s.mass_scale);
  if (const json* d = r.get_nullable("disturbance")) {
    ObjectReader dr(*d, r.path("disturbance"));
    enum class Kind { sinusoid };
    dr.choice("type", Kind::sinusoid, {{"sinusoid", Kind::sinusoid}});
    s.disturbed = true;
    s.disturbance.amplitude = dr.vec3("amplitude", s.disturbance.amplitude);
    s.disturbance.frequency = dr.number("frequency", s.disturbance.frequency);
    s.disturbance.phase = dr.number("phase", s.disturbance.phase);
    if (dr.get("moment_amplitude") && !platform)
      throw JobError(dr.path("moment_amplitude"), "expected no moment for a point-mass end-effector (a platform's only, model.md §9)");
    s.disturbance.moment_amplitude = dr.vec3("moment_amplitude", s.disturbance.moment_amplitude);
    dr.finish();
  }
  if (const json* n = r.get("noise_seed")) {
    if (!n->is_number_integer() || (!n->is_number_unsigned() && n->get<long long>() < 0))
      fail(r.path("noise_seed"), "an integer >= 0", *n);
    s.noise_seed = n->get<std::uint64_t>();
  }
  r.finish();
  return s;
}

// The start pose must be one the cables can hold the end-effector at rest in: W has rank 3 there,
// and (with cables) some T in [T_min, T_max] gives W T = m̂ g e_z, the hover force of §8.5. Nothing
// else is asked of the frame: anchors may lie above and below the end-effector (fully constrained
// frames), and whether the trajectory stays wrench-feasible is the workspace analysis's question.
void check_start_pose(const JobDocument& job, const std::string& path) {
  const Frame& f = job.model.frame;
  const Vec3& p = job.model.initial_state.position;
  const json found = vec3_json(p);
  CableGeometry g;
  cable_geometry(f, p, g);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(Eigen::MatrixXd(g.structure));
  lu.setThreshold(1e-9);
  if (lu.rank() < 3) fail(path, "a start position where W has rank 3 (the cables span every direction)", found);
  if (f.actuation != Actuation::cables) return;
  TensionDistribution hover;
  tension_distribution(g.structure, Vec3(0.0, 0.0, f.mass * f.gravity), f.tension_min, f.tension_max, hover);
  if (!hover.feasible) {
    char limits[96];
    std::snprintf(limits, sizeof limits, "%g, %g", f.tension_min, f.tension_max);
    fail(path, std::string("a start position where the cables hold the end-effector at rest (W T = m g e_z with T in [") +
                   limits + "] N; outside the frame, above a suspended frame's anchors, or with a floor T_min too high for the frame, they cannot)",
         found);
  }
}


// initial_state: P(0), Ṗ(0) (default P_d(0), 0); a platform's q(0), ω(0) (default R_d(0), 0).
void parse_initial_state(ObjectReader& root, JobDocument& job) {
  PlantState& x = job.model.initial_state;
  x.position = job.model.trajectory.at(0.0).position;
  x.velocity = Vec3::Zero();
  PlatformSpec* const platform = job.platform ? &*job.platform : nullptr;
  if (platform) {
    Mat3 Rd;
    Vec3 omega_d, omega_dot_d;
    platform->orientation.at(0.0, Rd, omega_d, omega_dot_d);
    platform->initial_orientation = quaternion_of(Rd);
    platform->initial_angular_velocity = Vec3::Zero();
  }
  const json* i = root.get("initial_state");
  if (!i) return;
  ObjectReader ir(*i, "initial_state");
  x.position = ir.vec3("position", x.position);
  x.velocity = ir.vec3("velocity", x.velocity);
  for (const char* key : {"orientation", "angular_velocity"})
    if (ir.has(key) && !platform)
      throw JobError(ir.path(key), "expected no orientation for a point-mass end-effector (plant.platform or a platform preset makes it a rigid platform, model.md §9)");
  if (platform) {
    if (const json* q = ir.get("orientation")) {
      const auto v = read_numbers(*q, ir.path("orientation"), 4, 4);
      platform->initial_orientation = Quat(v[0], v[1], v[2], v[3]);
    }
    platform->initial_angular_velocity = ir.vec3("angular_velocity", platform->initial_angular_velocity);
  }
  ir.finish();
}

// cost: the metric, its aggregate over scenarios, the constraints; a platform's orientation weight λ
// (§9: default ℓ) and its metrics, which need an orientation counterpart.
void parse_cost(ObjectReader& root, JobDocument& job) {
  PlatformSpec* const platform = job.platform ? &*job.platform : nullptr;
  if (platform) platform->orientation_weight = platform->platform.radius();  // §9: λ = ℓ
  if (const json* c = root.get("cost")) {
    ObjectReader cr(*c, "cost");
    job.cost.metric = cr.choice_of("metric", job.cost.metric, kMetricNames);
    job.cost.aggregate = cr.choice("aggregate", job.cost.aggregate, {{"mean", Aggregate::mean}, {"max", Aggregate::max}});
    if (cr.has("orientation_weight") && !platform)
      throw JobError(cr.path("orientation_weight"), "expected no orientation weight for a point-mass end-effector (a platform's only, model.md §9)");
    if (platform) platform->orientation_weight = cr.non_negative("orientation_weight", platform->orientation_weight);
    if (const json* k = cr.get("constraints")) {  // null members: no such constraint
      ObjectReader kr(*k, cr.path("constraints"));
      Constraints& c = job.cost.constraints;
      auto limit = [&kr](const char* key, std::optional<double>& out) {
        if (const json* v = kr.get_nullable(key)) out = read_number(*v, kr.path(key));
      };
      limit("min_tension", c.min_tension);
      limit("max_tension", c.max_tension);
      limit("max_infeasible_fraction", c.max_infeasible_fraction);
      limit("max_tension_rate", c.max_tension_rate);
      kr.finish();
      check_field(c.validate(job.model.frame.actuation == Actuation::cables), kr.path());
    }
    cr.finish();
  }
  if (platform && job.cost.metric == Metric::ise)
    fail("cost.metric", "one of \"itae\", \"iae\", \"rmse\", \"mae\" for a platform (the metrics with an orientation counterpart, model.md §9)",
         json("ise"));
}

std::pair<double, double> read_interval(const json& v, const std::string& path) {
  const auto b = read_numbers(v, path, 2, 2);
  if (!(b[0] < b[1])) fail(path, "[lower, upper] with lower < upper", v);
  return {b[0], b[1]};
}

// [lower, upper] of a tuned parameter: lower < upper, and every value in it one the parameter may
// take (the optimizer reaches the bounds: Φ = 0 would divide by zero).
std::pair<double, double> read_interval(const json& v, const std::string& path, const GainGroup& group) {
  const auto b = read_interval(v, path);
  if (!group.accepts(b.first))  // the value's own rule (ControllerModel::validate)
    fail(path, std::string("[lower, upper] with lower ") + group.rule() + ", as the value of " + group.name + " must be",
         v);
  return b;
}

void parse_optimizer(ObjectReader r, JobDocument& job) {
  OptimizerSpec& o = job.optimizer;
  if (const json* a = r.get("algorithm")) {
    const auto& names = opt::algorithm_names();
    if (!a->is_string() || std::find(names.begin(), names.end(), a->get<std::string>()) == names.end())
      fail(r.path("algorithm"), one_of(names, [](const std::string& n) { return n; }), *a);
    o.algorithm = a->get<std::string>();
  }
  opt::RunOptions& d = o.run;
  d.population = r.integer("population", d.population, 2, 1'000'000);
  d.iterations = r.integer("iterations", d.iterations, 1, 100'000'000);
  if (const json* seed = r.get("seed")) {
    if (!seed->is_number_integer() || (seed->is_number_integer() && !seed->is_number_unsigned() && seed->get<long long>() < 0))
      fail(r.path("seed"), "an integer >= 0", *seed);
    d.seed = seed->get<std::uint64_t>();
  }
  o.dragonfly.variant = r.choice("variant", o.dragonfly.variant,
                       {{"standard", opt::DragonflyVariant::standard},
                        {"reference-code", opt::DragonflyVariant::reference_code}});
  if (const json* m = r.get_nullable("max_evaluations")) {
    if (!m->is_number_integer() || m->get<long long>() < 1) fail(r.path("max_evaluations"), "an integer >= 1 or null", *m);
    d.stop.max_evaluations = m->get<long long>();
  }
  if (const json* t = r.get_nullable("target_cost")) d.stop.target_cost = read_number(*t, r.path("target_cost"));
  if (const json* m = r.get_nullable("max_seconds")) {
    d.stop.max_seconds = read_number(*m, r.path("max_seconds"));
    if (!(*d.stop.max_seconds > 0)) fail(r.path("max_seconds"), "a number > 0 or null", *m);
  }
  if (const json* e = r.get("early_stop")) {
    if (!e->is_boolean()) fail(r.path("early_stop"), "true or false", *e);
    d.stop.early_stop = e->get<bool>();
  }
  o.threads = r.integer("threads", o.threads, 0, 1024);

  // Multi-objective runs: the algorithm (registry) and the objectives go together.
  const opt::AlgorithmInfo* algorithm = opt::find_algorithm(o.algorithm);
  if (const json* objs = r.get("objectives")) {
    const std::string path = r.path("objectives");
    if (!algorithm->multi_objective)
      throw JobError(path, "expected no objectives for \"" + o.algorithm + "\" (one cost: cost.metric); several objectives need a multi-objective algorithm (nsga2)");
    const std::string names = one_of(kObjectiveNames);
    if (!objs->is_array() || objs->size() < 2 || objs->size() > 8) fail(path, "an array of 2 to 8 objective names", *objs);
    for (std::size_t i = 0; i < objs->size(); ++i) {
      const json& v = (*objs)[i];
      std::optional<Objective> found;
      for (const auto& [n, value] : kObjectiveNames)
        if (v.is_string() && v.get<std::string>() == n) found = value;
      if (!found) fail(index_path(path, i), names, v);
      if (std::find(o.objectives.begin(), o.objectives.end(), *found) != o.objectives.end())
        fail(index_path(path, i), "each objective once", v);
      if (*found == Objective::ise && job.platform)  // §9: the orientation has no ISE to add, as for cost.metric
        fail(index_path(path, i), "an objective other than \"ise\" on a platform (itae, iae, rmse, mae add the orientation's)", v);
      const bool tension = *found == Objective::max_tension || *found == Objective::infeasible_fraction;
      if (tension && job.model.frame.actuation != Actuation::cables)
        fail(index_path(path, i), "an objective that exists under ideal actuation (no cables, no tensions)", v);
      o.objectives.push_back(*found);
    }
  } else if (algorithm->multi_objective) {
    throw JobError(r.path("objectives"), "expected 2 or more objectives for \"" + o.algorithm + "\" (e.g. [\"itae\", \"max_tension_rate\"]), found nothing");
  }
  if (algorithm->multi_objective) {
    if (job.problem.function) throw JobError(r.path("algorithm"), "expected a single-objective algorithm for a test function, found \"" + o.algorithm + "\"");
    if (job.cost.constraints.any())
      throw JobError("cost.constraints", "expected no constraints with a multi-objective algorithm (make the quantity an objective instead)");
  }
  if (d.stop.early_stop) {  // issue 26: a bound from the algorithm, a running metric to compare it with
    const std::string path = r.path("early_stop");
    if (algorithm->early_stop == opt::EarlyStopKind::none)
      throw JobError(path, "expected false for \"" + o.algorithm + "\", which supplies no bound to stop a candidate under (" +
                               opt::early_stop_list() + " do), found true");
    if (job.problem.function) throw JobError(path, "expected false for a test function (early stop cuts rollouts), found true");
    if (!EarlyStop::qualifies(job.cost.metric))
      throw JobError(path, std::string("expected false with cost.metric \"") + to_string(job.cost.metric) +
                               "\" (only itae, iae and ise are running sums a partial rollout bounds), found true");
    if (!std::isfinite(metric_bound(job.cost.metric, penalty_limit(job), job.model.simulation.duration)))
      throw JobError(path, "expected false where the metric's ceiling (simulation.divergence_limit, duration) overflows a double, found true");
  }
  if (algorithm->validate)  // the algorithm's own rules (its registry entry), at optimizer.<field>
    if (const auto err = algorithm->validate(o.algorithm_options())) throw JobError(r.path(err->field), err->message);

  // Parameters: names valid for this controller type; bounds by group ("v") or by name ("v2").
  const ControllerInfo& controller = controller_info(job.controller.type);
  const int axes = job.platform ? 6 : 3;  // §9: v1..v6, w1..w6 on a platform
  std::vector<std::string> names = controller.default_parameters(axes);
  if (const json* p = r.get("parameters")) {
    const std::string path = r.path("parameters");
    if (!p->is_array() || p->empty()) fail(path, "a non-empty array of parameter names", *p);
    names.clear();
    std::string valid;
    for (const std::string& n : controller.parameter_names(axes)) valid += (valid.empty() ? "" : ", ") + n;
    for (std::size_t i = 0; i < p->size(); ++i) {
      const json& v = (*p)[i];
      if (!v.is_string() || !find_parameter(controller, v.get<std::string>(), axes).group)
        fail(index_path(path, i), std::string("a parameter of the ") + controller.name + " controller (" + valid + ")", v);
      if (std::find(names.begin(), names.end(), v.get<std::string>()) != names.end())
        fail(index_path(path, i), "each parameter once", v);
      names.push_back(v.get<std::string>());
    }
  }
  o.parameters.clear();
  for (const std::string& n : names) {
    const ParameterRef ref = find_parameter(controller, n, axes);
    o.parameters.push_back(TunedParameter{n, ref.group->lower, ref.group->upper, ref.group, ref.axis});
  }
  if (const json* b = r.get("bounds")) {
    ObjectReader br(*b, r.path("bounds"));
    for (TunedParameter& t : o.parameters) {
      const GainGroup& g = *t.group;
      if (const json* all = br.get(g.name)) std::tie(t.lower, t.upper) = read_interval(*all, br.path(g.name), g);
      if (g.per_axis)
        if (const json* one = br.get(t.name)) std::tie(t.lower, t.upper) = read_interval(*one, br.path(t.name), g);
    }
    br.finish();
  }
  r.finish();
}

void parse_problem(ObjectReader r, ProblemSpec& p) {
  enum class Kind { tuning, function, bbob };
  const Kind kind = r.choice("type", Kind::tuning, {{"tuning", Kind::tuning}, {"function", Kind::function}, {"bbob", Kind::bbob}});
  p.function = kind != Kind::tuning;
  if (!p.function) {
    r.finish();
    return;
  }
  if (kind == Kind::bbob) {  // COCO's suite: its functions, instances and dimensions (optimizer/bbob.hpp)
    BbobSpec& b = p.bbob.emplace();
    b.function = r.integer("function", 1, 1, opt::kBbobFunctions);
    b.instance = r.integer("instance", 1, 1, 1'000'000);
    p.dim = r.integer("dim", 10, 2, opt::kBbobMaxDimension);
    p.lower = -5, p.upper = 5;
    p.shift.assign(p.dim, 0.0);
    r.finish();
    return;
  }
  const json* name = r.get("name");
  const std::string expected = one_of(opt::test_function_names());
  bool found = false;
  for (const auto& [n, f] : opt::test_function_names())
    if (name && name->is_string() && name->get<std::string>() == n) p.name = f, found = true;
  if (!found) fail(r.path("name"), expected, name ? *name : json());
  p.dim = r.integer("dim", 10, 1, 1000);
  std::tie(p.lower, p.upper) = opt::default_bounds(p.name);
  if (const json* b = r.get("bounds")) std::tie(p.lower, p.upper) = read_interval(*b, r.path("bounds"));
  p.shift.assign(p.dim, 0.0);
  if (const json* s = r.get("shift")) {
    if (s->is_number()) p.shift.assign(p.dim, read_number(*s, r.path("shift")));
    else {
      const auto v = read_numbers(*s, r.path("shift"), p.dim, p.dim);
      p.shift = v;
    }
  }
  if (const auto e = opt::shift_error(p.name, p.shift, p.lower, p.upper))
    throw JobError(r.path(e->field.substr(0, 5)) + e->field.substr(5), "expected " + e->message);
  r.finish();
}

}  // namespace

JobDocument parse_job_text(std::string_view text) { return parse_job_document(parse_json_strict(text)); }

JobDocument parse_job_document(const json& document) {
  JobDocument job;
  job.source = document;
  ObjectReader root(document, "");
  if (const json* p = root.get("plant")) {
    std::optional<Platform> platform;
    const FramePreset* preset = parse_plant(ObjectReader(*p, "plant"), job.model.frame, platform);
    if (preset) job.model.trajectory.shape = preset->trajectory;  // the preset's default, unless "trajectory" is given
    if (platform) {
      job.platform.emplace();
      job.platform->platform = *platform;
      if (preset && preset->platform) job.platform->orientation = preset->rotation;
    }
  }
  PlatformSpec* const platform = job.platform ? &*job.platform : nullptr;
  if (const json* t = root.get("trajectory"))
    parse_trajectory(ObjectReader(*t, "trajectory"), job.model.trajectory, platform);
  if (const json* s = root.get("simulation")) parse_simulation(ObjectReader(*s, "simulation"), job.model.simulation);
  if (const json* s = root.get("sensing")) parse_sensing(ObjectReader(*s, "sensing"), job.model.sensing);
  check_field(job.model.sensing.validate(job.model.simulation.control_period), "sensing");
  if (!platform && job.model.sensing.orientation_noise > 0)
    fail("sensing.orientation_noise", "0 without plant.platform (a point has no orientation to measure, model.md §9)",
         json(job.model.sensing.orientation_noise));

  // model.md §5: the default start is on the reference, at rest (§9: at R_d(0), not turning).
  parse_initial_state(root, job);
  if (platform) check_field(platform_model(job).validate(), "");
  else check_start_pose(job, "initial_state.position");  // defaults to P_d(0) when absent

  if (platform) platform->rotation = job.controller;  // §9: the default gains repeated on the rotational axes
  if (const json* c = root.get("controller"))
    parse_controller(ObjectReader(*c, "controller"), job.controller, platform ? &platform->rotation : nullptr);
  bind_controller(job.model, job.controller);

  if (const json* s = root.get("scenarios")) {
    if (!s->is_array() || s->empty()) fail("scenarios", "a non-empty array of scenarios", *s);
    job.scenarios.clear();
    std::set<std::string> names;
    for (std::size_t i = 0; i < s->size(); ++i) {
      job.scenarios.push_back(parse_scenario(ObjectReader((*s)[i], index_path("scenarios", i)), platform != nullptr));
      if (!names.insert(job.scenarios.back().name).second)
        fail(index_path("scenarios", i) + ".name", "a name no other scenario has", json(job.scenarios.back().name));
    }
  }
  parse_cost(root, job);
  if (const json* p = root.get("problem")) parse_problem(ObjectReader(*p, "problem"), job.problem);
  if (const json* c = root.get("checks")) {
    ObjectReader cr(*c, "checks");
    job.checks.workspace = cr.choice("workspace", job.checks.workspace,
                                     {{"error", WorkspaceCheck::error}, {"warn", WorkspaceCheck::warn}, {"off", WorkspaceCheck::off}});
    if (const json* b = cr.get_nullable("force_box")) {
      const Vec3 box = read_vec3(*b, cr.path("force_box"));
      if (!(box.array() >= 0).all()) fail(cr.path("force_box"), "half-widths [bx, by, bz] >= 0 (newtons)", *b);
      job.checks.force_box = box;
    }
    cr.finish();
  }
  if (const json* o = root.get("optimizer")) parse_optimizer(ObjectReader(*o, "optimizer"), job);
  else parse_optimizer(ObjectReader(json::object(), "optimizer"), job);
  root.finish();
  return job;
}


void apply_parameters(const std::vector<TunedParameter>& parameters, std::span<const double> x,
                      ControllerModel& controller, ControllerModel* rotation) {
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    const TunedParameter& p = parameters[i];
    if (p.axis >= 3) *p.group->slot(*rotation, p.axis - 3) = x[i];  // §9: the rotational axes
    else *p.group->slot(controller, p.axis) = x[i];
  }
}

PlatformModel platform_model(const JobDocument& job) {
  const PlatformSpec& p = *job.platform;
  PlatformModel m;
  m.frame = job.model.frame;
  m.platform = p.platform;
  m.trajectory = job.model.trajectory;
  m.orientation = p.orientation;
  m.initial_state.position = job.model.initial_state.position;
  m.initial_state.velocity = job.model.initial_state.velocity;
  m.initial_state.orientation = p.initial_orientation;
  m.initial_state.angular_velocity = p.initial_angular_velocity;
  m.simulation = job.model.simulation;
  m.sensing = job.model.sensing;
  return m;
}

PlatformGains platform_gains(const ControllerModel& controller, const ControllerModel& rotation) {
  ControllerModel r = controller;  // the controller's scalars (Φ, the fuzzy options), rotation's per-axis gains
  for (const GainGroup& g : controller_info(controller.type).groups)
    if (g.per_axis)
      for (int a = 0; a < 3; ++a) *g.slot(r, a) = *g.slot(const_cast<ControllerModel&>(rotation), a);
  PlatformGains out;
  with_control_law(controller.type, [&]<class Law>() {
    for (int slot = 0; slot < Law::slots; ++slot)
      for (int a = 0; a < 6; ++a) out.slots[slot][a] = Law::gain(a < 3 ? controller : r, slot, a % 3);
  });
  return out;
}

}  // namespace cdpr
