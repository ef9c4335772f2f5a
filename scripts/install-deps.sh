#!/usr/bin/env bash
# Installs every Debian package that semmap's build, tests, benchmarks, tools and web viewer
# need (chromium: the headless browser of the viewer's tests; python3-onnx and python3-numpy:
# the small ONNX models of the 2D segmentation tests; curl and python3-requests: the client
# examples; librosbag-dev, libsensor-msgs-dev, libtf2-dev and the ROS 2 headers that Debian's
# rosbag/bag.h includes: ROS 1 bags; libpng-dev and libjpeg-dev: the recording readers'
# codecs and the client's PNG frames from arrays; libpq-dev and postgresql-15: the PostgreSQL
# store and the server its tests start for themselves; python3-pytest: the Python client's
# tests; dpkg-dev and file: CPack's Debian packages and their dpkg-shlibdeps dependencies;
# systemd: systemd-analyze verify of the service unit; haproxy: the front that owns the
# client sockets, with the configuration in packaging/ and the test that starts it). Safe to run again: apt-get skips what
# is already installed.
set -euo pipefail

packages=(
  build-essential cmake ninja-build ccache pkg-config git clang-format
  libeigen3-dev libpcl-dev libopencv-dev liboctomap-dev
  libcpp-httplib-dev nlohmann-json3-dev libsqlite3-dev libyaml-cpp-dev libpng-dev libjpeg-dev
  libpq-dev postgresql-15
  libgtest-dev libgmock-dev libbenchmark-dev
  curl python3 python3-requests
  chromium
  python3-onnx python3-numpy python3-pytest
  dpkg-dev file systemd haproxy
  librosbag-dev libsensor-msgs-dev libtf2-dev libtf2-msgs-dev libgeometry-msgs-dev
  librcpputils-dev librcutils-dev libament-index-cpp-dev
)
# The web viewer's build and browser tests need node and npm; Debian's (node 18) unless this
# machine already has them from elsewhere.
command -v node >/dev/null 2>&1 || packages+=(nodejs)
command -v npm >/dev/null 2>&1 || packages+=(npm)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
echo "install-deps: installing ${missing[*]}"
"${sudo_cmd[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
