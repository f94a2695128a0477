// The malloc hook the no-allocation tests rely on sees allocations, in the ordinary build
// (interposed malloc) and under ASan (the sanitizer's allocation hook), so those tests cannot pass
// vacuously.
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <vector>

#include "tests/unit/support/allocation_counter.hpp"

namespace {
void* volatile g_sink = nullptr;  // keeps the compiler from removing the allocations
}

TEST(AllocationCounter, SeesMallocAndOperatorNewOnThisThread) {
  const otolith::testing::AllocationGuard guard;
  g_sink = std::malloc(64);
  std::free(g_sink);
  auto v = std::make_unique<std::vector<double>>(1000);
  g_sink = v->data();
  EXPECT_GE(guard.count(), 3u);
}
