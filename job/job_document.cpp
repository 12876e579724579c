#include "job/job_document.hpp"

#include "optimizer/algorithms.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>

namespace cdpr {

using nlohmann::json;

namespace {

void parse_plant(ObjectReader r, Frame& f) {
  if (const json* a = r.get("anchors")) {
    const std::string path = r.path("anchors");
    if (!a->is_array() || a->size() < 3 || a->size() > static_cast<std::size_t>(kMaxCables))
      fail(path, "an array of 3 to " + std::to_string(kMaxCables) + " anchor positions [x, y, z]", *a);
    f.anchors.clear();
    for (std::size_t i = 0; i < a->size(); ++i) f.anchors.push_back(read_vec3((*a)[i], index_path(path, i)));
  }
  f.mass = r.positive("mass", f.mass);
  f.gravity = r.non_negative("gravity", f.gravity);
  f.actuation = r.choice("actuation", f.actuation, {{"cables", Actuation::cables}, {"ideal", Actuation::ideal}});
  if (const json* t = r.get("tension_limits")) {
    const auto v = read_numbers(*t, r.path("tension_limits"), 2, 2);
    if (v[0] < 0) fail(index_path(r.path("tension_limits"), 0), "T_min >= 0 (a cable only pulls)", (*t)[0]);
    if (v[0] > v[1]) fail(r.path("tension_limits"), "[T_min, T_max] with T_min <= T_max", *t);
    if (!(v[1] > 0)) fail(index_path(r.path("tension_limits"), 1), "T_max > 0", (*t)[1]);
    f.tension_min = v[0];
    f.tension_max = v[1];
  }
  r.finish();

  // W = −Jᵀ has rank ≤ 2 at every pose when the anchors are collinear (every u_i lies in the plane
  // through the line and P), so such a frame cannot hold the EE anywhere.
  Eigen::MatrixXd spread(3, f.cables());
  for (int i = 0; i < f.cables(); ++i) spread.col(i) = f.anchors[i] - f.anchors[0];
  Eigen::FullPivLU<Eigen::MatrixXd> lu(spread);
  lu.setThreshold(1e-9);
  if (lu.rank() < 2)
    throw JobError(r.path("anchors"), "expected anchors that are not collinear (W would be rank-deficient "
                                      "everywhere), found collinear anchors");
}

void parse_trajectory(ObjectReader r, Trajectory& traj) {
  enum class Kind { circle, line, waypoints };
  const Kind kind = r.choice("type", Kind::circle,
                             {{"circle", Kind::circle}, {"line", Kind::line}, {"waypoints", Kind::waypoints}});
  if (kind == Kind::circle) {
    CircleTrajectory c;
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
  r.finish();
}

void parse_simulation(ObjectReader r, SimulationOptions& s) {
  s.duration = r.positive("duration", s.duration);
  s.control_period = r.positive("control_period", s.control_period);
  s.substeps = r.integer("substeps", s.substeps, 1, 1000);
  s.divergence_limit = r.positive("divergence_limit", s.divergence_limit);
  r.finish();
  const double steps = std::round(s.duration / s.control_period);
  if (steps > static_cast<double>(kMaxSteps))
    throw JobError(r.path(), "expected at most " + std::to_string(kMaxSteps) +
                                 " control steps (duration / control_period), found " + describe(json(steps)));
  if (steps < 1)
    throw JobError(r.path(), "expected at least one control step (duration >= control_period / 2), found " +
                                 describe(json(s.duration / s.control_period)));
}

Vec3 positive_vec3(ObjectReader& r, std::string_view key, const Vec3& fallback, bool allow_zero) {
  const Vec3 v = r.vec3(key, fallback);
  for (int i = 0; i < 3; ++i)
    if (allow_zero ? !(v(i) >= 0) : !(v(i) > 0))
      fail(index_path(r.path(key), static_cast<std::size_t>(i)), allow_zero ? "a number >= 0" : "a number > 0",
           json(v(i)));
  return v;
}

std::array<double, kMembership> five(ObjectReader& r, std::string_view key, const std::array<double, kMembership>& d) {
  const json* v = r.get(key);
  if (!v) return d;
  const auto x = read_numbers(*v, r.path(key), kMembership, kMembership);
  std::array<double, kMembership> out{};
  std::copy(x.begin(), x.end(), out.begin());
  return out;
}

void parse_fuzzy(ObjectReader r, FuzzyOptions& f) {
  f.centers = five(r, "centers", f.centers);
  for (int j = 1; j < kMembership; ++j)
    if (!(f.centers[j] > f.centers[j - 1]))
      fail(r.path("centers"), "5 strictly increasing membership centres (NL < NS < Z < PS < PL)",
           json(std::vector<double>(f.centers.begin(), f.centers.end())));
  f.width = r.positive("width", f.width);
  f.output_centers = five(r, "output_centers", f.output_centers);
  f.input_scale = r.positive("input_scale", f.input_scale);
  f.adaptation_rate = r.non_negative("adaptation_rate", f.adaptation_rate);
  r.finish();
}

void parse_controller(ObjectReader r, ControllerModel& c) {
  c.type = r.choice("type", c.type,
                    {{"synergetic", ControllerType::synergetic},
                     {"afsc", ControllerType::afsc},
                     {"afsmc", ControllerType::afsmc},
                     {"pd", ControllerType::pd}});
  c.gain_convention = r.choice("gain_convention", c.gain_convention,
                               {{"rate", GainConvention::rate}, {"time_constant", GainConvention::time_constant}});
  c.v = positive_vec3(r, "v", c.v, false);
  c.w = positive_vec3(r, "w", c.w, false);
  if (const json* f = r.get("fuzzy")) parse_fuzzy(ObjectReader(*f, r.path("fuzzy")), c.fuzzy);
  if (const json* s = r.get("sliding")) {
    ObjectReader sr(*s, r.path("sliding"));
    c.sliding.lambda = positive_vec3(sr, "lambda", c.sliding.lambda, false);
    c.sliding.reaching_gain = positive_vec3(sr, "reaching_gain", c.sliding.reaching_gain, true);
    c.sliding.switching_gain = positive_vec3(sr, "switching_gain", c.sliding.switching_gain, true);
    c.sliding.boundary_layer = sr.positive("boundary_layer", c.sliding.boundary_layer);
    sr.finish();
  }
  if (const json* p = r.get("pd")) {
    ObjectReader pr(*p, r.path("pd"));
    c.pd.kp = positive_vec3(pr, "kp", c.pd.kp, true);
    c.pd.kd = positive_vec3(pr, "kd", c.pd.kd, true);
    pr.finish();
  }
  r.finish();
}

Scenario parse_scenario(ObjectReader r) {
  Scenario s;
  s.name = r.string("name", s.name);
  if (s.name.empty()) fail(r.path("name"), "a non-empty name", json(s.name));
  s.mass_scale = r.positive("mass_scale", s.mass_scale);
  if (const json* d = r.get("disturbance")) {
    ObjectReader dr(*d, r.path("disturbance"));
    enum class Kind { sinusoid };
    dr.choice("type", Kind::sinusoid, {{"sinusoid", Kind::sinusoid}});
    s.disturbed = true;
    s.disturbance.amplitude = dr.vec3("amplitude", s.disturbance.amplitude);
    s.disturbance.frequency = dr.number("frequency", s.disturbance.frequency);
    s.disturbance.phase = dr.number("phase", s.disturbance.phase);
    dr.finish();
  }
  r.finish();
  return s;
}

// Point-in-convex-hull test of the anchors' horizontal projection (boundary counts inside).
bool inside_horizontal_hull(const std::vector<Vec3>& anchors, const Vec3& p) {
  using P2 = Eigen::Vector2d;
  std::vector<P2> pts;
  for (const Vec3& a : anchors) pts.emplace_back(a.x(), a.y());
  std::sort(pts.begin(), pts.end(), [](const P2& a, const P2& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  auto cross = [](const P2& o, const P2& a, const P2& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<P2> hull(2 * pts.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {  // Andrew's monotone chain
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  hull.resize(k - 1);
  const P2 q(p.x(), p.y());
  const double eps = 1e-9;
  if (hull.size() < 3) return false;  // zero horizontal area: no pose holds the EE sideways
  for (std::size_t i = 0; i < hull.size(); ++i)
    if (cross(hull[i], hull[(i + 1) % hull.size()], q) < -eps) return false;
  return true;
}

void check_start_pose(const JobDocument& job, const std::string& path) {
  const Frame& f = job.model.frame;
  const Vec3& p = job.model.initial_state.position;
  double lowest = f.anchors[0].z();
  for (const Vec3& a : f.anchors) lowest = std::min(lowest, a.z());
  const json found = json::array({p.x(), p.y(), p.z()});
  if (!(p.z() < lowest))
    fail(path, "a start position below the anchors' lowest height z = " + describe(json(lowest)), found);
  if (!inside_horizontal_hull(f.anchors, p))
    fail(path, "a start position inside the horizontal convex hull of the anchors", found);
  CableGeometry g;
  cable_geometry(f, p, g);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(Eigen::MatrixXd(g.structure));
  lu.setThreshold(1e-9);
  if (lu.rank() < 3) fail(path, "a start position where W has rank 3 (the cables span every direction)", found);
}


// A tunable controller parameter: its group (the key of optimizer.bounds), default bounds, the
// controller types it acts on, and where it lives in the ControllerModel.
struct ParameterInfo {
  const char* group;
  int axis;  // 0..2 for per-axis gains, -1 for scalars
  double lower, upper;
  bool zero_allowed;  // the value's own rule (parse_controller): >= 0 if true, else > 0; bounds obey it too
  std::vector<ControllerType> types;
  double* (*slot)(ControllerModel&, int axis);
};

const std::vector<std::pair<std::string, ParameterInfo>>& parameter_registry() {
  using T = ControllerType;
  static const std::vector<std::pair<std::string, ParameterInfo>> registry = [] {
    std::vector<std::pair<std::string, ParameterInfo>> r;
    auto per_axis = [&r](const char* group, double lo, double hi, bool zero, std::vector<T> types,
                         double* (*slot)(ControllerModel&, int)) {
      for (int a = 0; a < 3; ++a)
        r.push_back({std::string(group) + std::to_string(a + 1), {group, a, lo, hi, zero, types, slot}});
    };
    per_axis("v", 0.1, 100, false, {T::synergetic, T::afsc}, [](ControllerModel& c, int a) { return &c.v(a); });
    per_axis("w", 0.1, 100, false, {T::synergetic, T::afsc}, [](ControllerModel& c, int a) { return &c.w(a); });
    r.push_back({"adaptation_rate", {"adaptation_rate", -1, 0, 1e5, true, {T::afsc, T::afsmc},
                                     [](ControllerModel& c, int) { return &c.fuzzy.adaptation_rate; }}});
    per_axis("lambda", 0.1, 100, false, {T::afsmc}, [](ControllerModel& c, int a) { return &c.sliding.lambda(a); });
    per_axis("reaching_gain", 0, 100, true, {T::afsmc}, [](ControllerModel& c, int a) { return &c.sliding.reaching_gain(a); });
    per_axis("switching_gain", 0, 10, true, {T::afsmc}, [](ControllerModel& c, int a) { return &c.sliding.switching_gain(a); });
    r.push_back({"boundary_layer", {"boundary_layer", -1, 1e-3, 1, false, {T::afsmc},
                                    [](ControllerModel& c, int) { return &c.sliding.boundary_layer; }}});
    per_axis("kp", 0, 20000, true, {T::pd}, [](ControllerModel& c, int a) { return &c.pd.kp(a); });
    per_axis("kd", 0, 2000, true, {T::pd}, [](ControllerModel& c, int a) { return &c.pd.kd(a); });
    return r;
  }();
  return registry;
}

const ParameterInfo* find_parameter(const std::string& name) {
  for (const auto& [n, info] : parameter_registry())
    if (n == name) return &info;
  return nullptr;
}

const char* type_name(ControllerType t) {
  switch (t) {
    case ControllerType::synergetic: return "synergetic";
    case ControllerType::afsc: return "afsc";
    case ControllerType::afsmc: return "afsmc";
    case ControllerType::pd: return "pd";
  }
  return "afsc";
}

std::pair<double, double> read_interval(const json& v, const std::string& path) {
  const auto b = read_numbers(v, path, 2, 2);
  if (!(b[0] < b[1])) fail(path, "[lower, upper] with lower < upper", v);
  return {b[0], b[1]};
}

// [lower, upper] of a tuned parameter: lower < upper, and every value in it one the parameter may
// take (the optimizer reaches the bounds: Φ = 0 would divide by zero).
std::pair<double, double> read_interval(const json& v, const std::string& path, const ParameterInfo& info) {
  const auto b = read_interval(v, path);
  if (info.zero_allowed ? !(b.first >= 0) : !(b.first > 0))
    fail(path, std::string("[lower, upper] with lower ") + (info.zero_allowed ? ">= 0" : "> 0") + ", as the value of " +
                   info.group + " must be",
         v);
  return b;
}

void parse_optimizer(ObjectReader r, JobDocument& job) {
  OptimizerSpec& o = job.optimizer;
  if (const json* a = r.get("algorithm")) {
    const auto& names = opt::algorithm_names();
    std::string expected;
    for (const auto& n : names) expected += (expected.empty() ? "one of \"" : ", \"") + n + "\"";
    if (!a->is_string() || std::find(names.begin(), names.end(), a->get<std::string>()) == names.end())
      fail(r.path("algorithm"), expected, *a);
    o.algorithm = a->get<std::string>();
  }
  opt::DragonflyOptions& d = o.dragonfly;
  d.population = r.integer("population", d.population, 2, 1'000'000);
  d.iterations = r.integer("iterations", d.iterations, 1, 100'000'000);
  if (const json* seed = r.get("seed")) {
    if (!seed->is_number_integer() || (seed->is_number_integer() && !seed->is_number_unsigned() && seed->get<long long>() < 0))
      fail(r.path("seed"), "an integer >= 0", *seed);
    d.seed = seed->get<std::uint64_t>();
  }
  d.variant = r.choice("variant", d.variant,
                       {{"standard", opt::DragonflyVariant::standard},
                        {"reference-code", opt::DragonflyVariant::reference_code}});
  if (const json* m = r.get("max_evaluations")) {
    if (!m->is_number_integer() || m->get<long long>() < 1) fail(r.path("max_evaluations"), "an integer >= 1 or null", *m);
    d.stop.max_evaluations = m->get<long long>();
  }
  if (const json* t = r.get("target_cost")) d.stop.target_cost = read_number(*t, r.path("target_cost"));
  if (const json* m = r.get("max_seconds")) {
    d.stop.max_seconds = read_number(*m, r.path("max_seconds"));
    if (!(*d.stop.max_seconds > 0)) fail(r.path("max_seconds"), "a number > 0 or null", *m);
  }
  o.threads = r.integer("threads", o.threads, 0, 1024);

  // Parameters: names valid for this controller type; bounds by group ("v") or by name ("v2").
  std::vector<std::string> names = default_parameters(job.controller.type);
  if (const json* p = r.get("parameters")) {
    const std::string path = r.path("parameters");
    if (!p->is_array() || p->empty()) fail(path, "a non-empty array of parameter names", *p);
    names.clear();
    std::string valid;
    for (const auto& [n, info] : parameter_registry())
      if (std::find(info.types.begin(), info.types.end(), job.controller.type) != info.types.end())
        valid += (valid.empty() ? "" : ", ") + n;
    for (std::size_t i = 0; i < p->size(); ++i) {
      const json& v = (*p)[i];
      const ParameterInfo* info = v.is_string() ? find_parameter(v.get<std::string>()) : nullptr;
      if (!info || std::find(info->types.begin(), info->types.end(), job.controller.type) == info->types.end())
        fail(index_path(path, i), std::string("a parameter of the ") + type_name(job.controller.type) +
                                      " controller (" + valid + ")", v);
      if (std::find(names.begin(), names.end(), v.get<std::string>()) != names.end())
        fail(index_path(path, i), "each parameter once", v);
      names.push_back(v.get<std::string>());
    }
  }
  o.parameters.clear();
  for (const std::string& n : names) {
    const ParameterInfo* info = find_parameter(n);
    o.parameters.push_back(TunedParameter{n, info->lower, info->upper});
  }
  if (const json* b = r.get("bounds")) {
    ObjectReader br(*b, r.path("bounds"));
    for (TunedParameter& t : o.parameters) {
      const ParameterInfo* info = find_parameter(t.name);
      if (const json* g = br.get(info->group)) std::tie(t.lower, t.upper) = read_interval(*g, br.path(info->group), *info);
      if (info->axis >= 0)
        if (const json* one = br.get(t.name)) std::tie(t.lower, t.upper) = read_interval(*one, br.path(t.name), *info);
    }
    br.finish();
  }
  r.finish();
}

void parse_problem(ObjectReader r, ProblemSpec& p) {
  enum class Kind { tuning, function };
  p.function = r.choice("type", Kind::tuning, {{"tuning", Kind::tuning}, {"function", Kind::function}}) == Kind::function;
  if (!p.function) {
    r.finish();
    return;
  }
  const json* name = r.get("name");
  std::string expected;
  for (const auto& [n, f] : opt::test_function_names()) expected += (expected.empty() ? "one of \"" : ", \"") + n + "\"";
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
  r.finish();
}

}  // namespace

JobDocument parse_job_text(std::string_view text) { return parse_job_document(parse_json_strict(text)); }

JobDocument parse_job_document(const json& document) {
  JobDocument job;
  job.source = document;
  ObjectReader root(document, "");
  if (const json* p = root.get("plant")) parse_plant(ObjectReader(*p, "plant"), job.model.frame);
  if (const json* t = root.get("trajectory")) parse_trajectory(ObjectReader(*t, "trajectory"), job.model.trajectory);
  if (const json* s = root.get("simulation")) parse_simulation(ObjectReader(*s, "simulation"), job.model.simulation);

  // model.md §5: the default start is on the reference, at rest.
  job.model.initial_state.position = job.model.trajectory.at(0.0).position;
  job.model.initial_state.velocity = Vec3::Zero();
  if (const json* i = root.get("initial_state")) {
    ObjectReader ir(*i, "initial_state");
    job.model.initial_state.position = ir.vec3("position", job.model.initial_state.position);
    job.model.initial_state.velocity = ir.vec3("velocity", job.model.initial_state.velocity);
    ir.finish();
  }
  check_start_pose(job, "initial_state.position");  // defaults to P_d(0) when absent

  if (const json* c = root.get("controller")) parse_controller(ObjectReader(*c, "controller"), job.controller);
  bind_controller(job.model, job.controller);

  if (const json* s = root.get("scenarios")) {
    if (!s->is_array() || s->empty()) fail("scenarios", "a non-empty array of scenarios", *s);
    job.scenarios.clear();
    std::set<std::string> names;
    for (std::size_t i = 0; i < s->size(); ++i) {
      job.scenarios.push_back(parse_scenario(ObjectReader((*s)[i], index_path("scenarios", i))));
      if (!names.insert(job.scenarios.back().name).second)
        fail(index_path("scenarios", i) + ".name", "a name no other scenario has", json(job.scenarios.back().name));
    }
  }
  if (const json* c = root.get("cost")) {
    ObjectReader cr(*c, "cost");
    job.cost.metric = cr.choice("metric", job.cost.metric,
                                {{"itae", Metric::itae}, {"iae", Metric::iae}, {"ise", Metric::ise},
                                 {"rmse", Metric::rmse}, {"mae", Metric::mae}});
    job.cost.aggregate = cr.choice("aggregate", job.cost.aggregate, {{"mean", Aggregate::mean}, {"max", Aggregate::max}});
    cr.finish();
  }
  if (const json* p = root.get("problem")) parse_problem(ObjectReader(*p, "problem"), job.problem);
  if (const json* o = root.get("optimizer")) parse_optimizer(ObjectReader(*o, "optimizer"), job);
  else parse_optimizer(ObjectReader(json::object(), "optimizer"), job);
  root.finish();
  return job;
}


std::vector<std::string> default_parameters(ControllerType type) {
  switch (type) {
    case ControllerType::afsmc:
      return {"lambda1", "lambda2", "lambda3", "reaching_gain1", "reaching_gain2", "reaching_gain3"};
    case ControllerType::pd: return {"kp1", "kp2", "kp3", "kd1", "kd2", "kd3"};
    default: return {"v1", "v2", "v3", "w1", "w2", "w3"};
  }
}

void apply_parameters(const std::vector<TunedParameter>& parameters, std::span<const double> x,
                      ControllerModel& controller) {
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    const ParameterInfo* info = find_parameter(parameters[i].name);
    *info->slot(controller, info->axis) = x[i];
  }
}

}  // namespace cdpr
