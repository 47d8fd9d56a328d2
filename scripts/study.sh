#!/usr/bin/env bash
# Set-up, configure, build, then run the main job: the convergence-order audit of every
# integrator on every problem. Extra arguments go to `odestudy convergence`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh"
exec "$root/build/release/app/odestudy" convergence "$@"
