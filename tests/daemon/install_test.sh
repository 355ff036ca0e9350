#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `cmake --install` into a temporary DESTDIR puts every file where plumbd.service and the
# README say: binaries, the systemd unit, sysusers.d/tmpfiles.d/udev snippets, the example
# configuration under etc/plumb/ and the docs; the installed plumbd accepts the installed
# configuration, which is the embedded default.
# Usage: install_test.sh BUILD_DIR PREFIX BINDIR SYSCONFDIR DOCDIR (absolute install paths)
set -euo pipefail
build=$1 prefix=$2 bindir=$3 sysconfdir=$4 docdir=$5
dest=$(mktemp -d /tmp/plumb-install-test.XXXXXX)
trap 'rm -rf "$dest"' EXIT
DESTDIR="$dest" cmake --install "$build" >"$dest.log" 2>&1 || { cat "$dest.log"; rm -f "$dest.log"; exit 1; }
rm -f "$dest.log"
failures=0
check() {  # TEST-FLAG PATH
  if test "$1" "$dest$2"; then echo "ok   $2"; else echo "FAIL $2 (test $1)"; failures=$((failures + 1)); fi
}
for b in plumbd plumbctl plumbsim; do check -x "$bindir/$b"; done
unit="$prefix/lib/systemd/system/plumbd.service"
check -f "$unit"
check -f "$prefix/lib/sysusers.d/plumb.conf"
check -f "$prefix/lib/tmpfiles.d/plumb.conf"
check -f "$prefix/lib/udev/rules.d/60-plumb-gpio.rules"
check -f "$sysconfdir/plumb/plumbd.toml"
for d in README.md plumbd.example.toml docs/conventions.md docs/protocol.md docs/storage.md; do
  check -f "$docdir/$d"
done

# The unit names the installed binary and configuration, and the installed docs.
for want in "ExecStart=$bindir/plumbd --config $sysconfdir/plumb/plumbd.toml" \
            "ExecStartPre=$bindir/plumbd --check-config $sysconfdir/plumb/plumbd.toml" \
            "Documentation=file://$docdir/README.md"; do
  if grep -qxF "$want" "$dest$unit"; then echo "ok   unit: $want"
  else echo "FAIL unit lacks: $want"; failures=$((failures + 1)); fi
done
# The installed daemon validates the installed configuration (what ExecStartPre runs) ...
if ! env -u PLUMB_BUS_DIR "$dest$bindir/plumbd" --check-config "$dest$sysconfdir/plumb/plumbd.toml"; then
  echo "FAIL installed plumbd rejects the installed configuration"; failures=$((failures + 1))
fi
# ... which is the embedded default, byte for byte.
if ! "$dest$bindir/plumbd" --print-default-config | cmp -s - "$dest$sysconfdir/plumb/plumbd.toml"; then
  echo "FAIL installed configuration differs from plumbd --print-default-config"
  failures=$((failures + 1))
fi
"$dest$bindir/plumbctl" --help >/dev/null || { echo "FAIL installed plumbctl --help"; failures=$((failures + 1)); }
echo "install test: $failures failure(s)"
[ "$failures" -eq 0 ]
