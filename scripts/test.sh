#!/usr/bin/env bash
# Set-up, configure, build and run the default test suite. Exit code is ctest's.
# Extra arguments go to ctest (e.g. scripts/test.sh -L slow for the long tests).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh"
jobs="$(nproc 2>/dev/null || echo 2)"
cd "$root/build/release"
set +e
if [ $# -eq 0 ]; then
  ctest --output-on-failure -j "$jobs" -LE "slow|fuzz"
else
  ctest --output-on-failure -j "$jobs" "$@"
fi
rc=$?
exit $rc
