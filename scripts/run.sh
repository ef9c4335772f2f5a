#!/usr/bin/env bash
# Installs what is missing, builds semmap (Release) into build/, starts semmapd on its embedded
# defaults (127.0.0.1:8080, data in ./semmap-data) and replays a synthetic demo sequence into
# the session "demo", so that the viewer and the CLI have a map to show at once. Extra
# arguments go to semmapd. SEMMAP_NO_DEMO=1 starts the server without the replay.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DSEMMAP_BUILD_TESTS=OFF
cmake --build build -j2

# Where the server will listen, from the arguments that say so.
host=127.0.0.1
port=8080
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  case "${args[$i]}" in
    --host) host=${args[$((i + 1))]:-$host} ;;
    --host=*) host=${args[$i]#--host=} ;;
    --port) port=${args[$((i + 1))]:-$port} ;;
    --port=*) port=${args[$i]#--port=} ;;
  esac
done
[ "$host" = "0.0.0.0" ] && host=127.0.0.1
export SEMMAP_SERVER="http://$host:$port"

build/bin/semmapd "$@" &
server=$!
# Ctrl-C stops the server; so does a failed demo step, which ends this script (set -e).
trap 'kill -TERM "$server" 2>/dev/null || true' INT TERM EXIT
if ! build/bin/semmap health --wait 30 >/dev/null; then
  wait "$server" || true
  exit 1
fi

if [ "${SEMMAP_NO_DEMO:-0}" != "1" ]; then
  demo=build/demo-sequence
  if [ ! -f "$demo/rgb.txt" ]; then
    build/bin/semmap-data synth --out "$demo" --frames 48 >/dev/null
  fi
  # --resume makes the replay idempotent: a second start posts nothing again.
  build/bin/semmap replay "$demo" --name demo --resume --rate 10
  build/bin/semmap --session demo grid set "$demo/grid.yaml"
  echo
  echo "semmap: the demo session is in the map. Open $SEMMAP_SERVER/ or ask:"
  echo "  build/bin/semmap --session demo objects"
  echo "  build/bin/semmap --session demo nearest oven --from 0,0,0"
  echo "  build/bin/semmap --session demo goal oven"
fi
status=0
wait "$server" || status=$?
# A signal ends the first wait while the server is still finishing its frames.
if kill -0 "$server" 2>/dev/null; then wait "$server" || status=$?; fi
exit "$status"
