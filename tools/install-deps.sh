#!/usr/bin/env bash
# Installs every Debian package deformservo needs to build, test and run.
# Idempotent and quick when everything is present; needs root (or sudo).
set -euo pipefail

packages=(
  cmake g++ make pkg-config
  libeigen3-dev libgtest-dev libbenchmark-dev libyaml-cpp-dev libcli11-dev nlohmann-json3-dev
  libopencv-dev libvisp-dev libbullet-dev
  liblcm-dev liblcm-bin liblcm-java libjchart2d-java default-jdk-headless
  clang-format python3 python3-venv python3-matplotlib python3-numpy python3-yaml
  python3-dask python3-distributed
  xvfb x11-apps imagemagick xdotool
)
# Python's lcm module: Debian has no python3-lcm, so PyPI's wheel goes into a venv of its own
# (installed system-wide, its lcm-gen and lcm-logger would shadow Debian's on the PATH).
venv=/opt/deformservo/venv
lcm_python=1.5.3

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ $status == "install ok installed" ]] || missing+=("$p")
done
python_ok() { "$venv/bin/python3" -c "import lcm" 2>/dev/null; }
if ((${#missing[@]} == 0)) && python_ok; then
  exit 0
fi

sudo=""
if ((EUID != 0)); then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install ${missing[*]}" >&2; exit 1; }
  sudo=sudo
fi
export DEBIAN_FRONTEND=noninteractive
if ((${#missing[@]})); then
  echo "install-deps: installing ${missing[*]}"
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
if ! python_ok; then
  echo "install-deps: Python lcm $lcm_python into $venv"
  $sudo /usr/bin/python3 -m venv "$venv"
  $sudo "$venv/bin/pip" install -q --disable-pip-version-check "lcm==$lcm_python"
fi
