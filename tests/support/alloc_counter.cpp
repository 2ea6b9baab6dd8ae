#include "support/alloc_counter.hpp"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <malloc.h>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#define DEFORMSERVO_COUNT_ALLOCATIONS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DEFORMSERVO_COUNT_ALLOCATIONS 0
#endif
#endif
#ifndef DEFORMSERVO_COUNT_ALLOCATIONS
#define DEFORMSERVO_COUNT_ALLOCATIONS 1
#endif

namespace {
std::atomic<long> g_allocations{0};
std::atomic<int> g_active{0};
[[maybe_unused]] void note() {  // unused when the sanitizer build disables counting
  if (g_active.load(std::memory_order_relaxed) > 0) g_allocations.fetch_add(1);
}
}  // namespace

#if DEFORMSERVO_COUNT_ALLOCATIONS
// glibc exports its allocator under these names too: interpose malloc and friends on them.
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

void* malloc(std::size_t n) {
  note();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  note();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  note();
  return __libc_realloc(p, n);
}
void* memalign(std::size_t a, std::size_t n) {
  note();
  return __libc_memalign(a, n);
}
int posix_memalign(void** p, std::size_t a, std::size_t n) {
  note();
  *p = __libc_memalign(a, n);
  return *p != nullptr ? 0 : 12;  // ENOMEM
}
void* aligned_alloc(std::size_t a, std::size_t n) {
  note();
  return __libc_memalign(a, n);
}
}
#endif

namespace deformservo::testing {

bool allocationCountingAvailable() { return DEFORMSERVO_COUNT_ALLOCATIONS != 0; }

AllocationCounter::AllocationCounter() : start_(g_allocations.load()) { g_active.fetch_add(1); }
AllocationCounter::~AllocationCounter() { g_active.fetch_sub(1); }
long AllocationCounter::count() const { return g_allocations.load() - start_; }

}  // namespace deformservo::testing
