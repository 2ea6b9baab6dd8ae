// The recycling pool behind Bullet: alignment, reuse, direct blocks, threads, and a warm plant
// step that makes no system allocation.

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <random>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include <deformservo/plant/recycling_pool.hpp>
#include <deformservo/plant/soft_body_plant.hpp>

#include "plant_support.hpp"
#include "support/alloc_counter.hpp"
#include "support/seeded.hpp"

namespace deformservo::plant {
namespace {

bool aligned(const void* p, std::size_t a) { return reinterpret_cast<std::uintptr_t>(p) % a == 0; }

TEST(RecyclingPool, AlignsAndKeepsEveryByte) {
  RecyclingPool pool;
  std::vector<void*> blocks;
  std::vector<std::size_t> sizes;
  for (std::size_t a : {1, 2, 8, 16, 64, 128, 4096}) {
    for (std::size_t n : {0, 1, 63, 64, 65, 1000, 100000}) {
      void* p = pool.allocate(n, a);
      ASSERT_NE(p, nullptr) << n << " bytes, alignment " << a;
      EXPECT_TRUE(aligned(p, a)) << n << " bytes, alignment " << a;
      EXPECT_TRUE(aligned(p, RecyclingPool::kHeader));
      std::memset(p, static_cast<int>(blocks.size() & 0xff), n);
      blocks.push_back(p);
      sizes.push_back(n);
    }
  }
  // No block overlaps another: each still holds its own pattern.
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    const auto* b = static_cast<const unsigned char*>(blocks[i]);
    for (std::size_t j = 0; j < sizes[i]; ++j)
      ASSERT_EQ(b[j], static_cast<unsigned char>(i & 0xff)) << "block " << i << " byte " << j;
  }
  EXPECT_EQ(pool.stats().in_use, static_cast<long>(blocks.size()));
  for (void* p : blocks) pool.release(p);
  pool.release(nullptr);
  EXPECT_EQ(pool.stats().in_use, 0);
  EXPECT_EQ(pool.allocate(8, 3), nullptr);  // not a power of two
}

TEST(RecyclingPool, AWarmLoopReachesTheSystemAllocatorNoMore) {
  RecyclingPool pool;
  DS_SEEDED_RNG(rng);
  std::uniform_int_distribution<std::size_t> size(1, 200000);
  std::vector<std::size_t> pattern(200);
  for (std::size_t& n : pattern) n = size(rng);
  std::vector<void*> live(pattern.size());
  auto tick = [&] {
    for (std::size_t i = 0; i < pattern.size(); ++i) live[i] = pool.allocate(pattern[i], 16);
    for (std::size_t i = pattern.size(); i-- > 0;) pool.release(live[i]);
  };
  tick();
  const RecyclingPool::Stats warm = pool.stats();
  EXPECT_LE(warm.system_allocations, static_cast<long>(pattern.size()));
  long n = -1;
  {
    deformservo::testing::AllocationCounter count;
    for (int t = 0; t < 20; ++t) tick();
    n = count.count();
  }
  if (deformservo::testing::allocationCountingAvailable()) {
    EXPECT_EQ(n, 0);
  }
  const RecyclingPool::Stats after = pool.stats();
  EXPECT_EQ(after.system_allocations, warm.system_allocations);
  EXPECT_EQ(after.recycled - warm.recycled, 20 * static_cast<long>(pattern.size()));
  EXPECT_EQ(after.in_use, 0);
  // What it holds is at most twice what was asked for, plus the headers.
  std::size_t asked = 0;
  for (std::size_t m : pattern) asked += m;
  EXPECT_LE(after.bytes_held, 2 * asked + pattern.size() * 64);
}

TEST(RecyclingPoolDeathTest, ADoubleReleaseAborts) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  RecyclingPool pool;
  void* p = pool.allocate(100, 16);
  pool.release(p);
  EXPECT_DEATH(pool.release(p), "released twice");
  void* q = pool.allocate(100, 16);  // p's block again
  EXPECT_EQ(q, p);
  pool.release(q);
}

