#!/usr/bin/env bash
# The client stands alone, installed: `cmake --install` into a temporary prefix; a CMake project
# outside the tree (tests/client_project/) builds against find_package(semmap) and against
# pkg-config semmap-client, links no PCL, OpenCV or OctoMap, and talks to the installed
# semmapd, which finds the installed viewer by default.
# Usage: client_project.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1
build=$2
work=$(mktemp -d)
pid=""
cleanup() {
  if [ -n "$pid" ]; then kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
status=0
fail() { echo "FAIL: $*" >&2; status=1; }

prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" > "$work/install.log" || { cat "$work/install.log"; exit 1; }
for f in bin/semmapd bin/semmap bin/semmap-eval share/semmap/web/index.html \
         include/semmap/client/client.h include/semmap/proto/frame.h \
         include/semmap/core/result.h include/semmap/geometry/camera.h; do
  [ -e "$prefix/$f" ] || fail "cmake --install put no $f"
done
cmake_dir=$(dirname "$(find "$prefix" -name semmapConfig.cmake | head -1)")
pc_dir=$(dirname "$(find "$prefix" -name semmap-client.pc | head -1)")
[ -f "$cmake_dir/semmapTargets.cmake" ] || fail "no CMake package installed"
[ -f "$pc_dir/semmap-client.pc" ] || fail "no semmap-client.pc installed"
# The installed headers stand alone: none includes PCL, OpenCV, OctoMap, httplib or sqlite.
if grep -rEl '#include <(pcl/|opencv2/|octomap/|httplib|sqlite3)' "$prefix/include"; then
  fail "the installed headers above include a dependency the client must not need"
fi

PKG_CONFIG_PATH=$pc_dir cmake -S "$src/tests/client_project" -B "$work/build" -G Ninja \
  -DCMAKE_BUILD_TYPE=Debug -DCMAKE_PREFIX_PATH="$prefix" > "$work/configure.log" \
  || { cat "$work/configure.log"; exit 1; }
cmake --build "$work/build" > "$work/build.log" || { cat "$work/build.log"; exit 1; }

for exe in consumer consumer_pc; do
  if ldd "$work/build/$exe" | grep -Ei 'libpcl|libopencv|liboctomap|liboctomath'; then
    fail "$exe links the libraries above"
  else
    echo "ok: $exe links no PCL, OpenCV or OctoMap"
  fi
done

"$prefix/bin/semmapd" --port 0 --data-dir "$work/data" > "$work/semmapd.log" 2>&1 &
pid=$!
url=""
for _ in $(seq 1 100); do
  url=$(grep -o 'http://127.0.0.1:[0-9]*/' "$work/semmapd.log" | head -1 || true)
  [ -n "$url" ] && break
  sleep 0.1
done
if [ -z "$url" ]; then
  echo "FAIL: the installed semmapd did not start" >&2
  cat "$work/semmapd.log" >&2
  exit 1
fi
# The installed semmapd serves the installed viewer without being told where it is.
curl --noproxy '*' -fsS "$url" -o "$work/index.html" || fail "GET / failed"
cmp -s "$work/index.html" "$prefix/share/semmap/web/index.html" \
  || fail "GET / is not the installed viewer's index.html"
curl --noproxy '*' -fsS "${url}healthz" > /dev/null || fail "GET /healthz failed"
for exe in consumer consumer_pc; do
  "$work/build/$exe" "${url%/}" "$exe" || fail "$exe against the installed semmapd"
done
kill "$pid"
wait "$pid" || fail "semmapd did not stop cleanly on SIGTERM"
pid=""
[ $status -eq 0 ] && echo "ok: installed package, find_package, pkg-config and semmapd"
exit $status
