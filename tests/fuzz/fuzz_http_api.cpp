// libFuzzer entry point; the body is otolith::fuzz::http_api in harness.hpp. Any exception out of
// api::handle would end the HTTP thread (and the process): a finding.
#include "harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)otolith::fuzz::http_api(data, size);
  return 0;
}