// A free block stays poisoned: AddressSanitizer still sees Bullet's use after a release.
TEST(RecyclingPoolDeathTest, AUseAfterReleaseIsReportedUnderAsan) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  RecyclingPool pool;
  auto* p = static_cast<volatile unsigned char*>(pool.allocate(100, 16));
  p[99] = 1;
  pool.release(const_cast<unsigned char*>(p));
  EXPECT_DEATH(p[10] = 2, "use-after-poison");
  // The same class (128 bytes) again: the request is addressable, the class's slack is not.
  auto* q = static_cast<volatile unsigned char*>(pool.allocate(70, 16));
  ASSERT_EQ(q, p);
  q[69] = 3;
  EXPECT_DEATH(q[75] = 4, "use-after-poison");
  pool.release(const_cast<unsigned char*>(q));
#else
  GTEST_SKIP() << "needs the sanitizer build";
#endif
}

TEST(RecyclingPool, LargeBlocksGoStraightToTheSystem) {
  RecyclingPool pool;
  const std::size_t big = RecyclingPool::kMaxPooled + 1;
  void* p = pool.allocate(big, 16);
  ASSERT_NE(p, nullptr);
  static_cast<unsigned char*>(p)[big - 1] = 1;
  pool.release(p);
  void* q = pool.allocate(big, 16);
  pool.release(q);
  const RecyclingPool::Stats s = pool.stats();
  EXPECT_EQ(s.system_allocations, 2);
  EXPECT_EQ(s.recycled, 0);
  EXPECT_EQ(s.bytes_held, 0u);
}

TEST(RecyclingPool, ThreadsShareOnePool) {
  RecyclingPool pool;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&pool, t] {
      // Each block carries its thread's mark in every byte until its release: a block given
      // to two threads at once shows the other's mark.
      std::vector<std::pair<unsigned char*, std::size_t>> mine;
      const auto mark = static_cast<unsigned char>(t + 1);
      auto check = [&] {
        for (const auto& [p, n] : mine) {
          const bool own = std::all_of(p, p + n, [mark](unsigned char b) { return b == mark; });
          EXPECT_TRUE(own) << "thread " << t << ": a block was shared";
        }
        for (const auto& [p, n] : mine) pool.release(p);
        mine.clear();
      };
      for (int i = 0; i < 20000; ++i) {
        const std::size_t n = static_cast<std::size_t>(16 + (i * 37 + t) % 5000);
        auto* p = static_cast<unsigned char*>(pool.allocate(n, 16));
        std::memset(p, mark, n);
        mine.emplace_back(p, n);
        if (mine.size() > 8) check();
      }
      check();
    });
  }
  for (std::thread& th : threads) th.join();
  EXPECT_EQ(pool.stats().in_use, 0);
}

// Bullet's deformable solver frees each step what it allocates: through the pool a warm step
// makes no system allocation, and every Bullet block is the pool's.
TEST(RecyclingPool, AWarmPlantStepAllocatesNothing) {
  ASSERT_TRUE(bulletPoolInstalled());
  const long before = bulletPool().stats().in_use;
  {
    const config::SceneSpec s = testing::paperScene("foam");
    SoftBodyPlant plant(s);
    EXPECT_GT(bulletPool().stats().in_use, before);
    for (int t = 0; t < 5; ++t) plant.step(testing::slowPath(s.x0(), t * s.simulation.tick));
    const RecyclingPool::Stats warm = bulletPool().stats();
    long n = -1;
    {
      deformservo::testing::AllocationCounter count;
      for (int t = 5; t < 25; ++t) plant.step(testing::slowPath(s.x0(), t * s.simulation.tick));
      n = count.count();
    }
    if (deformservo::testing::allocationCountingAvailable()) {
      EXPECT_EQ(n, 0);
    }
    const RecyclingPool::Stats after = bulletPool().stats();
    EXPECT_EQ(after.system_allocations, warm.system_allocations);
    EXPECT_GT(after.recycled, warm.recycled);  // the solver's temporaries, recycled
    EXPECT_TRUE(plant.healthy());
  }
  EXPECT_EQ(bulletPool().stats().in_use, before);  // the plant gave every block back
}

}  // namespace
}  // namespace deformservo::plant
