// The loop of the four processes at 250 Hz, next to raw LCM over the same hops:
//   BM_SystemLoop  deformservo-track, -estimate and -command as child processes on udpm; this
//                  program is the sim (the Sim component): it publishes a tick's messages, waits
//                  for the COMMAND of that tick, steps, and starts the next tick on the 4 ms
//                  clock. Latency: publishing the tick's first message -> COMMAND received.
//   BM_RawLoop     raw LCM carrying the loop's traffic: three stage processes (this program run
//                  as `bench_system --raw-stage URL IN,... OUT:BYTES,...`) subscribe to the
//                  channels of track, estimate and command and, once per tick with all their
//                  inputs, publish zero-filled messages of the loop's sizes on the loop's
//                  channels; this program publishes MARKERS_TRUTH, ROBOT_STATE and TICK of the
//                  loop's sizes. The same messages, subscriptions and hops, no decoding and no
//                  work: what LCM itself costs the loop.
//   BM_Paired      BM_SystemLoop and BM_RawLoop at once, each at 250 Hz, 2 ms apart (which one
//                  goes first alternates), so that both see the same machine (load changes
//                  between runs of minutes here).
//   BM_RawRing     a ring of 4 hops with one 64-byte message each (bench_transport's ring:
//                  3 relay threads in this process, each on its own LCM instance).
//   BM_RawRingProcesses  the same ring with each relay a stage process of its own.
//   BM_ComponentWork  the loop's components in this process without LCM: their CPU work.
// Each starts timing after 250 untimed ticks. Counters: p50, p99, p99.9, max in microseconds;
// lost = ticks without an answer in 200 ms (counted in the percentiles as 200 ms).

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstring>
#include <map>
#include <set>
#include <spawn.h>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include <deformservo/system/components.hpp>
#include <deformservo/system/embedded.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>
#include <deformservo/transport/translation.hpp>

#include "latency.hpp"
#include "ring_relay.hpp"

extern char** environ;

namespace {

using namespace std::chrono_literals;
using namespace deformservo;
using Clock = std::chrono::steady_clock;
constexpr auto kPeriod = 4000us;  // 250 Hz
constexpr auto kTimeout = 200ms;  // a tick without an answer by then is lost
constexpr int kWarmUp = 250;      // untimed ticks (1 s) before the timed ones

using Message = std::pair<std::string, std::vector<std::uint8_t>>;  // channel, bytes

std::string benchUrl(int port) {
  return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0&recv_buf_size=4194304";
}

using bench::percentile;

/// Latencies of one system in a run.
struct Latencies {
  std::vector<double> us;
  std::int64_t lost = 0;

