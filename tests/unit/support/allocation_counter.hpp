// Counts heap allocations made by the current thread, via a replaced global operator new, so tests
// can assert that real-time code does not allocate (Drake's malloc guard,
// docs/design/architecture.md#real-time-rules).
#pragma once

#include <cstddef>

namespace otolith::testing {

/// Allocations by this thread since the program started.
std::size_t allocations_on_this_thread();

class AllocationGuard {
 public:
  AllocationGuard() : start_(allocations_on_this_thread()) {}
  std::size_t count() const { return allocations_on_this_thread() - start_; }

 private:
  std::size_t start_;
};

}  // namespace otolith::testing
