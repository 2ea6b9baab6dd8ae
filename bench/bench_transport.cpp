// Transport costs over LCM udpm on loopback (bench/RESULTS.md, "Transport"):
//   BM_PingPong     raw ping-pong with an echo thread on its own LCM instance (own socket):
//                   round-trip median / p99 / p99.9 for a command-sized message and a
//                   640x480 8-bit image.
//   BM_Ring         the same over a ring of 4 hops (3 relay threads), the loop's shape.
//   BM_ImageStream  640x480 images published at a fixed rate to a receiver that decodes each
//                   (and optionally works on it for work_us): loss and one-way latency, with
//                   the kernel's default receive buffer and with recv_buf_size.
// Runs on its own multicast port (7699) so that it does not flood a system running on 7667.
// DEFORMSERVO_BENCH_URL overrides the base URL (without recv_buf_size).

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include <benchmark/benchmark.h>

#include <deformservo/transport/bus.hpp>

#include "latency.hpp"
#include "ring_relay.hpp"

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using deformservo::Bus;
using deformservo::LcmBus;

std::string baseUrl() {
  const char* env = std::getenv("DEFORMSERVO_BENCH_URL");
  return env ? env : "udpm://239.255.76.67:7699?ttl=0";
}

std::string withBuffer(const std::string& url, long bytes) {
  if (bytes <= 0) return url;
  return url + (url.find('?') == std::string::npos ? "?" : "&") +
         "recv_buf_size=" + std::to_string(bytes);
}

std::string channel(const char* name) {
  return std::string("BENCH_") + name + "_" + std::to_string(::getpid());
}

using deformservo::bench::percentile;
using deformservo::bench::reportLatency;

deformservo::CameraImage makeImage() {
  deformservo::CameraImage img;
  img.width = 640;
  img.height = 480;
  img.data.resize(640 * 480);
  for (std::size_t i = 0; i < img.data.size(); ++i) img.data[i] = static_cast<std::uint8_t>(i * 31);
  return img;
}

std::vector<std::uint8_t> payload(bool image) {
  std::vector<std::uint8_t> bytes;
  std::string error;
  if (image) {
    deformservo::camera_image_t m;
    deformservo::encode(makeImage(), &m, &bytes, &error);
  } else {
    deformservo::Command c;
    c.omega = deformservo::VecX::Constant(6, 0.1);
    c.omega_saturated.assign(6, 0);
    deformservo::command_t m;
    deformservo::encode(c, &m, &bytes, &error);
  }
  return bytes;
}

// Republishes every PING on PONG from its own thread and LCM instance.
class Echo {
 public:
  Echo(const std::string& url, std::string ping, std::string pong)
      : bus_(url), ping_(std::move(ping)), pong_(std::move(pong)) {
    bus_.subscribe(ping_, [this](const deformservo::ReceivedMessage& m) {
      bus_.publish(pong_, m.data, m.size);
    });
    thread_ = std::thread([this] {
      while (!stop_) bus_.handle(10ms);
    });
  }
  ~Echo() {
    stop_ = true;
    thread_.join();
  }

