#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# One version (issue 15): plumbd, plumbctl and plumbsim --version print
# "NAME VERSION (commit C)" with the version cmake/PlumbVersion.cmake derived from
# project(VERSION) and git (BUILD/plumb-version.txt, which the Debian package is stamped
# with); and debian/changelog names the same upstream version as project(VERSION).
# Usage: version_test.sh BUILD_DIR SOURCE_DIR PROJECT_VERSION PLUMBD PLUMBCTL PLUMBSIM
set -euo pipefail
build=$1 src=$2 project_version=$3
shift 3
version=$(cat "$build/plumb-version.txt")
failures=0
fail() { echo "FAIL $*"; failures=$((failures + 1)); }
case "$version" in
  "$project_version" | "$project_version"+*) echo "ok   version $version from $project_version" ;;
  *) fail "version $version does not start with project(VERSION) $project_version" ;;
esac
if git -C "$src" rev-parse HEAD >/dev/null 2>&1; then
  commit=$(git -C "$src" rev-parse --short=12 HEAD)
else
  commit=unknown
  [ -f "$src/.plumb-version" ] && commit=$(sed -n 2p "$src/.plumb-version")
fi
for exe in "$@"; do
  name=$(basename "$exe")
  got=$("$exe" --version)
  want="$name $version (commit $commit)"
  if [ "$got" = "$want" ]; then echo "ok   $got"; else fail "$name --version: '$got', want '$want'"; fi
done
changelog=$(sed -n '1s/^plumb (\([^)]*\)).*/\1/p' "$src/debian/changelog")
if [ "${changelog%-*}" = "$project_version" ]; then
  echo "ok   debian/changelog $changelog"
else
  fail "debian/changelog names ${changelog:-nothing}, project(VERSION) is $project_version"
fi
echo "version test: $failures failure(s)"
[ "$failures" -eq 0 ]
