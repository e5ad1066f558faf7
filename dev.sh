#!/usr/bin/env bash
# safehull's one entry point for set-up, build, demo and tests on Debian/Ubuntu.
#   ./dev.sh demo       install dependencies, build, convert the demo robot in models/
#   ./dev.sh test       install dependencies, build, run every test
#   ./dev.sh sanitize   the same tests in an AddressSanitizer + UBSan build
#   ./dev.sh bench      build and run the benchmarks against meshoptimizer
set -euo pipefail
cd "$(dirname "$0")"

PACKAGES=(build-essential cmake pkg-config libeigen3-dev libtinyxml2-dev libassimp-dev
  libfcl-dev libccd-dev catch2 libqhull-dev libbenchmark-dev libmeshoptimizer-dev
  liburdfdom-tools)
JOBS=${JOBS:-$(nproc)}

install_dependencies() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "installing: ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo=sudo
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
}

build() {  # build DIR [cmake args...]
  local dir=$1
  shift
  cmake -S . -B "$dir" "$@" >/dev/null
  cmake --build "$dir" -j "$JOBS"
}

case "${1:-}" in
  demo)
    install_dependencies
    build build -DCMAKE_BUILD_TYPE=Release
    rm -rf out/demo_arm
    ./build/bin/safehull urdf models/demo_arm/demo_arm.urdf out/demo_arm --report out/demo_arm/report.json
    echo "converted robot: out/demo_arm/demo_arm.urdf"
    ./build/bin/safehull check models/demo_arm/demo_arm.urdf out/demo_arm/demo_arm.urdf
    ;;
  test)
    install_dependencies
    build build -DCMAKE_BUILD_TYPE=Release
    ctest --test-dir build --output-on-failure -j "$JOBS"
    ;;
  sanitize)
    install_dependencies
    build build-sanitize -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSAFEHULL_SANITIZE=ON \
      -DSAFEHULL_SKIP_SLOW_TESTS=ON
    ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
      ctest --test-dir build-sanitize --output-on-failure -j "$JOBS"
    ;;
  bench)
    install_dependencies
    build build -DCMAKE_BUILD_TYPE=Release -DSAFEHULL_BUILD_BENCH=ON
    for b in build/bin/bench_*; do "$b"; done
    ;;
  *)
    sed -n '2,7p' "$0"
    exit 2
    ;;
esac
