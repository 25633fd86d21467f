#!/usr/bin/env bash
# A throw-away PostgreSQL cluster for the tests: initdb and pg_ctl in a folder of its own,
# listening on a Unix socket in that folder only (no TCP port), as an unprivileged user.
#
#   scripts/pg-cluster.sh start DIR   creates the cluster in DIR (removing an old one), starts it
#                                     and prints the URL of its 'postgres' database
#   scripts/pg-cluster.sh stop DIR    stops it and removes DIR
#   scripts/pg-cluster.sh url DIR     prints the URL
#
# The superuser is 'binpick' and needs no password on the socket; the role 'binpick_pw' (password
# 'binpick-test-secret') must give its password, so the tests can check that a wrong one is
# refused and that no password is ever shown. Run as root, the server runs as 'nobody'.
set -euo pipefail
cmd="${1:?usage: pg-cluster.sh start|stop|url DIR}"
dir="${2:?usage: pg-cluster.sh start|stop|url DIR}"
port=5432
url="postgresql:///postgres?host=${dir}&port=${port}&user=binpick"

bindir="$(pg_config --bindir 2>/dev/null || true)"
[[ -x "$bindir/initdb" ]] || bindir="$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1)"
if [[ ! -x "$bindir/initdb" ]]; then
  echo "pg-cluster: PostgreSQL's server is not installed (Debian package postgresql)" >&2
  exit 1
fi
as_server=()
if [[ $(id -u) -eq 0 ]]; then as_server=(runuser -u nobody --); fi

case "$cmd" in
  start)
    if [[ -f "$dir/data/postmaster.pid" ]]; then "${as_server[@]}" "$bindir/pg_ctl" -D "$dir/data" -m immediate stop >/dev/null 2>&1 || true; fi
    rm -rf "$dir"
    mkdir -p "$dir"
    chmod 700 "$dir"
    [[ ${#as_server[@]} -gt 0 ]] && chown nobody:nogroup "$dir"
    "${as_server[@]}" "$bindir/initdb" -D "$dir/data" -U binpick --auth=trust -E UTF8 --no-locale >"$dir/initdb.log" 2>&1 ||
      { cat "$dir/initdb.log" >&2; exit 1; }
    cat >"$dir/data/pg_hba.conf" <<EOF
local all binpick_pw scram-sha-256
local all all trust
EOF
    cat >>"$dir/data/postgresql.conf" <<EOF
listen_addresses = ''
unix_socket_directories = '$dir'
port = $port
fsync = off
synchronous_commit = off
full_page_writes = off
max_connections = 100
EOF
    "${as_server[@]}" "$bindir/pg_ctl" -D "$dir/data" -l "$dir/server.log" -w -t 30 start >/dev/null ||
      { cat "$dir/server.log" >&2; exit 1; }
    "$bindir/psql" -q -v ON_ERROR_STOP=1 "$url" \
      -c "CREATE ROLE binpick_pw LOGIN CREATEDB PASSWORD 'binpick-test-secret'" >/dev/null
    echo "$url"
    ;;
  stop)
    if [[ -d "$dir/data" ]]; then
      "${as_server[@]}" "$bindir/pg_ctl" -D "$dir/data" -m fast -w stop >/dev/null 2>&1 || true
    fi
    rm -rf "$dir"
    ;;
  url)
    echo "$url"
    ;;
  *)
    echo "usage: pg-cluster.sh start|stop|url DIR" >&2
    exit 2
    ;;
esac
