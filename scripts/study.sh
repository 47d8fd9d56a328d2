#!/usr/bin/env bash
# Set-up, configure, build, then run the main job: `odestudy report`, which runs every study
# (convergence orders, stability, energy, cloth) and writes reports/ (pages, figures, data).
# Extra arguments go to `odestudy report` (e.g. --quick, --out DIR).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# Only the command line is built here; scripts/test.sh builds the tests and benchmarks.
"$root/scripts/build.sh" odestudy
cd "$root"
exec "$root/build/release/app/odestudy" report "$@"
