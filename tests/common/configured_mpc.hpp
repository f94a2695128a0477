// An MpcCueing configured with its defaults and the given overrides, for the MPC tests.
#pragma once

#include <map>
#include <memory>
#include <string>

#include "controllers/mpc/mpc_cueing.hpp"

namespace otolith::testing {

inline std::unique_ptr<mpc::MpcCueing> configured_mpc(const cueing::CueingContext& c,
                                                      std::map<std::string, ParameterValue> overrides = {}) {
  auto dut = std::make_unique<mpc::MpcCueing>();
  dut->configure(c, ParameterValues::resolve(mpc::MpcCueing::specs(), overrides));
  return dut;
}

}  // namespace otolith::testing
