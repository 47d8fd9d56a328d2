#!/usr/bin/env bash
# An example Slurm batch script: the full report on 4 nodes of 32 cores, one MPI rank per core.
#   sbatch scripts/slurm-report.sh [REPORT-ARGS...]        e.g. sbatch scripts/slurm-report.sh --quick
# Rank 0 hands the report's jobs out, the most costly first (by DIR/data/timings.json of the
# previous run), and alone writes DIR (default reports/ of the submitting folder) and renders
# the pages; the other ranks only compute, in-process, so the nodes need the build and the
# libraries but no shared folder for results. Adapt the #SBATCH lines to the site.
#SBATCH --job-name=odestudy-report
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=32
#SBATCH --cpus-per-task=1
#SBATCH --time=02:00:00
#SBATCH --output=odestudy-report-%j.log
set -euo pipefail
root="${SLURM_SUBMIT_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}"
exe="$root/build/release/app/odestudy"
# One kernel thread per rank (the ranks already fill the cores); --threads N with
# --cpus-per-task=N runs N OpenMP threads in each rank instead.
export OMP_NUM_THREADS=1
# A job past half an hour has hung: end the run, naming it, instead of waiting for the time
# limit. The pages are rendered on rank 0's node (/usr/bin/python3 with matplotlib); without
# it, add --no-render and run /usr/bin/python3 reports/render.py reports on the login node.
timeout=(--job-timeout 1800)
# srun starts the ranks through Slurm's PMI (PMIx here; srun --mpi=list shows what the site
# offers); with an Open MPI not built for Slurm, `mpirun "$exe" report ...` inside the
# allocation does the same.
srun --mpi=pmix "$exe" report --out "$root/reports" "${timeout[@]}" "$@"
