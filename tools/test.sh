#!/usr/bin/env bash
# The one test command: installs dependencies, configures, builds and runs every test.
#   tools/test.sh              release build in build/
#   tools/test.sh --sanitize   address+undefined sanitizer build in build-asan/
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh

build=build
extra=()
if [[ ${1:-} == --sanitize ]]; then
  build=build-asan
  # Debug keeps assertions (Eigen bounds checks); -O1 keeps Eigen fast enough under ASan.
  extra=(-DDEFORMSERVO_SANITIZE=ON -DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=-g -O1"
         -DDEFORMSERVO_BUILD_BENCH=OFF)
fi
jobs=$(nproc)
cmake -S . -B "$build" "${extra[@]}" >/dev/null
cmake --build "$build" -j "$jobs"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
ctest --test-dir "$build" --output-on-failure -j "$jobs"
