#!/usr/bin/env bash
# Installs the Debian packages odestudy needs, only those that are missing, and says which.
# Idempotent: a second run installs nothing. Needs root (or sudo) only when something is missing.
#   scripts/setup-deps.sh [--fuzz]   --fuzz: also clang 14 and its runtime libraries (libFuzzer,
#                                    the sanitizers), for the fuzz target (scripts/fuzz.sh)
# The sanitized build with g++ (preset asan) needs nothing more: g++ 12 brings libasan and
# libubsan.
set -euo pipefail

packages=(
  build-essential cmake git
  libeigen3-dev libsundials-dev libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libfmt-dev libspectra-dev libboost-dev
  python3-matplotlib
)
for arg in "$@"; do
  case "$arg" in
    --fuzz) packages+=(clang-14 libclang-rt-14-dev) ;;
    *) echo "setup-deps: unknown argument '$arg' (accepted: --fuzz)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "setup-deps: installing ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup-deps: done"
