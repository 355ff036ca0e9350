#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `cmake --install BUILD --prefix /usr` into a temporary DESTDIR (issue 15): the prefix given
# at install time, not the configured one, decides the paths. The unit names /usr/bin/plumbd
# and /etc/plumb/plumbd.toml (GNUInstallDirs: SYSCONFDIR is /etc for the /usr prefix), and
# every absolute path in the installed unit, sysusers.d and tmpfiles.d files either exists in
# the tree or is one of the system and runtime paths listed below, each with its reason.
# Usage: prefix_install_test.sh BUILD_DIR    (ctest package.prefix_install)
#        prefix_install_test.sh --root DIR    (the .deb files unpacked by scripts/package)
set -euo pipefail
if [ "$1" = --root ]; then
  dest=$(cd "$2" && pwd)
else
  build=$1
  dest=$(mktemp -d /tmp/plumb-prefix-test.XXXXXX)
  trap 'rm -rf "$dest"' EXIT
  DESTDIR="$dest" cmake --install "$build" --prefix /usr >"$dest.log" 2>&1 ||
    { cat "$dest.log"; rm -f "$dest.log"; exit 1; }
  rm -f "$dest.log"
fi

# Paths that are not in the install tree, and why that is right.
declare -A external=(
  [/bin/kill]="ExecReload=: procps/util-linux on every Debian system (Essential)"
  [/usr/sbin/nologin]="sysusers.d: the plumb user's shell, from login/passwd (Essential)"
  [/var/lib/plumb]="runtime: StateDirectory= and tmpfiles.d create it at start (docs/storage.md)"
)
failures=0
fail() { echo "FAIL $*"; failures=$((failures + 1)); }

unit=$(find "$dest" -name plumbd.service -type f)
sysusers=$(find "$dest" -path '*/sysusers.d/plumb.conf' -type f)
tmpfiles=$(find "$dest" -path '*/tmpfiles.d/plumb.conf' -type f)
for f in "$unit" "$sysusers" "$tmpfiles"; do
  [ -n "$f" ] && [ "$(echo "$f" | wc -l)" -eq 1 ] || fail "expected one file, found: '$f'"
done
[ "$failures" -eq 0 ] || exit 1
case "${unit#"$dest"}" in  # /lib/systemd/system in the Debian 12 package (debian/rules)
  /usr/lib/systemd/system/plumbd.service | /lib/systemd/system/plumbd.service) ;;
  *) fail "unit at ${unit#"$dest"}" ;;
esac

for want in "ExecStart=/usr/bin/plumbd --config /etc/plumb/plumbd.toml" \
            "ExecStartPre=/usr/bin/plumbd --check-config /etc/plumb/plumbd.toml" \
            "Documentation=file:///usr/share/doc/plumb/README.md"; do
  if grep -qxF "$want" "$unit"; then echo "ok   unit: $want"; else fail "unit lacks: $want"; fi
done
if grep -n "/usr/local" "$unit" "$sysusers" "$tmpfiles"; then fail "a configure-time /usr/local path"; fi

# Every absolute path in the three files, outside comments (file:// URLs as paths).
paths=$(cat "$unit" "$sysusers" "$tmpfiles" | grep -v '^[[:space:]]*#' | sed 's|file://|\n|g' |
  grep -o '/[A-Za-z0-9._/+-]*' | sort -u)
[ -n "$paths" ] || fail "no paths found in the installed files"
for p in $paths; do
  if [ -e "$dest$p" ]; then
    echo "ok   $p (in the tree)"
  elif [ -n "${external[$p]:-}" ]; then
    echo "ok   $p (${external[$p]})"
  else
    fail "$p: named by the installed files, neither in the tree nor a listed system path"
  fi
done
echo "prefix install test: $failures failure(s)"
[ "$failures" -eq 0 ]
