#include "job/checkpoint.hpp"

#include <bit>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <limits>

#include "job/json_reader.hpp"

namespace cdpr {

using nlohmann::json;

namespace {

std::string bits(double v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(std::bit_cast<std::uint64_t>(v)));
  return b;
}

// Every character a digit of `base` and the value within 64 bits; else JobError. (strtoull alone
// would stop at the first other character, skip spaces, accept a sign and saturate: a damaged
// checkpoint must be refused, not read as something else. Found by tests/fuzz/fuzz_checkpoint.)
std::uint64_t word(const json& s, int base, std::size_t max_digits, const char* what) {
  if (!s.is_string()) throw JobError("checkpoint", std::string("expected ") + what);
  const std::string& t = s.get_ref<const std::string&>();
  if (t.empty() || t.size() > max_digits) throw JobError("checkpoint", std::string("expected ") + what);
  std::uint64_t v = 0;
  for (char c : t) {
    const int d = c >= '0' && c <= '9' ? c - '0' : (base == 16 && c >= 'a' && c <= 'f') ? c - 'a' + 10 : -1;
    if (d < 0 || v > (UINT64_MAX - static_cast<std::uint64_t>(d)) / static_cast<std::uint64_t>(base))
      throw JobError("checkpoint", std::string("expected ") + what);
    v = v * static_cast<std::uint64_t>(base) + static_cast<std::uint64_t>(d);
  }
  return v;
}

double unbits(const json& s) {
  if (!s.is_string() || s.get_ref<const std::string&>().size() != 16) throw JobError("checkpoint", "expected 16 hex digits");
  return std::bit_cast<double>(word(s, 16, 16, "16 hex digits"));
}

// An integer of type T, exactly (nlohmann's get<int>() of 1e20 would be an out-of-range conversion).
template <class T>
T whole(const json& v, const char* name) {
  if (!v.is_number_integer()) throw JobError("checkpoint", std::string("expected an integer ") + name);
  if (v.is_number_unsigned() ? v.get<std::uint64_t>() > static_cast<std::uint64_t>(std::numeric_limits<T>::max())
                             : (v.get<std::int64_t>() < 0 || v.get<std::int64_t>() > std::numeric_limits<T>::max()))
    throw JobError("checkpoint", std::string("expected an integer ") + name + " in range");
  return static_cast<T>(v.get<std::int64_t>());
}

json vec(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(bits(x));
  return a;
}

std::vector<double> unvec(const json& a) {
  if (!a.is_array()) throw JobError("checkpoint", "expected an array of 16-hex-digit words");
  std::vector<double> v;
  for (const auto& x : a) v.push_back(unbits(x));
  return v;
}

}  // namespace

json checkpoint_json(const opt::DragonflyState& s) {
  json curve = json::array();
  for (const auto& p : s.convergence) curve.push_back({p.iteration, p.evaluations, bits(p.best_cost), bits(p.elapsed_s)});
  json rng = json::array();
  for (auto w : s.random) rng.push_back(std::to_string(w));
  return {{"iteration", s.iteration}, {"evaluations", s.evaluations}, {"positions", vec(s.positions)},
          {"steps", vec(s.steps)},   {"food", vec(s.food)},           {"food_cost", bits(s.food_cost)},
          {"enemy", vec(s.enemy)},   {"enemy_cost", bits(s.enemy_cost)}, {"random", rng},
          {"stale_neighbours", vec(s.stale_neighbours)}, {"first_stale_iteration", s.first_stale_iteration},
          {"convergence", curve},    {"elapsed_s", bits(s.elapsed_s)}, {"early_stopped", s.early_stopped}};
}

opt::DragonflyState checkpoint_from_json(const json& j) {
  try {
    opt::DragonflyState s;
    if (!j.is_object()) throw JobError("checkpoint", "expected an object");
    s.iteration = whole<int>(j.at("iteration"), "iteration");
    s.evaluations = whole<long long>(j.at("evaluations"), "evaluations");
    s.positions = unvec(j.at("positions"));
    s.steps = unvec(j.at("steps"));
    s.food = unvec(j.at("food"));
    s.food_cost = unbits(j.at("food_cost"));
    s.enemy = unvec(j.at("enemy"));
    s.enemy_cost = unbits(j.at("enemy_cost"));
    const auto& rng = j.at("random");
    if (!rng.is_array() || rng.size() != s.random.size()) throw JobError("checkpoint", "expected 4 random words");
    for (std::size_t i = 0; i < s.random.size(); ++i) s.random[i] = word(rng[i], 10, 20, "a decimal random word");
    s.stale_neighbours = unvec(j.at("stale_neighbours"));
    s.first_stale_iteration = whole<int>(j.at("first_stale_iteration"), "first_stale_iteration");
    const json& curve = j.at("convergence");
    if (!curve.is_array()) throw JobError("checkpoint", "expected the convergence array");
    for (const auto& p : curve) {
      if (!p.is_array() || p.size() != 4) throw JobError("checkpoint", "expected convergence points of 4 values");
      s.convergence.push_back({whole<int>(p[0], "iteration"), whole<long long>(p[1], "evaluations"), unbits(p[2]), unbits(p[3])});
    }
    s.elapsed_s = unbits(j.at("elapsed_s"));
    if (j.contains("early_stopped")) s.early_stopped = whole<long long>(j.at("early_stopped"), "early_stopped");  // (older checkpoints: 0)
    return s;
  } catch (const json::exception& e) {
    throw JobError("checkpoint", std::string("unreadable: ") + e.what());
  }
}

json state_json(const opt::AlgorithmState& state) {
  return std::visit([](const auto& s) { return checkpoint_json(s); }, state);
}

opt::AlgorithmState state_from_json(const json& j) { return checkpoint_from_json(j); }

}  // namespace cdpr
