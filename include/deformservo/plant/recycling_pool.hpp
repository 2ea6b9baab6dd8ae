#pragma once
// A recycling allocator for Bullet. Bullet's deformable solver allocates and frees the same
// temporary arrays every step (66 blocks per tick of the foam sheet); with this pool behind
// btAlignedAllocSetCustomAligned a warm plant step makes no system allocation.

#include <array>
#include <cstddef>
#include <mutex>

namespace deformservo::plant {

/// Power-of-two size classes of free lists over the system allocator: a released block waits
/// for the next request of its class, so a loop that frees each tick what it allocates reaches
/// the system allocator only while warming up. Memory held is bounded by the peak use of each
/// class (a block is at most twice its request, at least kMinBlock, plus kHeader); it goes back
/// to the system only when the pool is destroyed. Requests above kMaxPooled bytes go straight
/// to the system. Thread-safe. Releasing a block twice, or a pointer it did not give, aborts
/// with a message (continuing would give one block to two owners).
class RecyclingPool {
 public:
  static constexpr std::size_t kMinBlock = 64;        ///< bytes of the smallest class
  static constexpr std::size_t kMaxPooled = 1 << 26;  ///< bytes (64 MiB), the largest class
  static constexpr std::size_t kHeader = 64;          ///< bytes before each payload

  struct Stats {
    long system_allocations = 0;  ///< blocks taken from the system allocator
    long recycled = 0;            ///< requests served from a free list
    long in_use = 0;              ///< blocks handed out and not released
    std::size_t bytes_held = 0;   ///< bytes of the free lists' blocks
  };

  RecyclingPool() = default;
  RecyclingPool(const RecyclingPool&) = delete;
  RecyclingPool& operator=(const RecyclingPool&) = delete;
  /// Frees the free lists' blocks; blocks still in use must not be released afterwards.
  ~RecyclingPool();

  /// `bytes` (0 is served as 1) aligned to `alignment` (a power of two; at least 64 is given
  /// anyway). nullptr when the system allocator fails, alignment is not a power of two or the
  /// size overflows.
  void* allocate(std::size_t bytes, std::size_t alignment);
  /// Takes back a block of allocate(); nullptr is ignored.
  void release(void* p);
  Stats stats() const;

 private:
  static constexpr int kClasses = 21;   // 64 B .. 64 MiB
  std::array<void*, kClasses> free_{};  // heads: the blocks' headers, linked through them
  Stats stats_;
  mutable std::mutex mutex_;
};

/// The pool behind every Bullet allocation of the program. Never destroyed: Bullet objects
/// with static storage may outlive main.
RecyclingPool& bulletPool();
/// Installs bulletPool() as Bullet's allocator (btAlignedAllocSetCustomAligned) on the first
/// call and returns true. The plant library calls it before main and in SoftBodyPlant's
/// constructor, so no block of Bullet's default allocator ever reaches the pool.
bool bulletPoolInstalled();

}  // namespace deformservo::plant
