#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `systemd-analyze verify` of the installed plumbd.service exits 0 with empty output, and
# `systemd-analyze security --offline=yes` rates it (the exposure score is printed; the test
# fails above 2.0, the unit's recorded 1.3 plus a margin for systemd versions).
#
# No systemd runs as PID 1 here (a container, CI): verify works offline on a unit file, but
# it checks that every Exec*= program exists, and `--root=` would also look for /bin/kill and
# sysinit.target under the root. So the unit is installed into a temporary DESTDIR and
# verified with its install paths mapped into that DESTDIR (only those path prefixes change).
# Usage: systemd_unit_test.sh BUILD_DIR PREFIX BINDIR SYSCONFDIR DOCDIR
set -euo pipefail
build=$1 prefix=$2 bindir=$3 sysconfdir=$4 docdir=$5
if ! command -v systemd-analyze >/dev/null; then
  echo "SKIP: systemd-analyze not found (Debian package systemd; scripts/install-deps installs it)"
  exit 77
fi
dest=$(mktemp -d /tmp/plumb-unit-test.XXXXXX)
trap 'rm -rf "$dest"' EXIT
DESTDIR="$dest/root" cmake --install "$build" >"$dest/install.log" 2>&1 || { cat "$dest/install.log"; exit 1; }
unit="$dest/root$prefix/lib/systemd/system/plumbd.service"
mkdir -p "$dest/verify"
sed -e "s|=$bindir/|=$dest/root$bindir/|g" -e "s| $sysconfdir/plumb/| $dest/root$sysconfdir/plumb/|g" \
    -e "s|file://$docdir/|file://$dest/root$docdir/|" "$unit" >"$dest/verify/plumbd.service"
echo "--- verifying $unit (install paths mapped into $dest/root):"
diff "$unit" "$dest/verify/plumbd.service" || true
out=$(cd "$dest" && systemd-analyze verify "$dest/verify/plumbd.service" 2>&1) && rc=0 || rc=$?
echo "systemd-analyze verify: exit $rc, output: '${out}'"
[ "$rc" -eq 0 ] && [ -z "$out" ] || { echo "FAIL: verify must exit 0 with empty output"; exit 1; }

security=$(cd "$dest" && systemd-analyze security --offline=yes "$dest/verify/plumbd.service" 2>&1) || true
echo "$security" | grep -F '✗' || true
line=$(echo "$security" | grep -F 'Overall exposure level' || true)
echo "systemd-analyze security --offline=yes: ${line:-no score printed}"
score=$(echo "$line" | sed -n 's/.*: \([0-9.]*\) .*/\1/p')
[ -n "$score" ] || { echo "FAIL: no exposure score"; echo "$security"; exit 1; }
awk -v s="$score" 'BEGIN { exit !(s <= 2.0) }' || { echo "FAIL: exposure $score > 2.0"; exit 1; }
