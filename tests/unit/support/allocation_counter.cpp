#include "tests/unit/support/allocation_counter.hpp"

#include <cstdlib>

#if defined(__SANITIZE_ADDRESS__)  // gcc
#define OTOLITH_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)  // clang 14 has only the feature test
#define OTOLITH_ASAN 1
#endif
#endif
#if defined(OTOLITH_ASAN)
// ASan owns malloc (interposing it here would hand glibc's blocks to ASan's free): its allocator
// calls a hook on every allocation instead, on the allocating thread, which counts the same things.
#include <sanitizer/allocator_interface.h>

namespace {
thread_local std::size_t g_allocations = 0;
void on_malloc(const volatile void*, std::size_t) {
  ++g_allocations;
}
void on_free(const volatile void*) {}
const int g_installed = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
}  // namespace

namespace otolith::testing {
std::size_t allocations_on_this_thread() {
  if (g_installed == 0) std::abort();  // no hook: counting nothing would pass every test vacuously
  return g_allocations;
}
}  // namespace otolith::testing
#else
// glibc lets the executable interpose malloc; forwarding to __libc_* keeps the real allocator.
// This sees every heap allocation: operator new, Eigen's aligned_malloc, std containers.
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
}

namespace {
thread_local std::size_t g_allocations = 0;
}

extern "C" void* malloc(std::size_t size) {
  ++g_allocations;
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t n, std::size_t size) {
  ++g_allocations;
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, std::size_t size) {
  ++g_allocations;
  return __libc_realloc(p, size);
}

namespace otolith::testing {
std::size_t allocations_on_this_thread() {
  return g_allocations;
}
}  // namespace otolith::testing
#endif
