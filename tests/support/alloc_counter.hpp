#pragma once
// Counts heap allocations (malloc, calloc, realloc, operator new) in a region, to prove that a
// control tick allocates nothing. Unavailable under AddressSanitizer, which owns malloc.

namespace deformservo::testing {

/// True when allocations can be counted in this build.
bool allocationCountingAvailable();

/// Counts the allocations made while it is alive (in any thread).
class AllocationCounter {
 public:
  AllocationCounter();
  ~AllocationCounter();
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;
  long count() const;

 private:
  long start_;
};

}  // namespace deformservo::testing
