#!/usr/bin/env bash
# Installs what is missing, then configures and builds the release tree in build/release.
# Arguments name the targets to build (default: all, i.e. the CLI, the tests and the benchmarks).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup-deps.sh"
jobs="$(nproc 2>/dev/null || echo 2)"
cmake --preset release -S "$root" >/dev/null
targets=()
for t in "$@"; do targets+=(--target "$t"); done
cmake --build "$root/build/release" -j "$jobs" "${targets[@]}"
