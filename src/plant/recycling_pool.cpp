#include <LinearMath/btAlignedAllocator.h>
#include <cstdint>
#include <cstdio>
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

constexpr std::uint32_t kMagic = 0x44535031;  // "DSP1": a block of this pool

/// What sits in the kHeader bytes before every payload; free blocks are linked through it, so
/// a free payload is poisoned whole.
struct Header {
  std::uint32_t magic;
  std::int32_t size_class;  ///< -1: a direct block of the system allocator
  void* base;               ///< what the system allocator returned
  Header* next;             ///< the free list's link (free blocks only)
  bool free;
};
static_assert(sizeof(Header) <= RecyclingPool::kHeader);

Header* headerOf(void* p) {
  return reinterpret_cast<Header*>(static_cast<unsigned char*>(p) - RecyclingPool::kHeader);
}

void* payloadOf(Header* h) { return reinterpret_cast<unsigned char*>(h) + RecyclingPool::kHeader; }

std::size_t classBytes(int c) { return RecyclingPool::kMinBlock << c; }

/// A release the pool cannot take: continuing would hand one block to two owners.
[[noreturn]] void corrupt(const void* p, const char* what) {
  std::fprintf(stderr, "deformservo::plant::RecyclingPool::release(%p): %s\n", p, what);
  std::abort();
}

}  // namespace

RecyclingPool::~RecyclingPool() {
  for (void* head : free_) {
    while (head != nullptr) {
      Header* h = static_cast<Header*>(head);
      head = h->next;
      std::free(h->base);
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
      if (auto* h = static_cast<Header*>(free_[static_cast<std::size_t>(c)])) {
        free_[static_cast<std::size_t>(c)] = h->next;
        h->next = nullptr;
        h->free = false;
        ++stats_.recycled;
        stats_.bytes_held -= classBytes(c);
        DS_UNPOISON(payloadOf(h), bytes);  // the class's slack stays poisoned
        return payloadOf(h);
      }
      ++stats_.system_allocations;
    }
    // kHeader-aligned blocks of kHeader + 2^c * kMinBlock bytes: payloads are 64-aligned.
    void* base = std::aligned_alloc(kHeader, kHeader + classBytes(c));
    if (base == nullptr) {
      const std::lock_guard<std::mutex> lock(mutex_);
      --stats_.in_use;
      --stats_.system_allocations;
      return nullptr;
    }
    void* p = static_cast<unsigned char*>(base) + kHeader;
    *headerOf(p) = Header{kMagic, c, base, nullptr, false};
    DS_POISON(static_cast<unsigned char*>(p) + bytes, classBytes(c) - bytes);
    return p;
  }
  // Direct: the payload at base + a keeps the header inside the block.
  const std::size_t a = alignment < kHeader ? kHeader : alignment;
  if (a > SIZE_MAX / 4 || bytes > SIZE_MAX - 2 * a) return nullptr;
  const std::size_t total = (a + bytes + a - 1) / a * a;
  void* base = std::aligned_alloc(a, total);
  if (base == nullptr) return nullptr;
  void* p = static_cast<unsigned char*>(base) + a;
  *headerOf(p) = Header{kMagic, -1, base, nullptr, false};
  const std::lock_guard<std::mutex> lock(mutex_);
  ++stats_.system_allocations;
  ++stats_.in_use;
  return p;
}

void RecyclingPool::release(void* p) {
  if (p == nullptr) return;
  Header* h = headerOf(p);
  const std::lock_guard<std::mutex> lock(mutex_);
  if (h->magic != kMagic) corrupt(p, "not a block of this pool");
  if (h->free) corrupt(p, "released twice");
  --stats_.in_use;
  if (h->size_class < 0) {
    h->magic = 0;
    std::free(h->base);
    return;
  }
  const auto c = static_cast<std::size_t>(h->size_class);
  h->free = true;
  h->next = static_cast<Header*>(free_[c]);
  free_[c] = h;
  stats_.bytes_held += classBytes(h->size_class);
  DS_POISON(p, classBytes(h->size_class));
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

bool bulletPoolInstalled() {
  // Whoever asks first installs it (thread-safe, once); the initialiser below asks before main.
  static const bool installed = [] {
    btAlignedAllocSetCustomAligned(bulletAllocate, bulletRelease);
    return true;
  }();
  return installed;
}

namespace {
[[maybe_unused]] const bool kInstalledBeforeMain = bulletPoolInstalled();
}  // namespace

}  // namespace deformservo::plant
