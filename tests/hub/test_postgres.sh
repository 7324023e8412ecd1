#!/bin/sh
# test_postgres.sh start|restart|stop DIR: a throwaway PostgreSQL 15 server for the hub's tests
# (the CTest fixture hub_postgres, and tests that need a server of their own). start: initdb
# into a new folder under /tmp, pg_ctl start on a unix socket in that folder only (no TCP
# port to clash with), and DIR/connection holding the libpq connection string of its
# "postgres" database. restart: the server stopped as by a crash (immediate: every
# connection cut, WAL recovery at start) and started again on its data. stop: the server
# stopped, its folder gone. initdb refuses root: as root the server runs as `nobody` (or armcap-test, created
# when there is no nobody); as anyone else, as that user. Exit 77 (skip) only when the
# server's binaries are missing (Debian: apt-get install postgresql-15).
set -eu
action=${1:?usage: test_postgres.sh start|restart|stop DIR}
dir=${2:?usage: test_postgres.sh start|restart|stop DIR}

bindir=${ARMCAP_PG_BINDIR:-/usr/lib/postgresql/15/bin}
run_as=""
if [ "$(id -u)" -eq 0 ]; then
  user=nobody
  if ! id "$user" >/dev/null 2>&1; then
    user=armcap-test
    id "$user" >/dev/null 2>&1 || useradd --system --no-create-home --shell /usr/sbin/nologin "$user"
  fi
  run_as="runuser -u $user --"
fi

stop_server() {
  [ -f "$dir/server" ] || return 0
  server=$(cat "$dir/server")
  if [ -f "$server/data/postmaster.pid" ]; then
    $run_as "$bindir/pg_ctl" -D "$server/data" -m immediate -w stop >/dev/null 2>&1 || true
  fi
  rm -rf "$server"
  rm -f "$dir/server" "$dir/connection"
}

start_server() {
  if ! $run_as "$bindir/pg_ctl" -D "$server/data" -l "$server/server.log" -w -t 30 \
      -o "-k $server -c listen_addresses= -c fsync=off -c full_page_writes=off" \
      start >"$dir/pg_ctl.log" 2>&1; then
    echo "pg_ctl start failed:" >&2
    cat "$dir/pg_ctl.log" "$server/server.log" >&2
    exit 1
  fi
}

case "$action" in
  start)
    mkdir -p "$dir"
    stop_server  # a server a killed run left behind
    rm -f "$dir/skipped"
    if [ ! -x "$bindir/initdb" ] || [ ! -x "$bindir/pg_ctl" ]; then
      echo "PostgreSQL 15 server binaries not found in $bindir (apt-get install postgresql-15)" |
        tee "$dir/skipped"
      exit 77
    fi
    server=$(mktemp -d /tmp/armcap-pg.XXXXXX)
    echo "$server" >"$dir/server"
    [ -z "$run_as" ] || chown "$user" "$server"
    chmod 700 "$server"
    # trust on the socket only: the folder (0700, the server's user) is the access control.
    if ! $run_as "$bindir/initdb" -D "$server/data" -A trust -U armcap_test -E UTF8 \
        --no-locale --no-sync >"$dir/initdb.log" 2>&1; then
      echo "initdb failed:" >&2
      cat "$dir/initdb.log" >&2
      exit 1
    fi
    start_server
    echo "host=$server user=armcap_test dbname=postgres" >"$dir/connection"
    echo "PostgreSQL started in $server (as ${user:-$(id -un)})"
    ;;
  restart)
    server=$(cat "$dir/server")
    $run_as "$bindir/pg_ctl" -D "$server/data" -m immediate -w stop >"$dir/pg_ctl.log" 2>&1
    start_server
    echo "PostgreSQL restarted in $server"
    ;;
  stop)
    stop_server
    ;;
  *)
    echo "usage: test_postgres.sh start|restart|stop DIR" >&2
    exit 2
    ;;
esac
