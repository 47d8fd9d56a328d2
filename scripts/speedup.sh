#!/usr/bin/env bash
# The speed-up of `odestudy report` on K MPI ranks over the serial run, measured side by side,
# and the largest job's share of the work (1 / share bounds the speed-up on any number of
# processes). Writes reports/speedup.md (generated) and reports/data/speedup.json.
#   scripts/speedup.sh [--quick] [--ranks K] [--repeat R]
# Each repetition runs the serial report (one job at a time, in job order) and then the report
# under `mpirun -n K` (default 2) into fresh folders, the latter seeded with the serial run's
# data/timings.json (so that it schedules by measured costs, as a second run of the report
# does), and checks that the data of every run are the serial run's bytes (wall times blanked).
# Medians over R repetitions (default 1). One repetition of the full report took 10 minutes
# on this 2-core machine under a load average of 10 (both runs and an up-to-date build); the
# page states the script's own run time. On a shared machine the numbers say as much about the load as about
# the code: the load average before and after is written beside them.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
quick=()
ranks=2
repeat=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) quick=(--quick); shift ;;
    --ranks) ranks="$2"; shift 2 ;;
    --repeat) repeat="$2"; shift 2 ;;
    *) echo "speedup.sh: unknown argument '$1'; accepted: --quick, --ranks K, --repeat R" >&2; exit 2 ;;
  esac
done
[[ "$ranks" =~ ^[1-9][0-9]*$ ]] || { echo "speedup.sh: --ranks: invalid value '$ranks'; accepted: an integer >= 1" >&2; exit 2; }
[[ "$repeat" =~ ^[1-9][0-9]*$ ]] || { echo "speedup.sh: --repeat: invalid value '$repeat'; accepted: an integer >= 1" >&2; exit 2; }
mpirun="$(command -v mpirun)" || { echo "speedup.sh: mpirun not found (Debian: openmpi-bin)" >&2; exit 2; }

"$root/scripts/build.sh" odestudy
exe="$root/build/release/app/odestudy"
# mpirun refuses root unless told; both variables are ignored for a user.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
oversubscribe=()
if (( ranks > $(nproc) )); then oversubscribe=(--oversubscribe); fi

script_start="$(date +%s.%N)"
work="$(mktemp -d "${TMPDIR:-/tmp}/odestudy-speedup.XXXXXX")"
trap 'rm -rf "$work"' EXIT
load_before="$(cut -d' ' -f1-3 /proc/loadavg)"
now() { date +%s.%N; }
for ((r = 1; r <= repeat; ++r)); do
  for mode in serial mpi; do
    dir="$work/$mode-$r"
    mkdir -p "$dir/data"
    if [[ "$mode" == mpi ]]; then cp "$work/serial-$r/data/timings.json" "$dir/data/"; fi
    echo "== repetition $r/$repeat: $mode" >&2
    start="$(now)"
    if [[ "$mode" == serial ]]; then
      "$exe" report "${quick[@]}" --out "$dir" >"$dir.log"
    else
      "$mpirun" -n "$ranks" "${oversubscribe[@]}" "$exe" report "${quick[@]}" --out "$dir" >"$dir.log"
    fi
    end="$(now)"
    echo "$mode $r $start $end" >>"$work/times"
  done
done
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"

/usr/bin/python3 - "$work" "$root" "$ranks" "$repeat" "${#quick[@]}" "$load_before" "$load_after" \
  "$(nproc)" "$script_start" <<'EOF'
import json, os, re, statistics, sys, time

work, root, ranks, repeat, quick, load_before, load_after, cores, script_start = sys.argv[1:]
script_seconds = time.time() - float(script_start)
ranks, repeat, quick, cores = int(ranks), int(repeat), quick == "1", int(cores)
runs = {"serial": [], "mpi": []}
for line in open(os.path.join(work, "times")):
    mode, r, start, end = line.split()
    data = os.path.join(work, f"{mode}-{r}", "data")
    timings = json.load(open(os.path.join(data, "timings.json")))
    runs[mode].append({"dir": data, "whole": float(end) - float(start),
                       "jobs": timings["wall_seconds"], "timings": timings})

# Timings blanked: every value (a number or an object of numbers) of a key "seconds" or
# "..._seconds" (runs' wall_seconds, the mesh's seconds and phase_seconds, ...).
wall = re.compile(rb'"([a-z_]*_)?seconds": (\{[^{}]*\}|[-+0-9.eE]+)')
def data_files(d):
    out = {}
    for name in sorted(os.listdir(d)):
        if name in ("meta.json", "timings.json") or name.startswith("."):
            continue
        out[name] = wall.sub(rb'"\1seconds": -', open(os.path.join(d, name), "rb").read())
    return out
reference = data_files(runs["serial"][0]["dir"])
identical = all(data_files(run["dir"]) == reference for mode in runs for run in runs[mode])

