#!/usr/bin/env bash
# Installs what is missing, checks formatting, builds semmap with AddressSanitizer and
# UndefinedBehaviorSanitizer (warnings as errors) into build/sanitize/ and runs every test.
# Tests that need the recorded cabinet data read it from ../shared/data (or SEMMAP_DATA_DIR /
# SEMMAP_CABINET_DIR) and skip with a message when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh

echo "== clang-format"
files=$(git ls-files '*.cpp' '*.h')
if ! clang-format --dry-run --Werror $files; then
  echo "clang-format: the files above need formatting (clang-format -i)" >&2
  exit 1
fi

echo "== build (address + undefined-behaviour sanitizers)"
build=build/sanitize
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSEMMAP_SANITIZE=ON \
  -DSEMMAP_WERROR=ON -DSEMMAP_BUILD_BENCHMARKS=ON
cmake --build "$build" -j2

echo "== tests"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# install-deps.sh installed PostgreSQL: its tests run here, they do not skip.
export SEMMAP_REQUIRE_POSTGRESQL=1
# ... and HAProxy, the front whose test starts it.
export SEMMAP_REQUIRE_HAPROXY=1
ctest --test-dir "$build" --output-on-failure -j2 --timeout 900
