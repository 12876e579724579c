// POST /v1/workspace (routes.cpp): the frame's wrench-feasible workspace on a grid, as JSON, CSV or
// SVG slices.
#include "server/service.hpp"

#include <sstream>

#include "job/json_reader.hpp"
#include "job/workspace_map.hpp"
#include "server/http_support.hpp"

namespace cdpr::server {

using nlohmann::json;

void Service::workspace(const Req& req, Res& res, const Body& text) {
  WorkspaceMapOptions map_options;
  map_options.max_points = options_.max_workspace_points;
  std::string answer;
  const std::string_view type = negotiate(req, {"application/json", "text/csv", "image/svg+xml"});
  const bool csv = type == "text/csv", svg = type == "image/svg+xml";
  try {
    json body = parse_json_strict(text);
    if (body.is_object() && body.contains("grid")) {  // the map's own fields, then the job document
      map_options.step = read_number(body["grid"], "grid");
      body.erase("grid");
    }
    if (body.is_object() && body.contains("slices")) {
      map_options.slices = read_numbers(body["slices"], "slices", 0, 12);
      body.erase("slices");
    }
    map_options.validate("grid", "slices");
    const JobDocument job = parse_job_document(body);
    // The map samples the reference (the workspace check, the drawn path) at every control period.
    if (job.model.simulation.steps() > options_.max_simulate_steps)
      fail("simulation", "at most " + std::to_string(options_.max_simulate_steps) +
                             " control steps for a workspace map (duration / control_period; the CLI has no cap)",
           json(job.model.simulation.steps()));
    const WorkspaceMap map = workspace_map(job, map_options, "grid");
    if (csv) {
      std::ostringstream out;
      write_workspace_csv(out, map);
      answer = out.str();
    } else {
      answer = svg ? workspace_svg(job, map) : workspace_json(job, map).dump(-1, ' ', false, json::error_handler_t::replace);
    }
  } catch (const JobError& e) {
    return send_error(res, 400, e.path(), e.what());
  }
  res.status = 200;
  res.set_content(answer, csv ? "text/csv" : svg ? "image/svg+xml" : "application/json");
}

}  // namespace cdpr::server
