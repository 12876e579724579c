#include "job/checkpoint.hpp"

#include <bit>
#include <cstdio>
#include <cstdlib>

#include "job/json_reader.hpp"

namespace cdpr {

using nlohmann::json;

namespace {

std::string bits(double v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(std::bit_cast<std::uint64_t>(v)));
  return b;
}

double unbits(const json& s) {
  if (!s.is_string() || s.get_ref<const std::string&>().size() != 16) throw JobError("checkpoint", "expected 16 hex digits");
  return std::bit_cast<double>(static_cast<std::uint64_t>(std::strtoull(s.get_ref<const std::string&>().c_str(), nullptr, 16)));
}

json vec(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(bits(x));
  return a;
}

std::vector<double> unvec(const json& a) {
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
          {"convergence", curve},    {"elapsed_s", bits(s.elapsed_s)}};
}

opt::DragonflyState checkpoint_from_json(const json& j) {
  try {
    opt::DragonflyState s;
    s.iteration = j.at("iteration").get<int>();
    s.evaluations = j.at("evaluations").get<long long>();
    s.positions = unvec(j.at("positions"));
    s.steps = unvec(j.at("steps"));
    s.food = unvec(j.at("food"));
    s.food_cost = unbits(j.at("food_cost"));
    s.enemy = unvec(j.at("enemy"));
    s.enemy_cost = unbits(j.at("enemy_cost"));
    const auto& rng = j.at("random");
    if (rng.size() != s.random.size()) throw JobError("checkpoint", "expected 4 random words");
    for (std::size_t i = 0; i < s.random.size(); ++i) s.random[i] = std::stoull(rng[i].get<std::string>());
    s.stale_neighbours = unvec(j.at("stale_neighbours"));
    s.first_stale_iteration = j.at("first_stale_iteration").get<int>();
    for (const auto& p : j.at("convergence"))
      s.convergence.push_back({p.at(0).get<int>(), p.at(1).get<long long>(), unbits(p.at(2)), unbits(p.at(3))});
    s.elapsed_s = unbits(j.at("elapsed_s"));
    return s;
  } catch (const json::exception& e) {
    throw JobError("checkpoint", std::string("unreadable: ") + e.what());
  } catch (const std::invalid_argument&) {
    throw JobError("checkpoint", "unreadable random state");
  }
}

}  // namespace cdpr
