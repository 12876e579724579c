#pragma once
// The dashboard's static files (web/), embedded at build time by scripts/embed_web.cmake and served
// by the service at / and /assets/ (server/service.cpp).
#include <span>
#include <string_view>

namespace cdpr::server {

struct WebAsset {
  std::string_view path;          // "/index.html", "/app.js", "/app.css"
  std::string_view content_type;  // "text/html", "text/javascript", "text/css" (all UTF-8)
  std::string_view body;
  std::string_view etag;          // quoted: a prefix of the file's SHA-256
};

std::span<const WebAsset> web_assets();

}  // namespace cdpr::server
