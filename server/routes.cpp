#include "server/routes.hpp"

#include "server/service.hpp"

namespace cdpr::server {

const std::vector<Route>& route_table() {
  // method, path, summary, open (no token), body, handler, error codes (besides 401 on a route that
  // needs the token and 413 on one that reads a body: OpenAPI adds those), OpenAPI operation.
  static const std::vector<Route> table = {
      {"GET", "/healthz", "Liveness (no token needed)", true, false, &Service::healthz, "",
       R"J({"responses": {"200": {"description": "up", "content": {"application/json": {"schema": {"type": "object", "properties": {"status": {"const": "ok"}}}}}}}})J"},
      {"GET", "/metrics", "Prometheus metrics: jobs by status, evaluations and rollouts, rollouts/s of running jobs, requests by route and code",
       false, false, &Service::metrics, "",
       R"J({"responses": {"200": {"description": "Prometheus text format", "content": {"text/plain": {"schema": {"type": "string"}}}}}})J"},
      {"GET", "/openapi.json", "This document: the service's OpenAPI 3.1 description", false, false, &Service::openapi, "",
       R"J({"responses": {"200": {"description": "OpenAPI 3.1", "content": {"application/json": {"schema": {"type": "object"}}}}}})J"},
      {"GET", "/", "The dashboard's page (no token needed; the page asks for it)", true, false, &Service::dashboard_page, "",
       R"J({"responses": {"200": {"description": "The page", "content": {"text/html": {"schema": {"type": "string"}}}},
                          "304": {"description": "Not modified (If-None-Match)"}}})J"},
      {"GET", "/assets/{file}", "The dashboard's files (no token needed)", true, false, &Service::dashboard_file, "404",
       R"J({"responses": {"200": {"description": "The file", "content": {"application/javascript": {"schema": {"type": "string"}},
                                                                         "text/css": {"schema": {"type": "string"}}}},
                          "304": {"description": "Not modified (If-None-Match)"}}})J"},
      {"POST", "/v1/jobs", "Submit a job (validated fully before it is accepted)", false, true, &Service::submit_job, "400 409",
       R"J({"parameters": [{"name": "Idempotency-Key", "in": "header", "required": false, "schema": {"type": "string"},
                            "description": "Same key and body: the same job (200). Same key, other body: 409."}],
            "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/JobRequest"}}}},
            "responses": {
              "202": {"description": "Accepted; Location: /v1/jobs/{id}", "headers": {"Location": {"schema": {"type": "string"}}},
                      "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Job"}}}},
              "200": {"description": "The job an earlier request with this Idempotency-Key created",
                      "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Job"}}}},
              "429": {"description": "Queue full; Retry-After says when to try again", "headers": {"Retry-After": {"schema": {"type": "integer"}}},
                      "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}}}})J"},
      {"GET", "/v1/jobs", "List jobs, newest first, paged", false, false, &Service::list_jobs, "400",
       R"J({"parameters": [{"name": "status", "in": "query", "schema": {"$ref": "#/components/schemas/Status"}},
                           {"name": "page_size", "in": "query", "schema": {"type": "integer", "minimum": 1, "maximum": 1000, "default": 20}},
                           {"name": "page_token", "in": "query", "schema": {"type": "string"}, "description": "opaque; from a next link"}],
            "responses": {"200": {"description": "A page", "content": {"application/json": {"schema": {"type": "object", "required": ["jobs"],
                            "properties": {"jobs": {"type": "array", "items": {"$ref": "#/components/schemas/Job"}}, "next": {"type": "string"}}}}}}}})J"},
      {"GET", "/v1/jobs/{id}", "A job: status, progress, document, result or error; Retry-After while not finished", false, false,
       &Service::get_job, "404",
       R"J({"responses": {"200": {"description": "The job", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Job"}}}}}})J"},
      {"DELETE", "/v1/jobs/{id}", "Remove a finished job", false, false, &Service::delete_job, "404 409",
       R"J({"responses": {"204": {"description": "Removed"}}})J"},
      {"POST", "/v1/jobs/{id}:cancel", "Cancel a queued or running job; takes effect within one iteration", false, false,
       &Service::cancel_job, "404 409",
       R"J({"responses": {"200": {"description": "The job", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Job"}}}}}})J"},
      {"GET", "/v1/jobs/{id}/convergence", "The convergence curve so far (JSON, or CSV with Accept: text/csv)", false, false,
       &Service::job_convergence, "404",
       R"J({"responses": {"200": {"description": "Points", "content": {
              "application/json": {"schema": {"type": "object", "properties": {"id": {"type": "string"}, "status": {"$ref": "#/components/schemas/Status"},
                                   "points": {"type": "array", "items": {"$ref": "#/components/schemas/Point"}}}}},
              "text/csv": {"schema": {"type": "string"}}}}}})J"},
      {"GET", "/v1/jobs/{id}/candidates", "Every candidate an optimize job evaluated (its first --max-candidates, then those that "
       "improved the best cost), in evaluation order, a page at a time (JSON, or CSV with Accept: text/csv and a Link to the next page)",
       false, false, &Service::job_candidates, "400 404",
       R"J({"parameters": [{"name": "after", "in": "query", "schema": {"type": "integer", "minimum": 0, "default": 0}, "description": "the next_after of the page before (0: from the first)"},
                           {"name": "page_size", "in": "query", "schema": {"type": "integer", "minimum": 1, "maximum": 100000, "default": 1000}}],
            "responses": {"200": {"description": "A page", "content": {
              "application/json": {"schema": {"type": "object", "required": ["id", "status", "kind", "parameters", "candidates", "stored", "next_after"], "properties": {
                "id": {"type": "string"}, "status": {"$ref": "#/components/schemas/Status"}, "kind": {"enum": ["optimize", "compare"]},
                "parameters": {"type": "array", "items": {"type": "object", "properties": {"name": {"type": "string"}, "lower": {"type": "number"}, "upper": {"type": "number"}}}},
                "stored": {"type": "integer"}, "evaluations": {"type": "integer"}, "next_after": {"type": ["integer", "null"]},
                "candidates": {"type": "array", "items": {"type": "object", "properties": {"evaluation": {"type": "integer"}, "iteration": {"type": "integer"},
                  "cost": {"type": ["number", "null"]}, "x": {"type": "array", "items": {"type": "number"}}, "corrupt": {"type": "boolean"},
                  "run": {"type": "object", "description": "compare jobs: the run (index, algorithm, seed); evaluation is counted in it",
                          "properties": {"index": {"type": "integer"}, "algorithm": {"type": "string"}, "seed": {"type": "integer"}}}}}}}}},
              "text/csv": {"schema": {"type": "string"}}}}}})J"},
      {"GET", "/v1/jobs/{id}/candidates/{evaluation}", "One candidate of an optimize job with its metrics: the rollouts of its "
       "gains run again (deterministic: the same bits the run saw; at the best, the result's metrics), at most --max-simulate-steps",
       false, false, &Service::job_candidate, "400 404",
       R"J({"responses": {"200": {"description": "The candidate", "content": {"application/json": {"schema": {"type": "object",
              "required": ["evaluation", "iteration", "cost", "x", "controller", "metrics"]}}}}}})J"},
      {"GET", "/v1/jobs/{id}/events", "Server-Sent Events: one progress event per iteration (id = iteration), a final status event, then the stream ends",
       false, false, &Service::job_events, "400 404",
       R"J({"parameters": [{"name": "Last-Event-ID", "in": "header", "schema": {"type": "integer"}, "description": "resume after this iteration"}],
            "responses": {"200": {"description": "text/event-stream", "content": {"text/event-stream": {"schema": {"type": "string"}}}},
                          "503": {"description": "Too many open streams (--max-streams); Retry-After says when to try again",
                                  "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}}}})J"},
      {"POST", "/v1/simulate", "Synchronous simulation of a document's gains (at most 1e6 steps); \"series\": true adds the time series",
       false, true, &Service::simulate, "400",
       R"J({"requestBody": {"required": true, "content": {"application/json": {"schema": {"allOf": [{"$ref": "#/components/schemas/JobDocument"},
                            {"type": "object", "properties": {"series": {"type": "boolean"}}}]}}}},
            "responses": {"200": {"description": "Metrics per scenario", "content": {"application/json": {"schema": {"type": "object", "required": ["scenarios"],
                            "properties": {"scenarios": {"type": "array", "items": {"type": "object"}}, "series": {"type": "object"}}}}}}}})J"},
      {"POST", "/v1/workspace", "The wrench-feasible workspace of the document's frame for its required forces (cdpr-tune workspace): "
       "capacity margins on a grid over the frame's bounding box; Accept: text/csv for the grid as CSV, image/svg+xml for horizontal "
       "slices with the anchors and the trajectory", false, true, &Service::workspace, "400",
       R"J({"requestBody": {"required": true, "content": {"application/json": {"schema": {"allOf": [{"$ref": "#/components/schemas/JobDocument"},
              {"type": "object", "properties": {
                "grid": {"type": "number", "exclusiveMinimum": 0, "description": "grid step [m]; default 0.1 for a point mass, 0.5 for a rigid platform (model.md §9)"},
                "slices": {"type": "array", "items": {"type": "number"}, "maxItems": 12, "description": "heights of the SVG's slices [m]"}}}]}}}},
            "responses": {"200": {"description": "The map", "content": {
                            "application/json": {"schema": {"type": "object", "required": ["grid", "feasible_fraction", "margins", "checks"]}},
                            "text/csv": {"schema": {"type": "string"}}, "image/svg+xml": {"schema": {"type": "string"}}}}}})J"},
      {"GET", "/v1/presets", "The frame presets plant.preset accepts, each with the plant fields and the default trajectory it stands "
       "for (cdpr-tune presets); a rigid platform's with plant.platform and trajectory.rotation", false, false, &Service::presets, "",
       R"J({"responses": {"200": {"description": "Presets", "content": {"application/json": {"schema": {"type": "object", "required": ["presets"],
              "properties": {"presets": {"type": "array", "items": {"type": "object", "required": ["name", "description", "plant", "trajectory"]}}}}}}}}})J"},
      {"GET", "/v1/ranks", "The processes that evaluate: rank 0 (this one) and, under mpirun, every other rank, with the term evaluations "
       "and seconds each has done, the requests and bytes to and from it, and whether it still answers (a lost rank says why)",
       false, false, &Service::ranks, "",
       R"J({"responses": {"200": {"description": "Ranks", "content": {"application/json": {"schema": {"type": "object", "required": ["ranks"],
              "properties": {"ranks": {"type": "array", "items": {"type": "object", "required": ["rank", "threads", "term_evaluations", "evaluation_s"]}}}}}}}}})J"},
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

std::vector<std::string> path_parameters(std::string_view path_template) {
  std::vector<std::string> names;
  for (std::size_t p = path_template.find('{'); p != std::string_view::npos; p = path_template.find('{', p + 1))
    names.emplace_back(path_template.substr(p + 1, path_template.find('}', p) - p - 1));
  return names;
}

const Route* find_route(std::string_view method, std::string_view path) {
  for (const Route& r : route_table())
    if (method == r.method && matches(r.path, path)) return &r;
  return nullptr;
}

}  // namespace cdpr::server
