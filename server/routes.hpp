#pragma once
// The service's routes, written once as data: method, path template, who may call it and whether it
// reads a body. Registration (service.cpp), the route a path belongs to (metrics labels, 405s),
// the methods a path answers (Allow) and the check of the OpenAPI document's paths (tests) are
// all derived from this table. Adding a route: its row here and its handler in service.cpp.
#include <string>
#include <string_view>
#include <vector>

namespace cdpr::server {

struct Route {
  const char* method;   // "GET", "POST", "DELETE"
  const char* path;     // template: literal segments, "{id}" (no '/' or ':') and a final "{file}" (anything)
  const char* summary;  // one line, as OpenAPI's summary says it
  bool open;            // answered without the bearer token (liveness, the dashboard's page and files)
  bool body;            // reads a request body (up to --max-body); elsewhere a body is refused unread
};

/// Every route the service answers, in the order OpenAPI and the README list them.
const std::vector<Route>& route_table();

/// The std::regex cpp-httplib registers for a template: "{id}" → "([^/:]+)", "{file}" → "(.*)".
std::string route_pattern(std::string_view path_template);

/// The template of the routes `path` matches ("/v1/jobs/{id}/events"), or "(unmatched)": never
/// text from the request, so a metrics label has a bounded set of values.
std::string route_of(std::string_view path);

/// The methods the routes matching `path` answer ("GET, DELETE"), for a 405's Allow; empty if none.
std::string allowed_methods(std::string_view path);

/// The row for `method` on `path`, or nullptr.
const Route* find_route(std::string_view method, std::string_view path);

}  // namespace cdpr::server
