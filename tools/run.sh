#!/usr/bin/env bash
# The main job: installs dependencies, builds, and runs the default experiment embedded.
# Extra arguments go to `deformservo run`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake -S . -B build >/dev/null
cmake --build build -j "$(nproc)" --target deformservo
exec build/bin/deformservo run "$@"
