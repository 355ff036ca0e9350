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

# The uplink's drop-in (docs/uplink.md "Deployment"), as installed among the examples, merged
# by verify and security from plumbd.service.d/ beside the unit: it must open exactly the
# broker. Internet sockets become possible; the unit's own families stay (the lists merge,
# they are not replaced: local and netlink sockets still allowed, packet sockets still not);
# IPAddressDeny=any stays, with an allow list of the broker's (non-localhost) address.
mkdir -p "$dest/verify/plumbd.service.d"
cp "$dest/root$docdir/examples/plumbd.service.d/uplink.conf" "$dest/verify/plumbd.service.d/"
out=$(cd "$dest" && systemd-analyze verify "$dest/verify/plumbd.service" 2>&1) && rc=0 || rc=$?
echo "systemd-analyze verify with the uplink drop-in: exit $rc, output: '${out}'"
[ "$rc" -eq 0 ] && [ -z "$out" ] || { echo "FAIL: verify with the drop-in must exit 0 with empty output"; exit 1; }
with=$(cd "$dest" && systemd-analyze security --offline=yes "$dest/verify/plumbd.service" 2>&1) || true
expect() {  # expect "what" PATTERN: a line of the security table with the drop-in
  echo "$with" | grep -E -- "$2" >/dev/null || { echo "FAIL: with the drop-in, $1 (no line matching '$2')"; echo "$with"; exit 1; }
  echo "with the drop-in: $1"
}
expect "Internet sockets allowed" '✗ RestrictAddressFamilies=~AF_\(INET\|INET6\) .*may allocate Internet'
expect "local sockets still allowed" '✗ RestrictAddressFamilies=~AF_UNIX '
expect "netlink sockets still allowed" '✗ RestrictAddressFamilies=~AF_NETLINK '
expect "packet sockets still refused" '✓ RestrictAddressFamilies=~AF_PACKET '
expect "deny-all kept, an allow list of the broker" '✗ IPAddressDeny= .*allow list with non-localhost entries'
echo "$security" | grep -E -- '✓ RestrictAddressFamilies=~AF_\(INET\|INET6\)' >/dev/null ||
  { echo "FAIL: without the drop-in Internet sockets must be refused"; exit 1; }
echo "$security" | grep -E -- '✓ IPAddressDeny= .*blocks all' >/dev/null ||
  { echo "FAIL: without the drop-in every IP address must be blocked"; exit 1; }