  Latencies() { us.reserve(100000); }
  void report(benchmark::State& state, const std::string& prefix = {}) const {
    bench::reportLatency(state, us, prefix);
    state.counters[prefix + "lost"] = static_cast<double>(lost);
  }
};

pid_t spawn(const std::string& exe, const std::vector<std::string>& args) {
  std::vector<char*> argv{const_cast<char*>(exe.c_str())};
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

/// Spawns exe into children; false (nothing added) when it cannot be started.
bool spawnInto(std::vector<pid_t>& children, const std::string& exe,
               const std::vector<std::string>& args) {
  const pid_t pid = spawn(exe, args);
  if (pid <= 0) return false;
  children.push_back(pid);
  return true;
}

void stop(std::vector<pid_t>& children) {
  for (pid_t p : children) kill(p, SIGTERM);
  for (pid_t p : children) waitpid(p, nullptr, 0);
  children.clear();
}

/// Handles bus until done() or kTimeout after t0; records the latency (or a loss).
template <typename Done>
void await(Bus& bus, Clock::time_point t0, Done&& done, Latencies& lat) {
  while (!done()) {
    if (Clock::now() - t0 > kTimeout) {
      ++lat.lost;
      break;
    }
    bus.handle(5ms);
  }
  lat.us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
}

SystemConfig loopConfig() {
  SystemConfig cfg;
  cfg.scene = "foam";
  cfg.duration = 600.0;
  cfg.lcm_url = benchUrl(7901);
  return cfg;
}

/// The four processes: track, estimate and command as children, the sim in this process.
class ProcessLoop {
 public:
  ProcessLoop() : cfg_(loopConfig()), sim_(makeSim(cfg_)), bus_(cfg_.lcm_url) {
    for (const char* n : {"track", "estimate", "command"})
      spawned_ &= spawnInto(children_, std::string(DEFORMSERVO_BIN_DIR) + "/deformservo-" + n,
                            toFlags(cfg_));
  }
  ~ProcessLoop() { stop(children_); }

  /// Waits until the three processes are running, then runs `warm_up` untimed ticks.
  bool ready(int warm_up) {
    if (!spawned_) return false;
    std::set<std::string> running;
    Subscriber<ProcessStatus> peers(bus_, std::string(channels::kStatus),
                                    [&](const ProcessStatus& s) {
                                      if (s.state == ProcessState::kRunning)
                                        running.insert(s.process);
                                    });
    const auto give_up = Clock::now() + 10s;
    while (running.size() < 3 && Clock::now() < give_up) bus_.handle(20ms);
    if (running.size() < 3) return false;
    Latencies untimed;
    for (int i = 0; i < warm_up; ++i) tick(untimed);
    return untimed.lost == 0;
  }

  /// One tick: the sim's messages, the COMMAND back (timed), the step.
  void tick(Latencies& lat) {
    const std::int64_t t = sim_->tick();
    const auto t0 = Clock::now();
    truth_pub_.publish(sim_->truth());
    state_pub_.publish(sim_->state());
    tick_.tick = t;
    tick_pub_.publish(tick_);
    await(
        bus_, t0, [&] { return commands_.latest() && commands_.latest()->tick == t; }, lat);
    sim_->step(commands_.latest());
  }

 private:
  SystemConfig cfg_;
  std::unique_ptr<Sim> sim_;
  std::vector<pid_t> children_;
  bool spawned_ = true;
  LcmBus bus_;
  Publisher<RobotState> state_pub_{bus_, std::string(channels::kRobotState)};
  Publisher<MarkersTruth> truth_pub_{bus_, std::string(channels::kMarkersTruth)};
  Publisher<Tick> tick_pub_{bus_, std::string(channels::kTick)};
  Subscriber<Command> commands_{bus_, std::string(channels::kCommand)};
  Tick tick_;
};

/// A raw stage's channels: it steps when every input carries the same new tag.
struct StageSpec {
  std::vector<std::string> inputs;
  std::vector<std::pair<std::string, std::size_t>> outputs;  // channel, bytes
};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::size_t from = 0;
  for (std::size_t at; (at = s.find(sep, from)) != std::string::npos; from = at + 1)
    parts.push_back(s.substr(from, at - from));
  parts.push_back(s.substr(from));
  return parts;
}

void tag(Message& m, std::int64_t t) { std::memcpy(m.second.data() + m.second.size() - 8, &t, 8); }

/// Raw LCM: stage processes, and this process sending `sends` and waiting for `answer`; every
/// message carries the tick's tag in its last 8 bytes.
class RawSystem {
 public:
  RawSystem(const std::string& url, const std::vector<StageSpec>& stages,
            std::vector<Message> sends, const std::string& answer)
      : bus_(url), sends_(std::move(sends)) {
    for (const StageSpec& st : stages) {
      std::string in, out;
      for (const std::string& c : st.inputs) in += (in.empty() ? "" : ",") + c;
      for (const auto& [c, n] : st.outputs)
        out += (out.empty() ? "" : ",") + c + ":" + std::to_string(n);
      spawned_ &= spawnInto(children_, "/proc/self/exe", {"--raw-stage", url, in, out});
    }
    bus_.subscribe(
        answer, [this](const ReceivedMessage& m) { std::memcpy(&got_, m.data + m.size - 8, 8); });
  }
  ~RawSystem() { stop(children_); }

  /// Pings until the stages answer (each has subscribed), then runs `warm_up` untimed ticks.
  bool ready(int warm_up) {
    if (!spawned_) return false;
    const auto give_up = Clock::now() + 10s;
    while (got_ != seq_ && Clock::now() < give_up) {
      publish();  // a new tag each time: a stage that missed one message steps on the next
      bus_.handle(50ms);
    }
    if (got_ != seq_) return false;
    Latencies untimed;
    for (int i = 0; i < warm_up; ++i) tick(untimed);
    return untimed.lost == 0;
  }

  void tick(Latencies& lat) {
    const auto t0 = Clock::now();
    publish();
    await(
        bus_, t0, [&] { return got_ == seq_; }, lat);
  }

 private:
  void publish() {
    ++seq_;
    for (Message& m : sends_) {
      tag(m, seq_);
      bus_.publish(m.first, m.second.data(), m.second.size());
    }
  }

