#!/usr/bin/env bash
# Installs every Debian bookworm package advshield needs. Idempotent: packages already
# present are left alone. Run as root (or with sudo available).
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  # style and lint checks of the C++ sources, and clang with libFuzzer for the fuzz targets (scripts/test.sh)
  clang-format-14 clang-tidy-14 clang-14 libclang-rt-14-dev
  # numerics and parallelism
  libeigen3-dev libnlopt-cxx-dev libnlopt-dev libtbb-dev libopenblas-dev libopenblas0-openmp
  # simulators (libqhull-dev: Debian's MuJoCo CMake config needs its include dir)
  libmujoco-dev libqhull-dev
  # learning (libtorch for training; python3-torch to make TorchScript test fixtures)
  libtorch-dev
  # tcmalloc, the CLI's allocator: libtorch's many small tensors make glibc's malloc a tenth of a
  # training step (docs/benchmarks.md "Off-policy training throughput")
  libgoogle-perftools-dev
  # io and cli
  libhdf5-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libfmt-dev
  # ODE integration for the F16 RK45 simulator
  libboost-dev
  # linear programming: exact recoverability checks and the MPC fallback of linear envs
  libglpk-dev
  # MPI: one run spread over the ranks of a cluster job (docs/cluster.md)
  libopenmpi-dev openmpi-bin
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # reports
  gnuplot-nox
  # python side: reference checks and file readers used by tests
  python3 python3-numpy python3-h5py python3-sklearn python3-scipy python3-torch
  # the Python module (pybind11) and its tests
  python3-dev pybind11-dev python3-pybind11 python3-pytest
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"
