#!/usr/bin/env bash
# Installs every Debian package deformservo needs to build, test and run.
# Idempotent and quick when everything is present; needs root (or sudo).
set -euo pipefail

packages=(
  cmake g++ make pkg-config
  libeigen3-dev libgtest-dev libbenchmark-dev libyaml-cpp-dev
  libopencv-dev libvisp-dev libbullet-dev
  liblcm-dev liblcm-bin liblcm-java
  clang-format python3
)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ $status == "install ok installed" ]] || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo=""
if ((EUID != 0)); then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install ${missing[*]}" >&2; exit 1; }
  sudo=sudo
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
