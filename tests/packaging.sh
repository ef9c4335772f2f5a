#!/usr/bin/env bash
# The Debian packages: cpack -G DEB builds semmap-server, semmap-tools and libsemmap-client-dev;
# their contents (dpkg-deb -c) and control fields (dpkg-deb -I: dependencies from
# dpkg-shlibdeps, the configuration as a conffile) are as described in
# cmake/SemmapPackaging.cmake. The server package unpacked with dpkg -x into a temporary root
# runs: its semmapd, started with that root's configuration file and a state folder beside it,
# serves the packaged viewer without being told where it is, and /healthz, and stops on SIGTERM.
# The client package unpacked likewise builds tests/client_project/ through find_package and
# pkg-config, and both programs pass against that semmapd. The unit passes
# `systemd-analyze verify` (with no warning) where systemd-analyze exists.
# Usage: packaging.sh SOURCE_DIR BUILD_DIR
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

# gzip: the sanitized test build's binaries are large and xz would take minutes.
cpack -G DEB --config "$build/CPackConfig.cmake" -B "$work/debs" \
  -D CPACK_DEBIAN_COMPRESSION_TYPE=gzip > "$work/cpack.log" 2>&1 || { cat "$work/cpack.log"; exit 1; }

deb() { ls "$work/debs/$1"_*.deb 2>/dev/null | head -1; }
for p in semmap-server semmap-tools libsemmap-client-dev; do
  [ -n "$(deb $p)" ] || { cat "$work/cpack.log"; echo "FAIL: no $p package" >&2; exit 1; }
  dpkg-deb -c "$(deb $p)" | awk '{print $6}' | sed 's|^\./|/|' > "$work/$p.files"
  dpkg-deb -I "$(deb $p)" > "$work/$p.info"
  echo "== $p: $(wc -l < "$work/$p.files") entries"
  grep -E '^ (Package|Version|Architecture|Section):' "$work/$p.info"
done

has() {  # has PACKAGE PATH...
  local p=$1
  shift
  for f in "$@"; do grep -qx "$f" "$work/$p.files" || fail "$p holds no $f"; done
}
lacks() {  # lacks PACKAGE REGEX
  if grep -E "$2" "$work/$1.files"; then fail "$1 holds the files above"; fi
}
has semmap-server /usr/bin/semmapd /usr/share/semmap/web/index.html \
  /usr/lib/systemd/system/semmapd.service /etc/semmap/semmapd.json \
  /usr/share/semmap/haproxy/semmap-front.cfg /usr/share/semmap/haproxy/semmap-fleet.cfg
lacks semmap-server '/usr/bin/semmap$|/usr/bin/semmap-eval|/usr/include|\.a$'
has semmap-tools /usr/bin/semmap /usr/bin/semmap-eval
lacks semmap-tools 'semmapd|/usr/share/semmap|/usr/include|/etc/'
has libsemmap-client-dev /usr/include/semmap/client/client.h /usr/include/semmap/proto/frame.h \
  /usr/include/semmap/core/result.h /usr/include/semmap/geometry/camera.h \
  /usr/lib/libsemmap_client.a /usr/lib/libsemmap_proto.a /usr/lib/libsemmap_geometry.a \
  /usr/lib/libsemmap_core.a /usr/lib/cmake/semmap/semmapConfig.cmake \
  /usr/lib/cmake/semmap/semmapTargets.cmake /usr/lib/pkgconfig/semmap-client.pc
lacks libsemmap-client-dev '/usr/bin/|/etc/|/usr/include/semmap/(mapping|segmentation|dataset)'

# Dependencies: the binaries' shared libraries as dpkg-shlibdeps found them (libc6 with a
# version, and the libraries semmapd and the CLI link); the -dev package names what its users
# compile against.
depends() { grep -E '^ Depends:' "$work/$1.info" || true; }
for p in semmap-server semmap-tools; do
  d=$(depends $p)
  echo "$p$d"
  echo "$d" | grep -qE 'libc6 \(>= [0-9.]+\)' || fail "$p: no versioned libc6 dependency"
  echo "$d" | grep -qE 'libstdc\+\+6' || fail "$p: no libstdc++6 dependency"
  echo "$d" | grep -qE 'libcpp-httplib[0-9.]+' || fail "$p: no cpp-httplib runtime dependency"
