// libFuzzer entry point; the body is otolith::fuzz::config in harness.hpp.
#include "harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  otolith::fuzz::config(data, size);
  return 0;
}
