// libFuzzer entry point; the body is otolith::fuzz::motion_csv in harness.hpp.
#include "harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  otolith::fuzz::motion_csv(data, size);
  return 0;
}
