// The job document parser and validator on any bytes: it returns a document or throws JobError
// with a non-empty, valid UTF-8, one-line message; nothing else (no other exception, no crash).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "job/job_document.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const cdpr::JobDocument job = cdpr::parse_job_text(text);
    (void)job;
  } catch (const cdpr::JobError& e) {
    const std::string_view m = e.what();
    if (m.empty() || m.find('\n') != std::string_view::npos) std::abort();
    if (cdpr::printable_utf8(m) != m) std::abort();  // a message must print and serialise as it is
  }
  return 0;
}
