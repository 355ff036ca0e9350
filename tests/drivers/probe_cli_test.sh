#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# System test of plumbsim --link-dir/--truth and plumbctl probe (text, --json, port lock).
# Usage: probe_cli_test.sh PLUMBSIM PLUMBCTL
set -euo pipefail
sim=$1
ctl=$2
dir=$(mktemp -d)
sim_pid=""
holder_pid=""
cleanup() {
  # Only the processes this script started, by pid.
  [ -n "$holder_pid" ] && kill "$holder_pid" 2>/dev/null || true
  [ -n "$sim_pid" ] && kill "$sim_pid" 2>/dev/null || true
  wait 2>/dev/null || true
  rm -rf "$dir"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

cat > "$dir/scenario.json" <<'JSON'
{"seed": 3, "buses": [
  {"name": "bus0", "sensors": [
    {"id": "w", "preset": "witmotion-wt901c-485", "tilt": {"x_deg": 0.5, "y_deg": -0.25}, "noise_deg": 0},
    {"id": "j", "preset": "jingyan-tll90s", "address": 2, "tilt": {"x_deg": 1.234}, "noise_deg": 0}]},
  {"name": "bus1", "sensors": [
    {"id": "r", "preset": "rion-sca126t", "tilt": {"x_deg": -2.87, "y_deg": -0.85}, "noise_deg": 0,
     "temperature": {"mean_c": 15.922}}]}]}
JSON
timeout 50 "$sim" --scenario "$dir/scenario.json" --link-dir "$dir" --truth "$dir/truth.jsonl" \
  --capture "$dir/capture.txt" \
  > "$dir/sim.out" 2> "$dir/sim.err" &
sim_pid=$!
for _ in $(seq 50); do [ -L "$dir/bus1" ] && grep -q bus1 "$dir/sim.out" && break; sleep 0.1; done
[ -L "$dir/bus0" ] && [ -L "$dir/bus1" ] || fail "no links in $dir"

# --help lists the driver names.
help=$("$ctl" probe --help)
grep -q "rion-sca126t" <<< "$help" || fail "probe --help does not list drivers"
grep -q "witmotion-wt901c-485" <<< "$help" || fail "probe --help does not list drivers"

# JSON lines with x_deg, y_deg, temperature_c where the device has one, and status.
out=$("$ctl" probe --driver rion-sca126t --device "$dir/bus1" --count 3 --interval-ms 10 --json)
[ "$(echo "$out" | wc -l)" = 3 ] || fail "want 3 lines: $out"
grep -q '"x_deg":-2.87' <<< "$out" || fail "x_deg: $out"
grep -q '"y_deg":-0.85' <<< "$out" || fail "y_deg: $out"
grep -q '"temperature_c":15.922' <<< "$out" || fail "temperature_c: $out"
grep -q '"status":"ok"' <<< "$out" || fail "status: $out"
out=$("$ctl" probe --driver jingyan-tll90s --device "$dir/bus0" --address 2 --json)
grep -q '"x_deg":1.234' <<< "$out" || fail "jingyan x: $out"
grep -q 'temperature_c' <<< "$out" && fail "jingyan has no temperature: $out"
# Text output, and a typed error for an absent address (exit 5).
out=$("$ctl" probe --driver witmotion-wt901c-485 --device "$dir/bus0" --count 2 --interval-ms 10)
grep -q "x_deg +0.4999" <<< "$out" || fail "witmotion text: $out"
set +e
out=$("$ctl" probe --driver witmotion-wt901c-485 --device "$dir/bus0" --address 9 --timeout-ms 50 --json)
rc=$?
set -e
[ $rc = 5 ] || fail "absent address: rc $rc"
grep -q '"status":"timeout"' <<< "$out" || fail "absent address: $out"
# A port held by another process is refused.
"$ctl" probe --driver rion-sca126t --device "$dir/bus1" --count 40 --interval-ms 100 > /dev/null 2>&1 &
holder_pid=$!
sleep 0.5
set +e
"$ctl" probe --driver rion-sca126t --device "$dir/bus1" 2> "$dir/busy.err"
rc=$?
set -e
[ $rc = 5 ] || fail "busy port: rc $rc"
grep -q "another process" "$dir/busy.err" || fail "busy message: $(cat "$dir/busy.err")"
# Unknown driver: usage error listing the names.
set +e
"$ctl" probe --driver nope --device "$dir/bus1" 2> "$dir/usage.err"
rc=$?
set -e
[ $rc = 2 ] || fail "unknown driver: rc $rc"
# The truth log has one line per request, with true and reported values.
grep -q '"sensor":"r"' "$dir/truth.jsonl" || fail "truth log"
grep -q '"xt_deg"' "$dir/truth.jsonl" || fail "truth fields"
grep -q config_command "$dir/truth.jsonl" && fail "probe sent a configuration command"
# The capture has the header and both directions of the RION read-XY transaction.
grep -q "^# Source: plumbsim recording" "$dir/capture.txt" || fail "capture header"
grep -q "bus1 > 68 04 00 04 08$" "$dir/capture.txt" || fail "capture request"
grep -q "bus1 < 68 0D 00 84 10 02 87 10 00 85 01 59 22 3B$" "$dir/capture.txt" || fail "capture reply"
echo "probe_cli_test: ok"
