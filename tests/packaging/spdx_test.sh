#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Every source, build and script file of the tree names its licence with an SPDX header in
# its first lines (issue 15; the licence text is LICENSE). Run from ctest with the source
# root; lists each file that lacks the header and fails if there is one.
set -euo pipefail
root=$1
cd "$root"
if ! git rev-parse --git-dir >/dev/null 2>&1; then
  echo "spdx: $root is not a git checkout (a source tarball); nothing to check"
  exit 0
fi
missing=0
while IFS= read -r f; do
  [ -f "$f" ] || continue
  if ! head -n 3 "$f" | grep -q 'SPDX-License-Identifier: Apache-2.0'; then
    echo "spdx: no SPDX-License-Identifier header in $f"
    missing=$((missing + 1))
  fi
done < <(git ls-files -- '*.cpp' '*.hpp' '*.h' '*.cpp.in' '*.hpp.in' '*CMakeLists.txt' \
           '*.cmake' '*.py' '*.sh' 'scripts/*' 'bench/soak' 'bench/gateway/gateway_cost' \
           '.ci/run' 'systemd/*')
if [ "$missing" -gt 0 ]; then
  echo "spdx: $missing file(s) without the header"
  exit 1
fi
echo "spdx: every checked file has the header"
