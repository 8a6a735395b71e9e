#!/usr/bin/env bash
# Installs, from Debian's archive, whatever ctrlgen needs that is missing.
# Runs apt-get only when something is missing; needs root (or sudo).
set -euo pipefail

packages=(
  g++ cmake make pkg-config
  libginac-dev libeigen3-dev libfmt-dev libtomlplusplus-dev nlohmann-json3-dev
  googletest libgtest-dev libbenchmark-dev
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib
  qemu-system-arm
  valgrind
  gnuplot-nox
  python3 cppcheck
  python3-dev python3-numpy python3-scipy python3-matplotlib python3-pil python3-pybind11 pybind11-dev
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: everything is installed"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -q
$sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
