// The loop of the four processes at 250 Hz, next to raw LCM over the same number of hops:
//   BM_SystemLoop  deformservo-track, -estimate and -command as child processes on udpm; this
//                  program is the sim (the Sim component): it publishes a tick's messages, waits
//                  for the COMMAND of that tick, steps, and starts the next tick on the 4 ms
//                  clock. Latency: publishing the tick's first message -> COMMAND received.
//   BM_RawRing     the same 4 hops with raw LCM (bench_transport's ring: 3 relay threads, each
//                  on its own LCM instance, small messages), paced at the same 250 Hz.
// Counters: p50, p99, p99.9, max in microseconds; lost = ticks without an answer in 200 ms.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstring>
#include <set>
#include <spawn.h>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include <benchmark/benchmark.h>

#include <deformservo/system/components.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

#include "ring_relay.hpp"

extern char** environ;

namespace {

using namespace std::chrono_literals;
using namespace deformservo;
using Clock = std::chrono::steady_clock;
constexpr auto kPeriod = 4000us;  // 250 Hz

std::string benchUrl(int port) {
  return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0&recv_buf_size=4194304";
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

void report(benchmark::State& state, const std::vector<double>& us, std::int64_t lost) {
  state.counters["p50_us"] = percentile(us, 0.5);
  state.counters["p99_us"] = percentile(us, 0.99);
  state.counters["p999_us"] = percentile(us, 0.999);
  state.counters["max_us"] = us.empty() ? 0.0 : *std::max_element(us.begin(), us.end());
  state.counters["lost"] = static_cast<double>(lost);
}

pid_t spawn(const std::string& exe, const std::vector<std::string>& args) {
  std::vector<char*> argv{const_cast<char*>(exe.c_str())};
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

void BM_SystemLoop(benchmark::State& state) {
  SystemConfig cfg;
  cfg.scene = "foam";
  cfg.duration = 600.0;
  cfg.lcm_url = benchUrl(7901);
  const std::vector<std::string> flags = toFlags(cfg);
  std::vector<pid_t> children;
  for (const char* n : {"track", "estimate", "command"})
    children.push_back(spawn(std::string(DEFORMSERVO_BIN_DIR) + "/deformservo-" + n, flags));

  std::unique_ptr<Sim> sim = makeSim(cfg);
  LcmBus bus(cfg.lcm_url);
  Publisher<RobotState> state_pub(bus, std::string(channels::kRobotState));
  Publisher<MarkersTruth> truth_pub(bus, std::string(channels::kMarkersTruth));
  Publisher<Tick> tick_pub(bus, std::string(channels::kTick));
  Subscriber<Command> commands(bus, std::string(channels::kCommand));
  std::set<std::string> running;
  Subscriber<ProcessStatus> peers(bus, std::string(channels::kStatus), [&](const ProcessStatus& s) {
    if (s.state == ProcessState::kRunning) running.insert(s.process);
  });
  const auto give_up = Clock::now() + 10s;
  while (running.size() < 3 && Clock::now() < give_up) bus.handle(20ms);
  if (running.size() < 3) state.SkipWithError("the processes did not start");

  std::vector<double> us;
  us.reserve(100000);
  std::int64_t lost = 0;
  Tick tick;
  auto next = Clock::now();
  for (auto _ : state) {
    const std::int64_t t = sim->tick();
    const auto t0 = Clock::now();
    truth_pub.publish(sim->truth());
    state_pub.publish(sim->state());
    tick.tick = t;
    tick_pub.publish(tick);
    while (!(commands.latest() && commands.latest()->tick == t)) {
      if (Clock::now() - t0 > 200ms) {
        ++lost;
        break;
      }
      bus.handle(5ms);
    }
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    sim->step(commands.latest());
    next += kPeriod;
    std::this_thread::sleep_until(next);
  }
  report(state, us, lost);
  for (pid_t p : children) kill(p, SIGTERM);
  for (pid_t p : children) waitpid(p, nullptr, 0);
}
BENCHMARK(BM_SystemLoop)->Iterations(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

void BM_RawRing(benchmark::State& state) {
  const std::string url = benchUrl(7902);
  auto name = [](int i) { return "SYSBENCH_RING" + std::to_string(i); };
  std::vector<std::unique_ptr<bench::RingRelay>> relays;
  for (int i = 0; i < 3; ++i)
    relays.push_back(std::make_unique<bench::RingRelay>(url, name(i), name(i + 1),
                                                        std::vector<std::uint8_t>(64, 0)));
  LcmBus bus(url);
  std::int64_t seq = 0, got = -1;
  bus.subscribe(name(3),
                [&](const ReceivedMessage& m) { std::memcpy(&got, m.data + m.size - 8, 8); });
  std::this_thread::sleep_for(100ms);
  std::vector<std::uint8_t> bytes(64, 0);
  std::vector<double> us;
  us.reserve(100000);
  std::int64_t lost = 0;
  auto next = Clock::now();
  for (auto _ : state) {
    ++seq;
    std::memcpy(bytes.data() + bytes.size() - 8, &seq, 8);  // tag the tail
    const auto t0 = Clock::now();
    bus.publish(name(0), bytes.data(), bytes.size());
    while (got != seq) {
      if (Clock::now() - t0 > 200ms) {
        ++lost;
        break;
      }
      bus.handle(5ms);
    }
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    next += kPeriod;
    std::this_thread::sleep_until(next);
  }
  report(state, us, lost);
}
BENCHMARK(BM_RawRing)->Iterations(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
