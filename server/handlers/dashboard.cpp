// The dashboard (web/, embedded by scripts/embed_web.cmake; routes.cpp): / is its page, /assets/ its
// files. ETag and no-cache: a browser revalidates, and a rebuilt binary's new assets are seen at once.
#include "server/service.hpp"

#include <string_view>

#include "server/http_support.hpp"
#include "server/web_assets.hpp"

namespace cdpr::server {

using nlohmann::json;

namespace {

void serve_asset(const httplib::Request& req, httplib::Response& res, std::string_view path) {
  for (const WebAsset& a : web_assets()) {
    if (a.path != path) continue;
    res.set_header("ETag", std::string(a.etag));
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Content-Type-Options", "nosniff");
    // Only our own files, never inside another site's frame (uPlot sets inline styles).
    res.set_header("Content-Security-Policy",
                   "default-src 'self'; img-src 'self' data:; style-src 'self' 'unsafe-inline'; frame-ancestors 'none'");
    res.set_header("X-Frame-Options", "DENY");
    if (req.get_header_value("If-None-Match") == a.etag) {
      res.status = 304;
      return;
    }
    res.status = 200;
    res.set_content(a.body.data(), a.body.size(), (std::string(a.content_type) + "; charset=utf-8").c_str());
    return;
  }
  send_error(res, 404, "", "no dashboard file " + printable_utf8(path));
}

}  // namespace

void Service::dashboard_page(const Req& req, Res& res, const Body&) {
  serve_asset(req, res, "/index.html");
}

void Service::dashboard_file(const Req& req, Res& res, const Body&) {
  std::string file = "/";  // (not "/" + …: GCC 12's -Wrestrict false positive, bug 105651)
  file += req.matches[1].str();
  serve_asset(req, res, file);  // an exact name of the table, or 404
}

}  // namespace cdpr::server
