#!/usr/bin/env bash
# Installs what is missing, builds semmap (Release) into build/ and starts the server on its
# embedded defaults (127.0.0.1:8080, built-in synthetic demo). Extra arguments go to the server.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DSEMMAP_BUILD_TESTS=OFF
cmake --build build -j2
exec build/bin/semmapd "$@"
