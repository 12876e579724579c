// GET /v1/presets (routes.cpp): what a document may name, as `cdpr-tune presets` prints it.
#include "server/service.hpp"

#include "job/presets.hpp"
#include "server/http_support.hpp"

namespace cdpr::server {

using nlohmann::json;

void Service::presets(const Req&, Res& res, const Body&) {
// the same as `cdpr-tune presets`
  json list = json::array();
  for (const FramePreset& p : frame_presets()) list.push_back(preset_json(p));
  send_json(res, 200, {{"presets", list}});
}

}  // namespace cdpr::server
