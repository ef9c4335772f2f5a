#!/usr/bin/env bash
# The client stands alone: a CMake project that uses only semmap's client library (no PCL,
# OpenCV or OctoMap found or linked) builds, links none of those libraries, and talks to a real
# semmapd.
# Usage: client_project.sh SOURCE_DIR BUILD_DIR "EXTRA_FLAGS"
set -euo pipefail
src=$1
build=$2
flags=$3
work=$(mktemp -d)
pid=""
cleanup() {
  if [ -n "$pid" ]; then kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

cmake -S "$src/tests/client_project" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Debug \
  -DSEMMAP_SOURCE_DIR="$src" -DSEMMAP_LIBRARY_DIR="$build/lib" -DSEMMAP_EXTRA_FLAGS="$flags" \
  > "$work/configure.log" || { cat "$work/configure.log"; exit 1; }
cmake --build "$work/build" > "$work/build.log" || { cat "$work/build.log"; exit 1; }

status=0
if ldd "$work/build/consumer" | grep -Ei 'libpcl|libopencv|liboctomap|liboctomath'; then
  echo "FAIL: the client's consumer links the libraries above" >&2
  status=1
else
  echo "ok: the client's consumer links no PCL, OpenCV or OctoMap"
fi

"$build/bin/semmapd" --port 0 --data-dir "$work/data" --web-root none > "$work/semmapd.log" 2>&1 &
pid=$!
url=""
for _ in $(seq 1 100); do
  url=$(grep -o 'http://127.0.0.1:[0-9]*/' "$work/semmapd.log" | head -1 || true)
  [ -n "$url" ] && break
  sleep 0.1
done
if [ -z "$url" ]; then
  echo "FAIL: semmapd did not start" >&2
  cat "$work/semmapd.log" >&2
  exit 1
fi
"$work/build/consumer" "${url%/}" || status=1
exit $status
