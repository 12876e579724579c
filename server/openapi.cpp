#include "server/service.hpp"

#include <nlohmann/json.hpp>

#include "optimizer/algorithms.hpp"

namespace cdpr::server {

// OpenAPI 3.1: every route the service answers, its bodies and its errors. tests/server checks it
// against the running server.
std::string openapi_document() {
  std::string text = R"JSON({
  "openapi": "3.1.0",
  "info": {"title": "cdpr-tune", "version": "0.1.0",
           "description": "Tuning jobs for cable-driven parallel robot controllers: submit, follow, cancel, compare. Long-running operations in the style of Google AIP-151."},
  "servers": [{"url": "http://127.0.0.1:8080"}],
  "security": [{"bearer": []}, {}],
  "paths": {
    "/healthz": {"get": {"summary": "Liveness (no token needed)", "security": [],
      "responses": {"200": {"description": "up", "content": {"application/json": {"schema": {"type": "object", "properties": {"status": {"const": "ok"}}}}}}}}},
    "/metrics": {"get": {"summary": "Prometheus metrics: jobs by status, evaluations and rollouts, rollouts/s of running jobs, requests by route and code",
      "responses": {"200": {"description": "Prometheus text format", "content": {"text/plain": {"schema": {"type": "string"}}}}, "401": {"$ref": "#/components/responses/Error"}}}},
    "/openapi.json": {"get": {"summary": "This document", "responses": {"200": {"description": "OpenAPI 3.1", "content": {"application/json": {"schema": {"type": "object"}}}}}}},
    "/v1/jobs": {
      "post": {"summary": "Submit a job (validated fully before it is accepted)",
        "parameters": [{"name": "Idempotency-Key", "in": "header", "required": false, "schema": {"type": "string"},
                        "description": "Same key and body: the same job (200). Same key, other body: 409."}],
        "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/JobRequest"}}}},
        "responses": {
          "202": {"description": "Accepted; Location: /v1/jobs/{id}", "headers": {"Location": {"schema": {"type": "string"}}},
                  "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Job"}}}},
          "200": {"description": "The job an earlier request with this Idempotency-Key created", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Job"}}}},
          "400": {"$ref": "#/components/responses/Error"}, "401": {"$ref": "#/components/responses/Error"},
          "409": {"$ref": "#/components/responses/Error"}, "413": {"$ref": "#/components/responses/Error"},
          "429": {"description": "Queue full; Retry-After says when to try again", "headers": {"Retry-After": {"schema": {"type": "integer"}}},
                  "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}}}},
      "get": {"summary": "List jobs, newest first",
        "parameters": [{"name": "status", "in": "query", "schema": {"$ref": "#/components/schemas/Status"}},
                       {"name": "page_size", "in": "query", "schema": {"type": "integer", "minimum": 1, "maximum": 1000, "default": 20}},
                       {"name": "page_token", "in": "query", "schema": {"type": "string"}, "description": "opaque; from a next link"}],
        "responses": {"200": {"description": "A page", "content": {"application/json": {"schema": {"type": "object", "required": ["jobs"],
                        "properties": {"jobs": {"type": "array", "items": {"$ref": "#/components/schemas/Job"}}, "next": {"type": "string"}}}}}},
                      "400": {"$ref": "#/components/responses/Error"}, "401": {"$ref": "#/components/responses/Error"}}}},
    "/v1/jobs/{id}": {
      "parameters": [{"$ref": "#/components/parameters/Id"}],
      "get": {"summary": "A job: status, progress, document, result or error; Retry-After while not finished",
        "responses": {"200": {"description": "The job", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Job"}}}},
                      "401": {"$ref": "#/components/responses/Error"}, "404": {"$ref": "#/components/responses/Error"}}},
      "delete": {"summary": "Remove a finished job",
        "responses": {"204": {"description": "Removed"}, "401": {"$ref": "#/components/responses/Error"},
                      "404": {"$ref": "#/components/responses/Error"}, "409": {"$ref": "#/components/responses/Error"}}}},
    "/v1/jobs/{id}:cancel": {
      "parameters": [{"$ref": "#/components/parameters/Id"}],
      "post": {"summary": "Cancel; takes effect within one iteration",
        "responses": {"200": {"description": "The job", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Job"}}}},
                      "401": {"$ref": "#/components/responses/Error"}, "404": {"$ref": "#/components/responses/Error"}, "409": {"$ref": "#/components/responses/Error"}}}},
    "/v1/jobs/{id}/convergence": {
      "parameters": [{"$ref": "#/components/parameters/Id"}],
      "get": {"summary": "The convergence curve so far (JSON, or CSV with Accept: text/csv)",
        "responses": {"200": {"description": "Points", "content": {
            "application/json": {"schema": {"type": "object", "properties": {"id": {"type": "string"}, "status": {"$ref": "#/components/schemas/Status"},
                                 "points": {"type": "array", "items": {"$ref": "#/components/schemas/Point"}}}}},
            "text/csv": {"schema": {"type": "string"}}}},
          "401": {"$ref": "#/components/responses/Error"}, "404": {"$ref": "#/components/responses/Error"}}}},
    "/v1/jobs/{id}/events": {
      "parameters": [{"$ref": "#/components/parameters/Id"},
                     {"name": "Last-Event-ID", "in": "header", "schema": {"type": "integer"}, "description": "resume after this iteration"}],
      "get": {"summary": "Server-Sent Events: one progress event per iteration (id = iteration), a final status event, then the stream ends",
        "responses": {"200": {"description": "text/event-stream", "content": {"text/event-stream": {"schema": {"type": "string"}}}},
                      "400": {"$ref": "#/components/responses/Error"}, "401": {"$ref": "#/components/responses/Error"}, "404": {"$ref": "#/components/responses/Error"}}}},
    "/v1/presets": {
      "get": {"summary": "The frame presets plant.preset accepts, each with the plant fields and the default trajectory it stands for (cdpr-tune presets); a rigid platform's with plant.platform and trajectory.rotation",
        "responses": {"200": {"description": "Presets", "content": {"application/json": {"schema": {"type": "object", "required": ["presets"],
                        "properties": {"presets": {"type": "array", "items": {"type": "object", "required": ["name", "description", "plant", "trajectory"]}}}}}}},
                      "401": {"$ref": "#/components/responses/Error"}}}},
    "/v1/ranks": {
      "get": {"summary": "The processes that evaluate: rank 0 (this one) and, under mpirun, every other rank, with the term evaluations and seconds each has done, the requests and bytes to and from it, and whether it still answers (a lost rank says why)",
        "responses": {"200": {"description": "Ranks", "content": {"application/json": {"schema": {"type": "object", "required": ["ranks"],
                        "properties": {"ranks": {"type": "array", "items": {"type": "object", "required": ["rank", "threads", "term_evaluations", "evaluation_s"]}}}}}}},
                      "401": {"$ref": "#/components/responses/Error"}}}},
    "/v1/workspace": {
      "post": {"summary": "The wrench-feasible workspace of the document's frame for its required forces (cdpr-tune workspace): capacity margins on a grid over the frame's bounding box; Accept: text/csv for the grid as CSV, image/svg+xml for horizontal slices with the anchors and the trajectory",
        "requestBody": {"required": true, "content": {"application/json": {"schema": {"allOf": [{"$ref": "#/components/schemas/JobDocument"},
                        {"type": "object", "properties": {"grid": {"type": "number", "exclusiveMinimum": 0, "description": "grid step [m]; default 0.1 for a point mass, 0.5 for a rigid platform (model.md §9)"},
                                                          "slices": {"type": "array", "items": {"type": "number"}, "maxItems": 12, "description": "heights of the SVG's slices [m]"}}}]}}}},
        "responses": {"200": {"description": "The map", "content": {
                        "application/json": {"schema": {"type": "object", "required": ["grid", "feasible_fraction", "margins", "checks"]}},
                        "text/csv": {"schema": {"type": "string"}}, "image/svg+xml": {"schema": {"type": "string"}}}},
                      "400": {"$ref": "#/components/responses/Error"}, "401": {"$ref": "#/components/responses/Error"}, "413": {"$ref": "#/components/responses/Error"}}}},
    "/v1/simulate": {
      "post": {"summary": "Synchronous simulation of a document's gains (at most 1e6 steps); \"series\": true adds the time series",
        "requestBody": {"required": true, "content": {"application/json": {"schema": {"allOf": [{"$ref": "#/components/schemas/JobDocument"},
                        {"type": "object", "properties": {"series": {"type": "boolean"}}}]}}}},
        "responses": {"200": {"description": "Metrics per scenario", "content": {"application/json": {"schema": {"type": "object", "required": ["scenarios"],
                        "properties": {"scenarios": {"type": "array", "items": {"type": "object"}}, "series": {"type": "object"}}}}}},
                      "400": {"$ref": "#/components/responses/Error"}, "401": {"$ref": "#/components/responses/Error"}, "413": {"$ref": "#/components/responses/Error"}}}}
  },
  "components": {
    "securitySchemes": {"bearer": {"type": "http", "scheme": "bearer", "description": "Required on every route but /healthz when the service runs with --token-file"}},
    "parameters": {"Id": {"name": "id", "in": "path", "required": true, "schema": {"type": "string"}}},
    "responses": {"Error": {"description": "An error", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}}},
    "schemas": {
      "Status": {"type": "string", "enum": ["queued", "running", "succeeded", "failed", "cancelled"]},
      "Error": {"type": "object", "required": ["error"], "properties": {"error": {"type": "object", "required": ["message"],
                "properties": {"field": {"type": ["string", "null"], "description": "JSON path of the offending field"}, "message": {"type": "string"}}}}},
      "JobDocument": {"type": "object", "description": "shared/spec/job-document.md: plant (with motor, preset and, for a rigid platform of model.md §9, platform: attachments and inertia), sensing, trajectory (a platform's orientation and rotation), initial_state (a platform's orientation and angular_velocity), simulation (with delay_steps), controller (a platform's per-axis gains with 6 entries), scenarios (with noise_seed; a platform's disturbance.moment_amplitude), cost (with constraints; a platform's orientation_weight), optimizer (with objectives for nsga2), problem, checks (workspace: error, warn or off; force_box); every field optional, unknown fields rejected"},
      "JobRequest": {"allOf": [{"$ref": "#/components/schemas/JobDocument"}, {"type": "object", "properties": {
                      "kind": {"enum": ["optimize", "compare"], "default": "optimize"},
                      "algorithms": {"type": "array", "items": {"enum": @ALGORITHMS@}, "description": "compare only"},
                      "seeds": {"type": "integer", "minimum": 1, "maximum": 1000, "description": "compare only"},
                      "concurrency": {"type": "integer", "minimum": 0, "maximum": 256, "default": 0,
                                      "description": "compare only: runs at a time on the evaluation broker (0: 4 x lanes x threads, at most 256 and at most the runs)"}}}]},
      "Point": {"type": "object", "properties": {"iteration": {"type": "integer"}, "evaluations": {"type": "integer"},
                "best_cost": {"type": ["number", "null"]}, "elapsed_s": {"type": "number"}}},
      "Progress": {"type": ["object", "null"], "properties": {"iteration": {"type": "integer"}, "iterations": {"type": "integer"},
                   "evaluations": {"type": "integer"}, "budget": {"type": "integer"}, "best_cost": {"type": ["number", "null"]},
                   "elapsed_s": {"type": "number"}, "eta_s": {"type": "number"}}},
      "Job": {"type": "object", "required": ["id", "kind", "status", "created_at"], "properties": {
                "id": {"type": "string"}, "kind": {"enum": ["optimize", "compare"]}, "status": {"$ref": "#/components/schemas/Status"},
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
  return text;
}

}  // namespace cdpr::server
