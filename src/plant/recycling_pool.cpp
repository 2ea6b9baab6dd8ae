#include <LinearMath/btAlignedAllocator.h>
#include <cstdint>
#include <cstdlib>
#include <new>

#include <deformservo/plant/recycling_pool.hpp>

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/asan_interface.h>
// A block on a free list stays poisoned past its link, so AddressSanitizer still reports a
// use after release inside Bullet.
#define DS_POISON(p, n) ASAN_POISON_MEMORY_REGION(p, n)
#define DS_UNPOISON(p, n) ASAN_UNPOISON_MEMORY_REGION(p, n)
#else
#define DS_POISON(p, n) static_cast<void>(0)
#define DS_UNPOISON(p, n) static_cast<void>(0)
#endif

namespace deformservo::plant {

namespace {

/// What sits in the kHeader bytes before every payload.
struct Header {
  int size_class;  ///< -1: a direct block of the system allocator
  void* base;      ///< what the system allocator returned
};
static_assert(sizeof(Header) <= RecyclingPool::kHeader);

Header* headerOf(void* p) {
  return reinterpret_cast<Header*>(static_cast<unsigned char*>(p) - RecyclingPool::kHeader);
}

std::size_t classBytes(int c) { return RecyclingPool::kMinBlock << c; }

}  // namespace

RecyclingPool::~RecyclingPool() {
  for (Free*& head : free_) {
    while (head != nullptr) {
      Free* next = head->next;
      std::free(headerOf(head)->base);
      head = next;
    }
  }
}

void* RecyclingPool::allocate(std::size_t bytes, std::size_t alignment) {
  if (alignment == 0) alignment = 1;
  if ((alignment & (alignment - 1)) != 0) return nullptr;
  if (bytes == 0) bytes = 1;
  if (alignment <= kHeader && bytes <= kMaxPooled) {
    int c = 0;
    while (classBytes(c) < bytes) ++c;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.in_use;
      if (Free* head = free_[static_cast<std::size_t>(c)]) {
        DS_UNPOISON(head, classBytes(c));
        free_[static_cast<std::size_t>(c)] = head->next;
        ++stats_.recycled;
        stats_.bytes_held -= classBytes(c);
        return head;
      }
      ++stats_.system_allocations;
    }
    // kHeader-aligned blocks of kHeader + 2^c * kMinBlock bytes: payloads are 64-aligned.
    void* base = std::aligned_alloc(kHeader, kHeader + classBytes(c));
    if (base == nullptr) {
      const std::lock_guard<std::mutex> lock(mutex_);
      --stats_.in_use;
      return nullptr;
    }
    void* p = static_cast<unsigned char*>(base) + kHeader;
    *headerOf(p) = Header{c, base};
    return p;
  }
  // Direct: the payload at base + A keeps the header inside the block.
  const std::size_t a = alignment < kHeader ? kHeader : alignment;
  if (bytes > SIZE_MAX - 2 * a) return nullptr;
  const std::size_t total = (a + bytes + a - 1) / a * a;
  void* base = std::aligned_alloc(a, total);
  if (base == nullptr) return nullptr;
  void* p = static_cast<unsigned char*>(base) + a;
  *headerOf(p) = Header{-1, base};
  const std::lock_guard<std::mutex> lock(mutex_);
  ++stats_.system_allocations;
  ++stats_.in_use;
  return p;
}

void RecyclingPool::release(void* p) {
  if (p == nullptr) return;
  const Header h = *headerOf(p);
  if (h.size_class < 0) {
    std::free(h.base);
    const std::lock_guard<std::mutex> lock(mutex_);
    --stats_.in_use;
    return;
  }
  const auto c = static_cast<std::size_t>(h.size_class);
  Free* block = static_cast<Free*>(p);
  const std::lock_guard<std::mutex> lock(mutex_);
  block->next = free_[c];
  free_[c] = block;
  DS_POISON(static_cast<unsigned char*>(p) + sizeof(Free), classBytes(h.size_class) - sizeof(Free));
  --stats_.in_use;
  stats_.bytes_held += classBytes(h.size_class);
}

RecyclingPool::Stats RecyclingPool::stats() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

RecyclingPool& bulletPool() {
  static RecyclingPool* const pool = new RecyclingPool;  // immortal: see the header
  return *pool;
}

namespace {

void* bulletAllocate(std::size_t bytes, int alignment) {
  return bulletPool().allocate(bytes, static_cast<std::size_t>(alignment > 0 ? alignment : 1));
}

void bulletRelease(void* p) { bulletPool().release(p); }

}  // namespace

// Before main: every Bullet block of a program that links the plant comes from the pool.
[[maybe_unused]] const bool kBulletPoolInstalled = [] {
  btAlignedAllocSetCustomAligned(bulletAllocate, bulletRelease);
  return true;
}();

bool bulletPoolInstalled() { return kBulletPoolInstalled; }

}  // namespace deformservo::plant
