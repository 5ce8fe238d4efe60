#!/usr/bin/env bash
# Installs the Debian 12 packages roughgas needs, if any is missing. Needs root (CI runs as root).
#   install-deps.sh         what the build, `make serve` and the tests need
#   install-deps.sh slurm   also a single-host Slurm (slurmctld, slurmd, the client commands,
#                           munge): test_slurm runs this itself, so `make serve` stays light
#   install-deps.sh fuzz    also clang and libFuzzer (make fuzz, test_fuzz), optional: a failure
#                           only warns (test_fuzz is skipped without them)
set -euo pipefail
if [ "${1:-}" = fuzz ]; then
  bash "$0" || exit 1
  for p in clang libclang-rt-14-dev; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" && continue
    { [ "$(id -u)" -eq 0 ] && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
        --no-install-recommends "$p"; } ||
      echo "install-deps: $p not installed (optional: make fuzz and test_fuzz need it)" >&2
  done
  exit 0
fi
pkgs=(build-essential cmake pkg-config libmicrohttpd-dev libjansson-dev libsqlite3-dev sqlite3
      libgsl-dev libcurl4-openssl-dev libgnutls28-dev curl jq gnuplot-nox openssl libjs-dygraphs
      chromium chromium-driver)
if [ "${1:-}" = slurm ]; then
  pkgs+=(slurmctld slurmd slurm-client munge)
fi
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "install-deps: installing ${missing[*]}" >&2
if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: missing packages and not root; run: sudo apt-get install ${missing[*]}" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
