#pragma once
// One stage of a raw LCM ring for the latency benchmarks: on its own thread and LCM instance it
// republishes every message it receives on `in` as its own message on `out`, carrying the last
// 8 bytes (the sender's sequence tag) over to the tail of its message.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include <deformservo/transport/bus.hpp>

namespace deformservo::bench {

class RingRelay {
 public:
  /// bytes: the message this stage sends (>= 8 bytes; its last 8 carry the tag).
  RingRelay(const std::string& url, std::string in, std::string out,
            std::vector<std::uint8_t> bytes)
      : bus_(url), in_(std::move(in)), out_(std::move(out)), bytes_(std::move(bytes)) {
    bus_.subscribe(in_, [this](const ReceivedMessage& m) {
      std::memcpy(bytes_.data() + bytes_.size() - 8, m.data + m.size - 8, 8);
      bus_.publish(out_, bytes_.data(), bytes_.size());
    });
    thread_ = std::thread([this] {
      while (!stop_) bus_.handle(std::chrono::milliseconds(10));
    });
  }
  RingRelay(const RingRelay&) = delete;
  RingRelay& operator=(const RingRelay&) = delete;
  ~RingRelay() {
    stop_ = true;
    thread_.join();
  }

 private:
  LcmBus bus_;
  std::string in_, out_;
  std::vector<std::uint8_t> bytes_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace deformservo::bench
