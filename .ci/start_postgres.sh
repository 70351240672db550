#!/usr/bin/env bash
# Start a throw-away PostgreSQL cluster for the shared-store tests (tests/test_shared_store*.py).
#
# Debian's `postgresql` package, a cluster in a fresh temporary directory, listening on a free
# loopback port only, trust authentication for local connections. Prints one line,
#   export PHYSVAL_TEST_PG_URL=postgresql://postgres@127.0.0.1:PORT/postgres
# for `eval "$(.ci/start_postgres.sh)"`; prints nothing (and exits 0) when PostgreSQL cannot be
# installed or started, so those tests skip and say why. The server stops with the machine or
# with `pg_ctl -D DIR stop` (DIR in the log line on stderr).
set -uo pipefail

log() { echo "start_postgres: $*" >&2; }

if ! ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ]; then
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql) \
      >/dev/null 2>&1 || { log "postgresql could not be installed: shared-store tests will skip"; exit 0; }
  else
    log "no PostgreSQL server binaries and not root: shared-store tests will skip"; exit 0
  fi
fi
BIN=$(ls -d /usr/lib/postgresql/*/bin | sort -V | tail -1)
PORT=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
DIR=$(mktemp -d /tmp/physval-pg.XXXXXX)

# initdb refuses to run as root: the cluster belongs to the package's `postgres` user then.
if [ "$(id -u)" = 0 ]; then
  chown postgres "$DIR"
  run() { su postgres -s /bin/sh -c "$*"; }
  USER_NAME=postgres
else
  run() { sh -c "$*"; }
  USER_NAME=$(id -un)
fi

run "'$BIN/initdb' -D '$DIR/data' -U '$USER_NAME' -A trust -E UTF8 --no-locale" >/dev/null 2>&1 \
  || { log "initdb failed: shared-store tests will skip"; exit 0; }
run "'$BIN/pg_ctl' -D '$DIR/data' -l '$DIR/log' -w -o \"-c listen_addresses=127.0.0.1 -p $PORT -k '$DIR' -c max_connections=200 -c fsync=off\" start" >/dev/null 2>&1 \
  || { log "the server did not start (see $DIR/log): shared-store tests will skip"; exit 0; }
log "PostgreSQL cluster $DIR/data on 127.0.0.1:$PORT (stop: pg_ctl -D $DIR/data stop)"
echo "export PHYSVAL_TEST_PG_URL=postgresql://$USER_NAME@127.0.0.1:$PORT/postgres"