med = lambda mode, key: statistics.median(run[key] for run in runs[mode])
whole_s, whole_m = med("serial", "whole"), med("mpi", "whole")
jobs_s, jobs_m = med("serial", "jobs"), med("mpi", "jobs")
serial = runs["serial"][0]["timings"]
jobs = sorted(serial["jobs"], key=lambda j: -j["cpu_seconds"])
work_cpu = serial["job_cpu_seconds"]
largest = jobs[0]
share = largest["cpu_seconds"] / work_cpu
bound = min(ranks, 1.0 / share)
result = {
    "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    "quick": quick, "ranks": ranks, "repetitions": repeat, "cores": cores,
    "load_before": load_before, "load_after": load_after,
    "identical_data": identical, "data_files": len(reference),
    "whole_seconds": {"serial": whole_s, "mpi": whole_m, "speedup": whole_s / whole_m},
    "jobs_seconds": {"serial": jobs_s, "mpi": jobs_m, "speedup": jobs_s / jobs_m},
    "jobs": len(jobs), "job_cpu_seconds": work_cpu,
    "largest": {"label": largest["label"], "cpu_seconds": largest["cpu_seconds"],
                "share": share, "bound": 1.0 / share},
    "bound_on_ranks": bound,
    "script_seconds": script_seconds,
    "runs": {m: [{"whole": r["whole"], "jobs": r["jobs"]} for r in runs[m]] for m in runs},
}

def atomic(path, text):
    tmp = f"{path}.tmp.{os.getpid()}"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)

atomic(os.path.join(root, "reports", "data", "speedup.json"), json.dumps(result, indent=1) + "\n")
load = float(load_before.split()[0])
what = "the quick report (`--quick`)" if quick else "the full report"
t = "<!-- Generated by scripts/speedup.sh; do not edit by hand: rerun it. -->\n"
t += f"# Speed-up of {what} on {ranks} MPI ranks\n\n"
t += (f"Measured {result['date']} on {cores} cores, {repeat} repetition(s), medians; load average "
      f"{load_before} before and {load_after} after"
      + (" (a shared machine: the times are those of a loaded machine, not of the code alone)"
         if load > 0.5 * cores else "") + ".\n\n")
t += "| | serial | " + f"`mpirun -n {ranks}`" + " | speed-up |\n| --- | ---: | ---: | ---: |\n"
t += (f"| the whole command (jobs, writing the data, rendering the pages) | {whole_s:.1f} s | "
      f"{whole_m:.1f} s | **{whole_s / whole_m:.2f}** |\n")
t += (f"| the jobs (`wall_seconds` of the timing file) | {jobs_s:.1f} s | {jobs_m:.1f} s | "
      f"**{jobs_s / jobs_m:.2f}** |\n")
t += (f"| what runs on rank 0 alone (writing, rendering) | {whole_s - jobs_s:.1f} s | "
      f"{whole_m - jobs_m:.1f} s | |\n\n")
t += (f"The report is {len(jobs)} jobs, {work_cpu:.1f} s of processor time in the serial run. The "
      f"largest, `{largest['label']}`, takes {largest['cpu_seconds']:.2f} s: "
      f"**{100 * share:.1f} %** of the total, so no schedule on any number of processes can make "
      f"the jobs more than {1 / share:.1f} times faster, and on {ranks} processes the bound is "
      f"min({ranks}, {1 / share:.1f}) = {bound:.2f}. What runs after the jobs, on rank 0 alone "
      "(writing the data; reports/render.py, which draws its pages in as many processes as "
      "there are cores, in both runs), bounds the whole command further: with the serial "
      f"run's {whole_s - jobs_s:.1f} s of it, {ranks} ranks can make the whole command at most "
      f"{whole_s / (whole_s - jobs_s + jobs_s / bound):.2f} times faster.\n\n")
t += ("Output: the data files of every run are " + ("**the same bytes**" if identical else
      "**NOT the same bytes**") + f" as those of the first serial run ({len(reference)} files; "
      "wall times blanked, meta.json and timings.json left out).\n\n")
t += "The ten largest jobs (processor seconds, serial run):\n\n| job | s | share |\n| --- | ---: | ---: |\n"
for j in jobs[:10]:
    t += f"| `{j['label']}` | {j['cpu_seconds']:.2f} | {100 * j['cpu_seconds'] / work_cpu:.1f} % |\n"
t += ("\nRebuilt by `scripts/speedup.sh" + (" --quick" if quick else "")
      + (f" --ranks {ranks}" if ranks != 2 else "") + (f" --repeat {repeat}" if repeat != 1 else "")
      + f"` in {script_seconds / 60:.1f} min (the build, then each run); the data are in "
      "[data/speedup.json](data/speedup.json).\n")
atomic(os.path.join(root, "reports", "speedup.md"), t)
print(f"speed-up on {ranks} ranks: whole command {whole_s / whole_m:.2f} ({whole_s:.1f} s -> "
      f"{whole_m:.1f} s), jobs {jobs_s / jobs_m:.2f} ({jobs_s:.1f} s -> {jobs_m:.1f} s); largest job "
      f"{largest['label']}: {100 * share:.1f} % of {work_cpu:.1f} s (bound {1 / share:.1f}); "
      f"data identical: {identical}; load {load_before} -> {load_after}")
sys.exit(0 if identical else 1)
EOF