done
depends semmap-server | grep -qE 'libsqlite3-0' || fail "semmap-server: no libsqlite3-0 dependency"
depends semmap-server | grep -qE 'libopencv-core[0-9]+' || fail "semmap-server: no OpenCV dependency"
depends libsemmap-client-dev | grep -q 'libeigen3-dev' || fail "libsemmap-client-dev: no libeigen3-dev"
if depends libsemmap-client-dev | grep -Ei 'pcl|opencv|octomap'; then
  fail "libsemmap-client-dev depends on PCL, OpenCV or OctoMap"
fi
dpkg-deb -I "$(deb semmap-server)" conffiles | grep -qx /etc/semmap/semmapd.json \
  || fail "semmap-server: /etc/semmap/semmapd.json is not a conffile"

# The unit as packaged.
root=$work/root
dpkg -x "$(deb semmap-server)" "$root"
unit=$root/usr/lib/systemd/system/semmapd.service
for line in 'ExecStart=/usr/bin/semmapd --config /etc/semmap/semmapd.json' 'DynamicUser=yes' \
            'StateDirectory=semmap' 'KillSignal=SIGTERM' 'Restart=on-failure' \
            'NoNewPrivileges=yes' 'ProtectSystem=strict' 'ProtectHome=yes' 'PrivateTmp=yes'; do
  grep -qx "$line" "$unit" || fail "the unit has no line $line"
done
grep -q '"data_dir": "/var/lib/semmap"' "$root/etc/semmap/semmapd.json" \
  || fail "the configuration does not keep the maps in the StateDirectory /var/lib/semmap"

# The packaged semmapd from the unpacked root, with its configuration; the state folder and a
# free port override the file's /var/lib/semmap and 8080, as flags do.
"$root/usr/bin/semmapd" --config "$root/etc/semmap/semmapd.json" --data-dir "$work/state" \
  --port 0 > "$work/semmapd.log" 2>&1 &
pid=$!
url=""
for _ in $(seq 1 200); do
  url=$(grep -o 'http://127.0.0.1:[0-9]*/' "$work/semmapd.log" | head -1 || true)
  [ -n "$url" ] && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.1
done
if [ -z "$url" ]; then
  echo "FAIL: the packaged semmapd did not start" >&2
  cat "$work/semmapd.log" >&2
  exit 1
fi
curl --noproxy '*' -fsS "$url" -o "$work/index.html" || fail "GET / failed"
cmp -s "$work/index.html" "$root/usr/share/semmap/web/index.html" \
  || fail "GET / is not the packaged viewer's index.html"
curl --noproxy '*' -fsS "${url}healthz" | grep -q '"ok"' || fail "GET /healthz failed"
[ -f "$work/state/semmap.db" ] || fail "semmapd keeps no database in the state folder"

# A project of one's own against the unpacked client package (its CMake package and .pc file
# find their files from where they lie).
dev=$work/dev
dpkg -x "$(deb libsemmap-client-dev)" "$dev"
PKG_CONFIG_PATH=$dev/usr/lib/pkgconfig cmake -S "$src/tests/client_project" -B "$work/consumer" \
  -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_PREFIX_PATH="$dev/usr" > "$work/consumer.log" 2>&1 \
  && cmake --build "$work/consumer" >> "$work/consumer.log" 2>&1 \
  || { cat "$work/consumer.log"; fail "the client package does not build tests/client_project"; }
for exe in consumer consumer_pc; do
  if [ -x "$work/consumer/$exe" ]; then
    "$work/consumer/$exe" "${url%/}" "deb-$exe" || fail "$exe (client package) against semmapd"
  fi
done

kill -TERM "$pid"
wait "$pid" || fail "semmapd did not stop cleanly on SIGTERM"
pid=""
grep -q '"stopped"' "$work/semmapd.log" || fail "semmapd did not log its stop"

if command -v systemd-analyze > /dev/null; then
  # verify checks that ExecStart's binary exists: point it at the unpacked root's, nothing else
  # changed. Any warning (an unknown key, a bad value) counts as a failure.
  mkdir -p "$work/unit"
  sed "s|ExecStart=/usr/bin/semmapd --config /etc/semmap/|ExecStart=$root/usr/bin/semmapd --config $root/etc/semmap/|" \
    "$unit" > "$work/unit/semmapd.service"
  if ! systemd-analyze verify "$work/unit/semmapd.service" > "$work/verify.log" 2>&1 \
     || [ -s "$work/verify.log" ]; then
    cat "$work/verify.log" >&2
    fail "systemd-analyze verify"
  else
    echo "ok: systemd-analyze verify semmapd.service"
  fi
else
  echo "systemd-analyze not found: the unit's verify is skipped"
fi
[ $status -eq 0 ] && echo "ok: the Debian packages"
exit $status
