#!/usr/bin/env bash
# Installs what odestudy needs on Debian 12, group by group, only what is missing: one line per
# group on screen, the output of apt-get and npm in a log file (build/setup-deps.log) that an
# error names. Idempotent: a second run installs nothing and writes no log. Needs root (or
# sudo) only when something is missing; runs apt-get update at most once, before the first
# install.
#   scripts/setup-deps.sh [--fuzz]   --fuzz: also clang 14 and its runtime libraries (libFuzzer,
#                                    the sanitizers), for the fuzz target (scripts/fuzz.sh)
# Also: selects OpenBLAS as the system's BLAS and LAPACK (CHOLMOD calls them; the reference
# BLAS made its factorizations 5 times slower) and says which is active; and, when
# web/package-lock.json exists, runs `npm ci` in web/ unless web/node_modules was installed
# from that very lock file. The sanitized build with g++ (preset asan) needs nothing more: g++ 12
# brings libasan and libubsan.
# Exit codes: 0 done, 2 bad argument, 1 no root or sudo, else that of the failing apt-get,
# update-alternatives or npm.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

# Package groups: "label|package ..." (Debian packages).
groups=(
  "build tools|build-essential cmake git pkg-config"
  "core libraries (Eigen, SUNDIALS, fmt, JSON, CLI11, Spectra, Boost)|libeigen3-dev libsundials-dev libfmt-dev nlohmann-json3-dev libcli11-dev libspectra-dev libboost-dev"
  "tests and benchmarks (GoogleTest, Google Benchmark)|libgtest-dev libgmock-dev libbenchmark-dev"
  "reports (matplotlib)|python3-matplotlib"
  "mesher (CGAL)|libcgal-dev"
  "sparse direct solver (CHOLMOD, OpenBLAS)|libsuitesparse-dev libopenblas0-pthread"
  "local server (cpp-httplib)|libcpp-httplib-dev"
  "MPI (Open MPI)|openmpi-bin libopenmpi-dev"
  "browser tests (Chromium)|chromium"
)
for arg in "$@"; do
  case "$arg" in
    --fuzz) groups+=("fuzzing (clang 14, libFuzzer)|clang-14 libclang-rt-14-dev") ;;
    *) echo "setup-deps: unknown argument '$arg' (accepted: --fuzz)" >&2; exit 2 ;;
  esac
done

# The log, started by the first command that writes to it; in build/ or, where that cannot be
# written, in the user's cache.
log="$root/build/setup-deps.log"
log_started=false
start_log() {
  $log_started && return 0
  if ! { mkdir -p "$(dirname "$log")" && : >"$log"; } 2>/dev/null; then
    log="${XDG_CACHE_HOME:-$HOME/.cache}/odestudy/setup-deps.log"
    mkdir -p "$(dirname "$log")" && : >"$log" || return 1
  fi
  echo "scripts/setup-deps.sh, $(date -u '+%Y-%m-%d %H:%M:%S UTC')" >>"$log"
  log_started=true
}

# Runs a command with its output in the log. On failure: ends the screen line with FAILED, says
# which command failed, names the log and shows its error lines; exits with the command's code.
logged() {
  start_log || { echo "FAILED"; echo "setup-deps: cannot write a log" >&2; exit 1; }
  echo "\$ $*" >>"$log"
  "$@" >>"$log" 2>&1
  local code=$?
  if [ $code -ne 0 ]; then
    echo "FAILED"
    echo "setup-deps: '$*' failed (exit $code); its output is in $log" >&2
    # The first error lines of this command's output (apt-get: "E: ...", npm: "npm error ...").
    awk '/^\$ / { n = 0 } /^(E:|npm ERR!|npm error) / && n < 4 { line[n++] = $0 }
         END { for (i = 0; i < n; i++) print "  " line[i] }' "$log" >&2
    exit $code
  fi
}

# How to become root, asked the first time something must be installed.
sudo=()
need_root() {
  if [ "$(id -u)" -eq 0 ]; then
    sudo=()
  elif command -v sudo >/dev/null; then
    sudo=(sudo)
  else
    echo "FAILED"
    echo "setup-deps: installing $* needs root, and sudo is not installed; as root: apt-get install $*" >&2
    exit 1
  fi
}

updated=false
apt_install() {
  need_root "$@"
  if ! $updated; then
    logged "${sudo[@]}" apt-get update
    updated=true
  fi
  logged "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "$@"
}

installed() {
  dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"
}

# One line: "setup-deps: <label> ... present", or "... installing <missing> ... done".
ensure() {
  local label="$1"
  shift
  printf 'setup-deps: %s ... ' "$label"
  if [ $# -eq 0 ]; then
    echo "present"
    return
  fi
  printf 'installing %s ... ' "$*"
  apt_install "$@"
  echo "done"
}

for group in "${groups[@]}"; do
  label="${group%%|*}"
  missing=()
  for p in ${group#*|}; do installed "$p" || missing+=("$p"); done
  ensure "$label" "${missing[@]}"
done

# Node.js and npm as commands, whoever installed them: a nodejs that bundles npm (NodeSource's)
# conflicts with Debian's npm package.
missing=()
command -v node >/dev/null || missing+=(nodejs)
command -v npm >/dev/null || missing+=(npm)
ensure "web tool chain (Node.js, npm)" "${missing[@]}"

# BLAS and LAPACK: the alternatives libblas.so.3-<triplet> and liblapack.so.3-<triplet> point to
# OpenBLAS (pthread build).
for lib in blas lapack; do
  printf 'setup-deps: %s ... ' "${lib^^}"
  name="$(update-alternatives --get-selections 2>/dev/null | awk -v l="lib$lib.so.3-" 'index($1, l) == 1 { print $1; exit }')"
  if [ -z "$name" ]; then
    echo "none installed (lib$lib.so.3 has no alternatives)"
    continue
  fi
  openblas="$(update-alternatives --list "$name" | grep -m 1 '/openblas-pthread/')"
  current="$(update-alternatives --query "$name" | sed -n 's/^Value: //p')"
  if [ -n "$openblas" ] && [ "$current" != "$openblas" ]; then
    need_root update-alternatives
    printf 'selecting OpenBLAS (was %s) ... ' "$current"
    logged "${sudo[@]}" update-alternatives --set "$name" "$openblas"
    current="$(update-alternatives --query "$name" | sed -n 's/^Value: //p')"
  fi
  case "$current" in
    */openblas-pthread/*) echo "OpenBLAS (pthread), $current" ;;
    */openblas*) echo "OpenBLAS, $current" ;;
    */blas/* | */lapack/*) echo "reference (slow), $current" ;;
    *) echo "$current" ;;
  esac
done

# The web page's packages, exactly as web/package-lock.json pins them. node_modules is up to
# date when the stamp written after the last `npm ci` holds the lock file's hash (npm ci
# removes node_modules first, and with it an old stamp).
if [ -f "$root/web/package-lock.json" ]; then
  printf 'setup-deps: web/node_modules (npm ci) ... '
  stamp="$root/web/node_modules/.setup-deps-lock.sha256"
  want="$(sha256sum "$root/web/package-lock.json" | cut -d ' ' -f 1)"
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    echo "up to date"
  else
    printf 'installing ... '
    logged env -C "$root/web" npm ci --no-audit --no-fund
    mkdir -p "$(dirname "$stamp")" && echo "$want" >"$stamp"  # no node_modules without packages
    echo "done"
  fi
fi
