#!/usr/bin/env bash
# Builds build/release (scripts/build.sh), runs the benchmark binaries with JSON output into
# reports/data/, and renders reports/performance.md with its figures. About 25 minutes on a quiet
# 2-core machine (bench_solvers about 13 of them, its factor-pcg at n = 256 alone 6;
# bench_work_precision about 6).
#   scripts/bench.sh [--quick]     --quick: one repetition, short runs (a check, not a result)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
reps=3
min_time=0.2
if [[ "${1:-}" == "--quick" ]]; then reps=1; min_time=0.02; fi

# ODESTUDY_BENCH_BIN=DIR uses already built binaries in DIR instead of building build/release.
if [[ -n "${ODESTUDY_BENCH_BIN:-}" ]]; then
  bin="$ODESTUDY_BENCH_BIN"
else
  "$root/scripts/build.sh"
  bin="$root/build/release/bench"
fi
data="$root/reports/data"
mkdir -p "$data" "$root/reports/figures"

# The machine, written beside the results: model, cores, the cores this run may use, the load.
machine_tmp="$(mktemp "$data/.bench_machine.XXXXXX")"
{
  echo "{"
  echo "  \"model\": \"$(lscpu | sed -n 's/^Model name:[[:space:]]*//p' | head -1)\","
  echo "  \"cpus\": $(nproc),"
  echo "  \"affinity\": \"$(taskset -pc $$ | sed 's/.*: //')\","
  echo "  \"started_on_cpu\": $(ps -o psr= -p $$ | tr -d ' '),"
  echo "  \"load_before\": \"$(cut -d' ' -f1-3 /proc/loadavg)\","
  echo "  \"date\": \"$(date -u +%Y-%m-%dT%H:%M:%SZ)\""
  echo "}"
} >"$machine_tmp"

run() {  # run NAME ARGS...: bin/NAME -> data/NAME.json (complete or absent)
  local name="$1"
  shift
  local tmp
  tmp="$(mktemp "$data/.$name.XXXXXX")"
  echo "== $name" >&2
  "$bin/$name" --benchmark_format=console --benchmark_out_format=json --benchmark_out="$tmp" \
    --benchmark_repetitions="$reps" --benchmark_report_aggregates_only=true \
    --benchmark_enable_random_interleaving=false "$@" >&2
  mv "$tmp" "$data/$name.json"
}

run bench_kernels --benchmark_min_time="$min_time"
# The same kernels on 1 and 2 threads while `nproc` busy loops compete for every core (the
# issue: --threads 2 must not be slower than --threads 1 under load): ratios only, the
# absolute times of a loaded run mean nothing. The loops are killed however the run ends.
busy=()
stop_busy() { for p in "${busy[@]}"; do kill "$p" 2>/dev/null || true; done; busy=(); }
trap stop_busy EXIT
for _ in $(seq "$(nproc)"); do
  (while :; do :; done) &
  busy+=("$!")
done
tmp="$(mktemp "$data/.bench_kernels_loaded.XXXXXX")"
echo "== bench_kernels under load ($(nproc) busy loops)" >&2
"$bin/bench_kernels" --benchmark_filter='^(force|assembly|product_matrix_free|cg_iterations)/n:(32|64|128)/' \
  --benchmark_format=console --benchmark_out_format=json --benchmark_out="$tmp" \
  --benchmark_repetitions="$reps" --benchmark_report_aggregates_only=true \
  --benchmark_min_time="$min_time" >&2
stop_busy
mv "$tmp" "$data/bench_kernels_loaded.json"
run bench_steps --benchmark_min_time="$(python3 -c "print($min_time / 2)")"
# The implicit methods at h = 1/60 (about 13 minutes on a quiet machine): each measurement is
# already 20 steps (3 times that at n = 32), one repetition; --quick: n = 32 only.
tmp="$(mktemp "$data/.bench_solvers.XXXXXX")"
echo "== bench_solvers" >&2
solver_filter='.'
if [[ "$reps" == 1 ]]; then solver_filter='/n:32/'; fi
"$bin/bench_solvers" --benchmark_filter="$solver_filter" --benchmark_format=console \
  --benchmark_out_format=json --benchmark_out="$tmp" --benchmark_repetitions=1 >&2
mv "$tmp" "$data/bench_solvers.json"
run bench_collision --benchmark_min_time="$min_time"
# Work-precision (a plain program, not a Google Benchmark registration loop): its own
# repetitions (median of 3 after a warm-up); --quick runs its --smoke sweep instead.
if [[ -x "$bin/bench_work_precision" ]]; then
  tmp="$(mktemp "$data/.bench_work_precision.XXXXXX")"
  echo "== bench_work_precision" >&2
  wp_args=(--out "$tmp")
  if [[ "$reps" == 1 ]]; then wp_args+=(--smoke); fi
  if ! "$bin/bench_work_precision" "${wp_args[@]}" >&2; then
    rm -f "$tmp"
    echo "bench_work_precision failed" >&2
    exit 1
  fi
  mv "$tmp" "$data/bench_work_precision.json"
fi
sed -i "s/^}$/  ,\"load_after\": \"$(cut -d' ' -f1-3 /proc/loadavg)\"\n}/" "$machine_tmp"
mv "$machine_tmp" "$data/bench_machine.json"

/usr/bin/python3 "$root/reports/plot_performance.py" "$root/reports"
echo "wrote $root/reports/performance.md" >&2
