#pragma once
// Latency percentiles as Google Benchmark counters, for the transport and system benchmarks.

#include <algorithm>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

namespace deformservo::bench {

/// The p-quantile of v (nearest rank); 0 for an empty v.
inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

/// Counters <prefix>p50_us, p99_us, p999_us and max_us of the latencies us (microseconds).
inline void reportLatency(benchmark::State& state, const std::vector<double>& us,
                          const std::string& prefix = {}) {
  state.counters[prefix + "p50_us"] = percentile(us, 0.5);
  state.counters[prefix + "p99_us"] = percentile(us, 0.99);
  state.counters[prefix + "p999_us"] = percentile(us, 0.999);
  state.counters[prefix + "max_us"] = us.empty() ? 0.0 : *std::max_element(us.begin(), us.end());
}

}  // namespace deformservo::bench