 private:
  LcmBus bus_;
  std::string ping_, pong_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

void BM_PingPong(benchmark::State& state) {
  const bool image = state.range(0) != 0;
  const std::string url = withBuffer(baseUrl(), 4 << 20);
  const std::string ping = channel("PING"), pong = channel("PONG");
  std::vector<std::uint8_t> bytes = payload(image);
  LcmBus bus(url);
  Echo echo(url, ping, pong);
  std::int64_t seq = 0, got_seq = -1;
  bus.subscribe(pong, [&](const deformservo::ReceivedMessage& m) {
    std::int64_t s = 0;
    std::memcpy(&s, m.data + m.size - sizeof s, sizeof s);
    got_seq = s;
  });
  std::this_thread::sleep_for(50ms);  // both sockets joined
  std::vector<double> rtt;
  rtt.reserve(100000);
  std::int64_t lost = 0;
  for (auto _ : state) {
    ++seq;
    std::memcpy(bytes.data() + bytes.size() - sizeof seq, &seq, sizeof seq);  // tag the tail
    const auto t0 = Clock::now();
    bus.publish(ping, bytes.data(), bytes.size());
    while (got_seq != seq) {
      if (Clock::now() - t0 > 200ms) {
        ++lost;
        break;
      }
      bus.handle(5ms);
    }
    rtt.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  reportLatency(state, rtt, "rtt_");
  state.counters["bytes"] = static_cast<double>(bytes.size());
  state.counters["lost"] = static_cast<double>(lost);
}
BENCHMARK(BM_PingPong)->Arg(0)->Arg(1)->ArgName("image")->UseRealTime()->MinTime(2.0);

// The control loop's shape with raw LCM: hops-1 relay threads (track, estimate, command), the
// first hop carrying an image when image = 1 (sim -> track), the others a command-sized
// message. The baseline for the full-loop benchmark of the processes (same number of hops).
void BM_Ring(benchmark::State& state) {
  const int hops = static_cast<int>(state.range(0));
  const bool image = state.range(1) != 0;
  const std::string url = withBuffer(baseUrl(), 4 << 20);
  auto name = [](int i) { return channel(("RING" + std::to_string(i)).c_str()); };
  std::vector<std::unique_ptr<deformservo::bench::RingRelay>> relays;
  for (int i = 0; i + 1 < hops; ++i) {
    relays.push_back(
        std::make_unique<deformservo::bench::RingRelay>(url, name(i), name(i + 1), payload(false)));
  }
  std::vector<std::uint8_t> bytes = payload(image);
  LcmBus bus(url);
  std::int64_t seq = 0, got_seq = -1;
  bus.subscribe(name(hops - 1), [&](const deformservo::ReceivedMessage& m) {
    std::memcpy(&got_seq, m.data + m.size - sizeof got_seq, sizeof got_seq);
  });
  std::this_thread::sleep_for(50ms);
  std::vector<double> rtt;
  rtt.reserve(100000);
  std::int64_t lost = 0;
  for (auto _ : state) {
    ++seq;
    std::memcpy(bytes.data() + bytes.size() - sizeof seq, &seq, sizeof seq);
    const auto t0 = Clock::now();
    bus.publish(name(0), bytes.data(), bytes.size());
    while (got_seq != seq) {
      if (Clock::now() - t0 > 200ms) {
        ++lost;
        break;
      }
      bus.handle(5ms);
    }
    rtt.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  reportLatency(state, rtt, "loop_");
  state.counters["lost"] = static_cast<double>(lost);
}
BENCHMARK(BM_Ring)
    ->ArgNames({"hops", "image"})
    ->Args({4, 0})
    ->Args({4, 1})
    ->UseRealTime()
    ->MinTime(2.0);

// Args: rate in Hz, receive buffer in KiB (0: the kernel's default), receiver work per image
// in microseconds.
void BM_ImageStream(benchmark::State& state) {
  const auto rate = static_cast<int>(state.range(0));
  const long buf = static_cast<long>(state.range(1)) * 1024;
  const auto work = std::chrono::microseconds(state.range(2));
  const std::string url = withBuffer(baseUrl(), buf);
  const std::string ch = channel("IMAGE");
  const int count = std::max(60, rate * 3);  // 3 s per run

  for (auto _ : state) {
    std::atomic<int> received{0};
    std::atomic<bool> stop{false};
    std::vector<double> latency;
    latency.reserve(static_cast<std::size_t>(count));
    std::thread receiver([&] {
      LcmBus rx(url);
      rx.setQueueCapacity(count);  // measure socket loss, not LCM's per-subscription queue
      deformservo::Subscriber<deformservo::CameraImage> sub(
          rx, ch, [&](const deformservo::CameraImage& img) {
            latency.push_back(
                static_cast<double>(deformservo::wallClockUtime() - img.header.utime));
            received.fetch_add(1);
            if (work.count() > 0) {
              const auto until = Clock::now() + work;
              while (Clock::now() < until) {
              }
            }
          });
      while (!stop) rx.handle(10ms);
    });
    std::this_thread::sleep_for(100ms);
    {
      LcmBus tx(baseUrl());
      deformservo::Publisher<deformservo::CameraImage> pub(tx, ch);
      deformservo::CameraImage img = makeImage();
      const auto period = std::chrono::nanoseconds(1'000'000'000 / rate);
      auto next = Clock::now();
      for (int i = 0; i < count; ++i) {
        std::this_thread::sleep_until(next);
        next += period;
        img.header.utime = deformservo::wallClockUtime();
        pub.publish(img);
      }
    }
    const auto settle = Clock::now() + 1s;
    while (received.load() < count && Clock::now() < settle) std::this_thread::sleep_for(5ms);
    stop = true;
    receiver.join();
    state.counters["sent"] = count;
    state.counters["received"] = received.load();
    state.counters["lost"] = count - received.load();
    reportLatency(state, latency, "lat_");
  }
}
BENCHMARK(BM_ImageStream)
    ->ArgNames({"hz", "rcvbuf_kib", "work_us"})
    ->Args({30, 0, 0})
    ->Args({250, 0, 0})
    ->Args({250, 0, 3000})
    ->Args({30, 208, 0})  // what recv_buf_size gets where net.core.rmem_max is the default
    ->Args({250, 208, 0})
    ->Args({30, 4096, 0})
    ->Args({250, 4096, 0})
    ->Args({250, 4096, 3000})
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
