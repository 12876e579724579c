#include "server/service.hpp"

#include <nlohmann/json.hpp>

#include <cctype>
#include <sstream>

#include "optimizer/algorithms.hpp"
#include "server/routes.hpp"

namespace cdpr::server {

namespace {

// Everything but the paths, which come from the route table (routes.cpp).
std::string frame_document() {
  std::string text = R"JSON({
  "openapi": "3.1.0",
  "info": {"title": "cdpr-tune", "version": "0.1.0",
           "description": "Tuning jobs for cable-driven parallel robot controllers: submit, follow, cancel, compare. Long-running operations in the style of Google AIP-151."},
  "servers": [{"url": "http://127.0.0.1:8080"}],
  "security": [{"bearer": []}, {}],
  "components": {
    "securitySchemes": {"bearer": {"type": "http", "scheme": "bearer", "description": "Required on every route but the open ones (/healthz, the dashboard's page and files) when the service runs with --token-file"}},
    "parameters": {"Id": {"name": "id", "in": "path", "required": true, "schema": {"type": "string"}}},
    "responses": {"Error": {"description": "An error", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}}},
    "schemas": {
      "Status": {"type": "string", "enum": ["queued", "running", "succeeded", "failed", "cancelled"]},
      "Error": {"type": "object", "required": ["error"], "properties": {"error": {"type": "object", "required": ["message"],
                "properties": {"field": {"type": ["string", "null"], "description": "JSON path of the offending field"}, "message": {"type": "string"}}}}},
      "JobDocument": {"type": "object", "description": "shared/spec/job-document.md: plant (with motor, preset and, for a rigid platform of model.md §9, platform: attachments and inertia), sensing, trajectory (a platform's orientation and rotation), initial_state (a platform's orientation and angular_velocity), simulation (with delay_steps), controller (a platform's per-axis gains with 6 entries), scenarios (with noise_seed; a platform's disturbance.moment_amplitude), cost (with constraints; a platform's orientation_weight), optimizer (with objectives for nsga2; early_stop), problem, checks (workspace: error, warn or off; force_box); every field optional, unknown fields rejected"},
      "Algorithm": {"description": "x-cdpr-algorithms: the registry (cdpr-tune algorithms --details)", "x-cdpr-algorithms": @ALGORITHM_DETAILS@},
      "JobRequest": {"allOf": [{"$ref": "#/components/schemas/JobDocument"}, {"type": "object", "properties": {
                      "kind": {"enum": ["optimize", "compare", "benchmark"], "default": "optimize",
                               "description": "benchmark: cdpr-tune benchmark's runs, from suite, algorithms, functions, dims, instances, budget_per_dim and population only (no job document)"},
                      "suite": {"const": "bbob", "description": "benchmark only"},
                      "functions": {"type": "array", "items": {"type": "integer", "minimum": 1, "maximum": 24}, "description": "benchmark only (default 1-24)"},
                      "dims": {"type": "array", "items": {"type": "integer", "minimum": 2, "maximum": 40}, "description": "benchmark only (default 2, 3, 5, 10, 20)"},
                      "instances": {"type": "array", "items": {"type": "integer", "minimum": 1}, "description": "benchmark only (default 1-15)"},
                      "budget_per_dim": {"type": "integer", "minimum": 1, "description": "benchmark only: each run's budget is budget_per_dim x d (default 1000)"},
                      "population": {"type": "integer", "minimum": 2, "description": "benchmark only: the population-based algorithms' (default 30)"},
                      "name": {"type": "string", "maxLength": 120, "description": "what people call the job (one line), shown in lists"},
                      "description": {"type": "string", "maxLength": 4000, "description": "free text about the job, kept with it"},
                      "algorithms": {"type": "array", "items": {"enum": @ALGORITHMS@}, "description": "compare and benchmark"},
                      "seeds": {"type": "integer", "minimum": 1, "maximum": 1000, "description": "compare only"},
                      "concurrency": {"type": "integer", "minimum": 0, "maximum": 256, "default": 0,
                                      "description": "compare only: runs at a time on the evaluation broker (0: 4 x lanes x threads, at most 256 and at most the runs)"}}}]},
      "Point": {"type": "object", "properties": {"iteration": {"type": "integer"}, "evaluations": {"type": "integer"},
                "best_cost": {"type": ["number", "null"]}, "elapsed_s": {"type": "number"}}},
      "Progress": {"type": ["object", "null"], "properties": {"iteration": {"type": "integer"}, "iterations": {"type": "integer"},
                   "evaluations": {"type": "integer"}, "budget": {"type": "integer"}, "best_cost": {"type": ["number", "null"]},
                   "elapsed_s": {"type": "number"}, "eta_s": {"type": "number"}}},
      "Job": {"type": "object", "required": ["id", "kind", "status", "created_at"], "properties": {
                "id": {"type": "string"}, "kind": {"enum": ["optimize", "compare", "benchmark"]}, "status": {"$ref": "#/components/schemas/Status"},
                "name": {"type": ["string", "null"]}, "description": {"type": ["string", "null"]},
                "created_at": {"type": "string", "format": "date-time"}, "started_at": {"type": ["string", "null"]}, "finished_at": {"type": ["string", "null"]},
                "progress": {"$ref": "#/components/schemas/Progress"}, "document": {"$ref": "#/components/schemas/JobRequest"},
                "result": {"type": "object", "description": "exactly what cdpr-tune optimize (or compare) prints"},
                "error": {"type": "string"}, "note": {"type": "string"}}}
    }
  }
})JSON";
  // The algorithm enum comes from the registry (cdpr-tune algorithms), not from a copy.
  const std::string names = nlohmann::json(opt::algorithm_names()).dump();
  text.replace(text.find("@ALGORITHMS@"), 12, names);
  // And each one's line of `cdpr-tune algorithms --details`, for the dashboard's form.
  nlohmann::json details = nlohmann::json::array();
  for (const opt::AlgorithmInfo& a : opt::algorithm_registry())
    details.push_back({{"name", a.name}, {"library", a.library}, {"description", a.description}, {"checkpoints", a.checkpoints},
                       {"multi_objective", a.multi_objective}, {"early_stop", opt::to_string(a.early_stop)}});
  text.replace(text.find("@ALGORITHM_DETAILS@"), 19, details.dump());
  return text;
}

}  // namespace

