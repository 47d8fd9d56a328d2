#!/usr/bin/env bash
# Builds the libFuzzer target (preset fuzz: clang 14, build/fuzz) and fuzzes `odestudy run`
# command lines (fuzz/fuzz_cli.cpp) on one core.
#   scripts/fuzz.sh [SECONDS [libFuzzer flags...]]    default 600 seconds
# The corpus grows in build/fuzz/corpus (seeded from fuzz/corpus); crashes, timeouts and leaks
# are written to build/fuzz/artifacts/. At exit the target prints how many inputs it ran and
# how many of those were rejected with exit code 2.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup-deps.sh" --fuzz
jobs="$(nproc 2>/dev/null || echo 2)"
cmake --preset fuzz -S "$root" >/dev/null
cmake --build "$root/build/fuzz" -j "$jobs" --target fuzz_cli
seconds="${1:-600}"
shift || true
corpus="$root/build/fuzz/corpus"
artifacts="$root/build/fuzz/artifacts"
mkdir -p "$corpus" "$artifacts"
cp -n "$root"/fuzz/corpus/* "$corpus/"
exec "$root/build/fuzz/fuzz/fuzz_cli" -max_total_time="$seconds" -timeout=30 -print_final_stats=1 \
  -artifact_prefix="$artifacts/" "$@" "$corpus"
