// The HTTP request path through the service's own handler (route, headers, body, every route):
// any bytes a client may send get an HTTP answer, never a crash or a 500. The service runs no
// workers here (jobs stay queued) and its synchronous simulation is capped at 2 000 steps.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <unistd.h>

#include "server/service.hpp"

namespace {

cdpr::server::Service& service() {
  static std::unique_ptr<cdpr::server::Service> s = [] {
    cdpr::server::ServiceOptions o;
    o.data_dir = (std::filesystem::temp_directory_path() / ("cdpr-fuzz-http-" + std::to_string(::getpid()))).string();
    std::filesystem::remove_all(o.data_dir);
    o.max_simulate_steps = 2000;
    o.max_body = 64 << 10;
    o.max_queue = 1000000;
    return std::make_unique<cdpr::server::Service>(o);
  }();
  return *s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string answer = service().handle_raw(std::string_view(reinterpret_cast<const char*>(data), size));
  if (answer.rfind("HTTP/1.1 500", 0) == 0) std::abort();  // an internal error is a finding
  return 0;
}
