#include "server/routes.hpp"

namespace cdpr::server {

const std::vector<Route>& route_table() {
  // method, path, summary, open (no token), body
  static const std::vector<Route> table = {
      {"GET", "/healthz", "Liveness (no token needed)", true, false},
      {"GET", "/metrics", "Prometheus metrics", false, false},
      {"GET", "/openapi.json", "This service's OpenAPI 3.1 document", false, false},
      {"GET", "/", "The dashboard's page (no token needed; the page asks for it)", true, false},
      {"GET", "/assets/{file}", "The dashboard's files", true, false},
      {"POST", "/v1/jobs", "Submit a job (validated fully before it is accepted)", false, true},
      {"GET", "/v1/jobs", "Jobs, newest first, paged", false, false},
      {"GET", "/v1/jobs/{id}", "A job: status, progress, document, result or error", false, false},
      {"DELETE", "/v1/jobs/{id}", "Remove a finished job", false, false},
      {"POST", "/v1/jobs/{id}:cancel", "Cancel a queued or running job", false, false},
      {"GET", "/v1/jobs/{id}/convergence", "The convergence curve so far (JSON or CSV)", false, false},
      {"GET", "/v1/jobs/{id}/events", "Server-Sent Events: progress per iteration, then the status", false, false},
      {"POST", "/v1/simulate", "Simulate a job document synchronously", false, true},
      {"POST", "/v1/workspace", "The frame's wrench-feasible workspace on a grid (JSON, CSV or SVG)", false, true},
      {"GET", "/v1/presets", "The frame presets plant.preset accepts", false, false},
      {"GET", "/v1/ranks", "The processes that evaluate (MPI ranks)", false, false},
  };
  return table;
}

namespace {

// Whether `path` is an instance of `pattern` (literal characters, "{id}", a final "{file}").
bool matches(std::string_view pattern, std::string_view path) {
  std::size_t p = 0, q = 0;
  while (p < pattern.size()) {
    if (pattern[p] != '{') {
      if (q >= path.size() || path[q] != pattern[p]) return false;
      ++p, ++q;
      continue;
    }
    const std::size_t close = pattern.find('}', p);
    const std::string_view name = pattern.substr(p + 1, close - p - 1);
    p = close + 1;
    if (name == "file") return p == pattern.size();  // the rest, whatever it is
    const std::size_t start = q;
    while (q < path.size() && path[q] != '/' && path[q] != ':') ++q;
    if (q == start) return false;
  }
  return q == path.size();
}

}  // namespace

std::string route_pattern(std::string_view path_template) {
  std::string out;
  for (std::size_t p = 0; p < path_template.size();) {
    if (path_template[p] == '{') {
      const std::size_t close = path_template.find('}', p);
      out += path_template.substr(p + 1, close - p - 1) == "file" ? "(.*)" : "([^/:]+)";
      p = close + 1;
    } else {
      out += path_template[p++];
    }
  }
  return out;
}

std::string route_of(std::string_view path) {
  for (const Route& r : route_table())
    if (matches(r.path, path)) return r.path;
  return "(unmatched)";
}

std::string allowed_methods(std::string_view path) {
  std::string out;
  for (const char* method : {"GET", "POST", "DELETE"})  // a fixed order, whatever the table's
    if (find_route(method, path)) out += (out.empty() ? "" : ", ") + std::string(method);
  return out;
}

const Route* find_route(std::string_view method, std::string_view path) {
  for (const Route& r : route_table())
    if (method == r.method && matches(r.path, path)) return &r;
  return nullptr;
}

}  // namespace cdpr::server
