#!/usr/bin/env bash
# A private PostgreSQL server for the tests, in a folder of its own, on a free port of 127.0.0.1.
#   pg_test_server.sh start DIR   initdb a new folder of ${TMPDIR:-/tmp} (named in DIR/server),
#                                 start the server there, write its URI to DIR/uri (or why not to
#                                 DIR/absent when the PostgreSQL binaries are not installed, and
#                                 exit 0: the tests then skip, saying so)
#   pg_test_server.sh restart DIR pg_ctl restart -m fast, on the same port
#   pg_test_server.sh stop DIR    stop the server by the PID it wrote, then remove both folders
# PostgreSQL refuses to run as root: as root, the server runs as the postgres user. The binaries
# are those of pg_config --bindir, else the newest /usr/lib/postgresql/*/bin, else $PATH's.
set -euo pipefail

cmd=${1:?usage: pg_test_server.sh start|restart|stop DIR}
dir=${2:?usage: pg_test_server.sh start|restart|stop DIR}

find_bin() {
  local d
  if command -v pg_config >/dev/null 2>&1; then
    d=$(pg_config --bindir 2>/dev/null || true)
    if [ -x "$d/initdb" ]; then echo "$d"; return; fi
  fi
  for d in $(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V -r); do
    if [ -x "$d/initdb" ]; then echo "$d"; return; fi
  done
  if command -v initdb >/dev/null 2>&1; then dirname "$(command -v initdb)"; return; fi
}

as_owner() {
  if [ "$(id -u)" -eq 0 ]; then
    runuser -u postgres -- "$@"
  else
    "$@"
  fi
}

free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# The server's own folder: under the temporary directory, which the postgres user can reach
# whatever the permissions of the build tree, with a short path for the unix socket.
srv=$(cat "$dir/server" 2>/dev/null || true)
server_pid() { [ -n "$srv" ] && head -n 1 "$srv/data/postmaster.pid" 2>/dev/null || true; }

alive() {
  local state
  state=$(ps -o stat= -p "$1" 2>/dev/null || true)
  [ -n "$state" ] && [ "${state#Z}" = "$state" ]
}

stop_server() {
  local pid
  pid=$(server_pid)
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
    kill -INT "$pid"  # fast shutdown
    # Gone, or a zombie that nobody reaps yet: stopped either way.
    for _ in $(seq 1 300); do
      alive "$pid" || break
      sleep 0.1
    done
    if alive "$pid"; then kill -KILL "$pid"; fi
  fi
  if [ -n "$srv" ]; then rm -rf "$srv"; fi
}

case "$cmd" in
  start)
    # What a run that was interrupted left behind.
    stop_server
    rm -rf "$dir"
    mkdir -p "$dir"
    bin=$(find_bin)
    if [ -z "$bin" ]; then
      echo "the PostgreSQL server binaries (initdb, pg_ctl, postgres) are not installed" >"$dir/absent"
      exit 0
    fi
    if [ "$(id -u)" -eq 0 ]; then
      if ! id postgres >/dev/null 2>&1; then
        echo "running as root, and there is no postgres user to run PostgreSQL as" >&2
        exit 1
      fi
    fi
    srv=$(mktemp -d "${TMPDIR:-/tmp}/semmap-pg.XXXXXX")
    echo "$srv" >"$dir/server"
    if [ "$(id -u)" -eq 0 ]; then chown postgres "$srv"; fi
    as_owner "$bin/initdb" -D "$srv/data" -U postgres -A trust -E UTF8 --locale=C --no-sync \
      >"$srv/initdb.log" 2>&1 || { cat "$srv/initdb.log" >&2; exit 1; }
    # A free port can be taken between the look and the start: a few tries.
    for attempt in 1 2 3 4 5; do
      port=$(free_port)
      if as_owner "$bin/pg_ctl" -D "$srv/data" -l "$srv/server.log" -w -t 60 \
        -o "-p $port -k $srv -c listen_addresses=127.0.0.1 -c max_connections=200" start \
        >/dev/null 2>&1; then
        echo "$bin" >"$dir/bin"
        echo "postgresql://postgres@127.0.0.1:$port/postgres" >"$dir/uri"
        exit 0
      fi
      [ -n "$(server_pid)" ] && break
    done
    cat "$srv/server.log" >&2 || true
    exit 1
    ;;
  restart)
    bin=$(cat "$dir/bin")
    as_owner "$bin/pg_ctl" -D "$srv/data" -l "$srv/server.log" -w -t 60 -m fast restart >/dev/null 2>&1
    ;;
  stop)
    stop_server
    rm -rf "$dir"
    ;;
  *)
    echo "usage: pg_test_server.sh start|restart|stop DIR" >&2
    exit 2
    ;;
esac
