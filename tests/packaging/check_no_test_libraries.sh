#!/usr/bin/env bash
# check_no_test_libraries.sh SOURCE_DIR: a packager's configure, -DINCLINO_TESTS=OFF
# -DINCLINO_BENCHMARKS=OFF with GoogleTest and Google Benchmark made unfindable, succeeds and
# generates the two binaries' targets and no reference to either library. (.ci/run builds it.)
set -euo pipefail
src=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
if ! cmake -S "$src" -B "$tmp" -G Ninja -DINCLINO_TESTS=OFF -DINCLINO_BENCHMARKS=OFF \
    -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON -DCMAKE_DISABLE_FIND_PACKAGE_benchmark=ON \
    >"$tmp/configure.log" 2>&1; then
  cat "$tmp/configure.log"
  echo "FAIL: configure without GoogleTest and Google Benchmark failed" >&2
  exit 1
fi
status=0
for target in inclino-device inclino-gateway inclino_eds; do
  if ! grep -q "^build $target: phony" "$tmp/build.ninja"; then
    echo "FAIL: no target $target" >&2
    status=1
  fi
done
if grep -n -i -E "gtest|gmock|libbenchmark|benchmark::" "$tmp/build.ninja" "$tmp/CMakeCache.txt" \
    | grep -v -E "CMAKE_DISABLE_FIND_PACKAGE_(GTest|benchmark)" | head -5 | grep .; then
  echo "FAIL: the build still references GoogleTest or Google Benchmark (above)" >&2
  status=1
fi
[ $status -eq 0 ] && echo "configured without GoogleTest and Google Benchmark: OK"
exit $status
