#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Deployment test (issue 15): the installed plumbd, started as the unit would start it
# (--config /etc/plumb/plumbd.toml from the install, a NOTIFY_SOCKET), polls plumbsim from
# the same install, reaches READY=1, and the installed plumbctl answers `status` with the
# version the installed binaries print. The installed configuration takes its paths from
# PLUMB_BUS_DIR, STATE_DIRECTORY and RUNTIME_DIRECTORY (config/plumbd.example.toml), which
# point into a temporary directory here, as systemd's StateDirectory=/RuntimeDirectory= do.
#   deploy_test.sh --root DIR      a tree unpacked from the .deb files (dpkg -x; scripts/package)
#   deploy_test.sh --cmake BUILD   `cmake --install BUILD --prefix /usr` into a DESTDIR (ctest)
# PLUMB_EMULATOR (e.g. "qemu-aarch64-static -L /", scripts/cross) runs
# the installed programs through an emulator. Prints plumbd's start-up time to READY=1.
set -euo pipefail
case "${1:-}" in
  --root) root=$(cd "$2" && pwd) ;;
  --cmake) root="" build=$2 ;;
  *) echo "usage: $0 --root DIR | --cmake BUILD" >&2; exit 2 ;;
esac
run=$(mktemp -d /tmp/plumb-deploy-test.XXXXXX)
sim_pid="" daemon_pid="" notify_pid=""
cleanup() {
  for p in $daemon_pid $sim_pid $notify_pid; do
    if kill -0 "$p" 2>/dev/null; then kill -TERM "$p"; wait "$p" || true; fi
  done
  rm -rf "$run"
}
trap cleanup EXIT
show_logs() { for f in "$run"/*.log; do echo "--- $f"; tail -n 30 "$f"; done; }
# wait_for SECONDS DESCRIPTION COMMAND...: polls COMMAND until it succeeds (no fixed sleep).
wait_for() {
  local deadline=$(( $(date +%s) + $1 )) what=$2
  shift 2
  until "$@"; do
    if [ "$(date +%s)" -ge "$deadline" ]; then echo "FAIL: timed out waiting for $what"; show_logs; exit 1; fi
    sleep 0.1
  done
}
if [ -z "$root" ]; then
  root=$run/root
  DESTDIR="$root" cmake --install "$build" --prefix /usr >"$run/install.log" 2>&1 ||
    { cat "$run/install.log"; exit 1; }
fi
plumbd=$root/usr/bin/plumbd plumbctl=$root/usr/bin/plumbctl plumbsim=$root/usr/bin/plumbsim
config=$root/etc/plumb/plumbd.toml scenario=$root/usr/share/plumb-sim/scenarios/tower3.json
for f in "$plumbd" "$plumbctl" "$plumbsim" "$config" "$scenario"; do
  [ -e "$f" ] || { echo "FAIL: $f is not installed"; exit 1; }
done
emu=${PLUMB_EMULATOR:-}
version_line=$($emu "$plumbd" --version)
echo "installed: $version_line"
version=$(echo "$version_line" | awk '{ print $2 }')

$emu "$plumbsim" --scenario "$scenario" --link-dir "$run/bus" >"$run/plumbsim.out" 2>"$run/plumbsim.log" &
sim_pid=$!
buses=$(grep -c '^device = ' "$config")
sim_ready() { [ "$(grep -c '"bus"' "$run/plumbsim.out" 2>/dev/null)" -ge "$buses" ]; }
wait_for 20 "plumbsim's $buses buses" sim_ready

# systemd's side of Type=notify: a datagram socket whose messages are logged line by line.
perl -MIO::Socket::UNIX -MSocket -e '
  my $s = IO::Socket::UNIX->new(Type => SOCK_DGRAM, Local => $ARGV[0]) or die "notify: $!";
  $| = 1; my $m; while (defined $s->recv($m, 4096)) { print "$m\n"; }' "$run/notify.sock" \
  >"$run/notify.out" 2>"$run/notify.log" &
notify_pid=$!
wait_for 10 "the notify socket" test -S "$run/notify.sock"

mkdir -p "$run/state" "$run/runtime"
start_ns=$(date +%s%N)
NOTIFY_SOCKET=$run/notify.sock PLUMB_BUS_DIR=$run/bus STATE_DIRECTORY=$run/state \
  RUNTIME_DIRECTORY=$run/runtime $emu "$plumbd" --config "$config" 2>"$run/plumbd.log" &
daemon_pid=$!
wait_for 60 "READY=1 from the installed plumbd" grep -qx 'READY=1' "$run/notify.out"
echo "ok   READY=1 after $(( ($(date +%s%N) - start_ns) / 1000000 )) ms (to within the 0.1 s poll)"

export PLUMB_SOCKET=$run/runtime/plumbd.sock
# status exits 0 ok, 1 degraded, 2 faulted (README, "plumbctl exit codes"); more: no answer.
rc=0; $emu "$plumbctl" status >"$run/status.txt" 2>"$run/plumbctl.log" || rc=$?
[ "$rc" -le 2 ] || { cat "$run/status.txt"; show_logs; exit 1; }
cat "$run/status.txt"
rc=0; $emu "$plumbctl" status --json >"$run/status.json" || rc=$?
[ "$rc" -le 2 ] || { echo "FAIL: status --json exit $rc"; show_logs; exit 1; }
# The status reply's daemon.version is the version the installed binaries print.
if ! grep -q "\"version\": \"$version\"" "$run/status.json"; then
  echo "FAIL: status does not report version $version"; cat "$run/status.json"; exit 1
fi
[ -e "$run/state/plumb.db" ] || { echo "FAIL: no database under STATE_DIRECTORY"; show_logs; exit 1; }
echo "ok   plumbctl status answers from the installed binaries (version $version)"
kill -TERM "$daemon_pid"
wait "$daemon_pid" && rc=0 || rc=$?
daemon_pid=""
[ "$rc" -eq 0 ] || { echo "FAIL: plumbd exit $rc after SIGTERM"; show_logs; exit 1; }
grep -qx 'STOPPING=1' "$run/notify.out" || { echo "FAIL: no STOPPING=1"; exit 1; }
echo "deploy test: passed"