  LcmBus bus_;
  std::vector<Message> sends_;
  std::vector<pid_t> children_;
  bool spawned_ = true;
  std::int64_t seq_ = 0, got_ = -1;
};

/// The encoded size of each channel's message in the loop's system (a few embedded ticks).
std::map<std::string, std::size_t> loopMessageSizes() {
  SystemConfig cfg = loopConfig();
  cfg.duration = 0.2;
  std::map<std::string, std::size_t> sizes;
  std::vector<std::uint8_t> bytes;
  std::string error;
  auto size = [&](std::string_view channel, const auto& value) {
    LcmType<std::decay_t<decltype(value)>> scratch;
    if (!encode(value, &scratch, &bytes, &error)) throw std::runtime_error(error);
    sizes[std::string(channel)] = bytes.size();
  };
  runEmbedded(cfg, [&](const EmbeddedTick& t) {
    size(channels::kMarkersTruth, t.truth);
    size(channels::kRobotState, t.state);
    size(channels::kFeaturePoints, t.points);
    size(channels::kJacobian, t.jacobian);
    size(channels::kCommand, t.command);
    size(channels::kDeformation, t.deformation);
    Tick tick;
    tick.tick = t.state.tick;
    size(channels::kTick, tick);
  });
  return sizes;
}

/// BM_RawLoop's system: the loop's channels, sizes and subscriptions.
std::unique_ptr<RawSystem> rawLoop() {
  const std::map<std::string, std::size_t> n = loopMessageSizes();
  using namespace channels;
  auto ch = [](std::string_view c) { return std::string(c); };
  auto out = [&](std::string_view c) { return std::make_pair(ch(c), n.at(ch(c))); };
  const std::vector<StageSpec> stages = {
      {{ch(kMarkersTruth), ch(kRobotState)}, {out(kFeaturePoints)}},  // track
      {{ch(kRobotState), ch(kFeaturePoints)}, {out(kJacobian)}},      // estimate
      {{ch(kRobotState), ch(kFeaturePoints), ch(kJacobian)},          // command
       {out(kCommand), out(kDeformation)}},
  };
  std::vector<Message> sends;
  for (std::string_view c : {kMarkersTruth, kRobotState, kTick})
    sends.emplace_back(ch(c), std::vector<std::uint8_t>(n.at(ch(c)), 0));
  return std::make_unique<RawSystem>(benchUrl(7904), stages, std::move(sends), ch(kCommand));
}

/// Runs tick() every period for the benchmark's iterations.
template <typename Tick>
void paced(benchmark::State& state, Tick&& tick) {
  auto next = Clock::now();
  for (auto _ : state) {
    tick(next);
    next += kPeriod;
    std::this_thread::sleep_until(next);
  }
}

void BM_SystemLoop(benchmark::State& state) {
  ProcessLoop loop;
  if (!loop.ready(kWarmUp)) state.SkipWithError("the processes did not start");
  Latencies lat;
  paced(state, [&](Clock::time_point) { loop.tick(lat); });
  lat.report(state);
}
BENCHMARK(BM_SystemLoop)->Iterations(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

void BM_RawLoop(benchmark::State& state) {
  std::unique_ptr<RawSystem> raw = rawLoop();
  if (!raw->ready(kWarmUp)) state.SkipWithError("the raw stage processes did not answer");
  Latencies lat;
  paced(state, [&](Clock::time_point) { raw->tick(lat); });
  lat.report(state);
}
BENCHMARK(BM_RawLoop)->Iterations(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

void BM_Paired(benchmark::State& state) {
  ProcessLoop loop;
  std::unique_ptr<RawSystem> raw = rawLoop();
  if (!loop.ready(kWarmUp) || !raw->ready(kWarmUp))
    state.SkipWithError("the processes did not start");
  Latencies lat_loop, lat_raw;
  bool loop_first = true;  // alternate, so that neither always follows the other's tick
  paced(state, [&](Clock::time_point start) {
    if (loop_first)
      loop.tick(lat_loop);
    else
      raw->tick(lat_raw);
    std::this_thread::sleep_until(start + kPeriod / 2);
    if (loop_first)
      raw->tick(lat_raw);
    else
      loop.tick(lat_loop);
    loop_first = !loop_first;
  });
  lat_loop.report(state, "loop_");
  lat_raw.report(state, "raw_");
  const double raw_p99 = percentile(lat_raw.us, 0.99);
  state.counters["p99_ratio"] = raw_p99 > 0.0 ? percentile(lat_loop.us, 0.99) / raw_p99 : 0.0;
}
BENCHMARK(BM_Paired)->Iterations(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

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
  Message first{name(0), std::vector<std::uint8_t>(64, 0)};
  auto tick = [&](Latencies& lat) {
    tag(first, ++seq);
    const auto t0 = Clock::now();
    bus.publish(first.first, first.second.data(), first.second.size());
    await(
        bus, t0, [&] { return got == seq; }, lat);
  };
  Latencies untimed, lat;
  for (int i = 0; i < kWarmUp; ++i) tick(untimed);
  if (untimed.lost > 0) state.SkipWithError("the relay threads did not answer");
  paced(state, [&](Clock::time_point) { tick(lat); });
  lat.report(state);
}
BENCHMARK(BM_RawRing)->Iterations(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

void BM_RawRingProcesses(benchmark::State& state) {
  auto name = [](int i) { return "SYSBENCH_PRING" + std::to_string(i); };
  std::vector<StageSpec> stages;
  for (int i = 0; i < 3; ++i) stages.push_back({{name(i)}, {{name(i + 1), 64}}});
  RawSystem ring(benchUrl(7903), stages, {{name(0), std::vector<std::uint8_t>(64, 0)}}, name(3));
  if (!ring.ready(kWarmUp)) state.SkipWithError("the relay processes did not answer");
  Latencies lat;
  paced(state, [&](Clock::time_point) { ring.tick(lat); });
  lat.report(state);
}
BENCHMARK(BM_RawRingProcesses)->Iterations(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

/// Microseconds of wall time per call, accumulated.
struct Timer {
  double us = 0.0;
  template <typename F>
  void time(F&& f) {
    const auto t0 = Clock::now();
    f();
    us += std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
  }
};

/// Encodes value and decodes it `receivers` times, as the loop's publisher and subscribers do.
template <typename T>
void translate(const T& value, int receivers, Timer& t) {
  static LcmType<T> scratch;
  static std::vector<std::uint8_t> bytes;
  static T back;
  t.time([&] {
    encode(value, &scratch, &bytes, nullptr);
    for (int i = 0; i < receivers; ++i)
      decode<T>(bytes.data(), bytes.size(), &scratch, &back, nullptr);
  });
}

// The work of BM_SystemLoop's components per tick in one process, without LCM: what the loop's
// hops do beyond BM_RawLoop's (the step of each component, and encoding each message once and
// decoding it once per subscriber). Counters in microseconds per tick.
void BM_ComponentWork(benchmark::State& state) {
  ComponentLoop loop = makeLoop(loopConfig());
  Sim& sim = *loop.sim;
  Tick tick;
  Timer t_track, t_estimate, t_law, t_messages;
  for (auto _ : state) {
    const std::int64_t t = sim.tick();
    tick.tick = t;
    translate(sim.truth(), 1, t_messages);
    translate(sim.state(), 3, t_messages);
    translate(tick, 0, t_messages);
    bool have = false;
    t_track.time([&] { have = loop.track->step(t, &sim.truth(), sim.image(), loop.points); });
    translate(loop.points, 2, t_messages);
    if (have)
      t_estimate.time([&] { loop.estimate->step(loop.points, sim.state(), loop.jacobian); });
    translate(loop.jacobian, 1, t_messages);
    t_law.time([&] {
      loop.law->step(t, &sim.state(), have ? &loop.points : nullptr,
                     have ? &loop.jacobian : nullptr, loop.command, loop.deformation);
    });
    translate(loop.command, 1, t_messages);
    translate(loop.deformation, 0, t_messages);
    loop.advance();
  }
  const auto n = static_cast<double>(state.iterations());
  state.counters["track_us"] = t_track.us / n;
  state.counters["estimate_us"] = t_estimate.us / n;
  state.counters["law_us"] = t_law.us / n;
  state.counters["messages_us"] = t_messages.us / n;
}
BENCHMARK(BM_ComponentWork)->Iterations(5000)->Unit(benchmark::kMicrosecond);

std::atomic<bool> g_stage_stop{false};

/// `bench_system --raw-stage URL IN[,IN...] OUT:BYTES[,OUT:BYTES...]`: keeps the newest tag of
/// each input; when every input carries the same new tag it publishes each output (zeros with
/// that tag at the tail), as the processes step once per tick with all their inputs.
int stageMain(const std::string& url, const std::string& in, const std::string& out) {
  std::signal(SIGTERM, [](int) { g_stage_stop = true; });
  LcmBus bus(url);
  const std::vector<std::string> inputs = split(in, ',');
  std::vector<Message> outputs;
  for (const std::string& o : split(out, ',')) {
    const std::size_t colon = o.rfind(':');
    outputs.emplace_back(o.substr(0, colon),
                         std::vector<std::uint8_t>(std::stoul(o.substr(colon + 1)), 0));
  }
  std::vector<std::int64_t> tags(inputs.size(), -1);
  std::int64_t done = -1;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    bus.subscribe(inputs[i], [&, i](const ReceivedMessage& m) {
      std::memcpy(&tags[i], m.data + m.size - 8, 8);
      if (tags[i] == done ||
          std::any_of(tags.begin(), tags.end(), [&](std::int64_t t) { return t != tags[i]; }))
        return;
      done = tags[i];
      for (Message& o : outputs) {
        tag(o, done);
        bus.publish(o.first, o.second.data(), o.second.size());
      }
    });
  }
  while (!g_stage_stop) bus.handle(10ms);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 5 && std::strcmp(argv[1], "--raw-stage") == 0)
    return stageMain(argv[2], argv[3], argv[4]);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