// OpenAPI 3.1: every route the service answers, its bodies and its errors, each operation from its
// row of the route table: the row's summary, no security on an open route, the path's parameters
// from its template, 401 where the token is needed, 413 where a body is read, and the row's own
// error codes. tests/server checks it against the running server.
std::string openapi_document() {
  static const std::string text = [] {
  using nlohmann::json;
  json doc = json::parse(frame_document());
  json& paths = doc["paths"] = json::object();
  const json error = {{"$ref", "#/components/responses/Error"}};
  for (const Route& r : route_table()) {
    json op = json::parse(r.operation);
    op["summary"] = r.summary;
    if (r.open) op["security"] = json::array();
    std::string codes = r.errors;
    if (!r.open) codes += " 401";
    if (r.body) codes += " 413";
    std::istringstream in(codes);
    for (std::string code; in >> code;) op["responses"][code] = error;
    json& item = paths[r.path];
    for (const std::string& name : path_parameters(r.path))
      item["parameters"].push_back(name == "id" ? json{{"$ref", "#/components/parameters/Id"}}
                                                : json{{"name", name}, {"in", "path"}, {"required", true}, {"schema", {{"type", "string"}}}});
    std::string method = r.method;
    for (char& c : method) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    item[method] = std::move(op);
  }
  return doc.dump();
  }();
  return text;
}

}  // namespace cdpr::server
