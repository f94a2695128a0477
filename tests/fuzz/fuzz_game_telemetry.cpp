// libFuzzer entry point; the body is otolith::fuzz::game_telemetry in harness.hpp.
#include "harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  otolith::fuzz::game_telemetry(data, size);
  return 0;
}
