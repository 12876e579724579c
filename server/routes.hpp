#pragma once
// The service's routes, written once as data: method, path template, summary, who may call it,
// whether it reads a body, its handler and its OpenAPI operation. Registration (Service::routes),
// the route a path belongs to (metrics labels, 405s), the methods a path answers (Allow) and
// OpenAPI's paths (openapi.cpp) are all derived from this table. Adding a route: its row in
// routes.cpp, its handler declared in service.hpp and written in server/handlers/<resource>.cpp.
#include <string>
#include <string_view>
#include <vector>

namespace httplib {
struct Request;
struct Response;
}  // namespace httplib

namespace cdpr::server {

class Service;

/// A route's handler, a member of Service; `body` is the request body, read to --max-body (empty
/// for a route that reads none).
using RouteHandler = void (Service::*)(const httplib::Request& req, httplib::Response& res, const std::string& body);

struct Route {
  const char* method;     // "GET", "POST", "DELETE"
  const char* path;       // template: literal segments, "{id}" (no '/' or ':') and a final "{file}" (anything)
  const char* summary;    // one line: OpenAPI's summary
  bool open;              // answered without the bearer token (liveness, the dashboard's page and files)
  bool body;              // reads a request body (up to --max-body; POST only); elsewhere a body is refused unread
  RouteHandler handler;
  const char* errors;     // the error codes it answers ("400 404"), besides 401 (token) and 413 (body)
  /// OpenAPI 3.1's operation object without summary and security (both derived from the row):
  /// parameters other than the path's, requestBody, responses.
  const char* operation;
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

/// The names of a template's parameters, in order ("/v1/jobs/{id}/events" → {"id"}).
std::vector<std::string> path_parameters(std::string_view path_template);

}  // namespace cdpr::server
