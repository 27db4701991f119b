#!/usr/bin/env bash
# Idempotent setup for a fresh Debian 12 machine (run as root, or with sudo available):
# the Debian packages aldmp builds against, and a project-local venv holding the
# PyPI LCM wheel (lcm==1.5.3) plus the Python tools of the experiments.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libsundials-dev libyaml-cpp-dev libgtest-dev libbenchmark-dev
  # executive/src/auth.cpp: HMAC-SHA-256 of commands, the session id from the OS CSPRNG
  libsodium-dev
  libglib2.0-0 python3 python3-venv python3-pip default-jdk-headless
  iproute2 rt-tests util-linux procps hyperfine
  # tests/install/verify_unit.cmake: systemd-analyze verify of the installed unit
  systemd
  # scripts/fuzz.sh: clang with libFuzzer and its sanitizer runtimes; OpenMP for clang, which
  # the SUNDIALS CMake package asks for
  clang-14 libfuzzer-14-dev libclang-rt-14-dev libomp-14-dev
  # scripts/tidy.sh (run by scripts/test.sh), scripts/format.sh
  clang-tidy-14 clang-format-14
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  log=$(mktemp)
  if ! { "${sudo_cmd[@]}" apt-get update -qq &&
         DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq \
           --no-install-recommends "${missing[@]}"; } >"$log" 2>&1; then
    cat "$log" >&2
    echo "setup: apt-get failed (log above)" >&2
    exit 1
  fi
  rm -f "$log"
fi

venv="$here/.venv"
if [ ! -x "$venv/bin/python" ]; then
  echo "setup: creating $venv"
  python3 -m venv "$venv"
fi
if ! cmp -s "$here/requirements.txt" "$venv/.requirements.installed" 2>/dev/null; then
  "$venv/bin/python" -m pip install -q --disable-pip-version-check -r "$here/requirements.txt"
  cp "$here/requirements.txt" "$venv/.requirements.installed"
fi
# The Python package aldmp (pyproject.toml, docs/python.md); rebuilds incrementally in build/python/.
"$venv/bin/python" -m pip install -q --disable-pip-version-check --no-build-isolation "$here"
echo "setup: done (LCM prefix: $("$venv/bin/python" -c 'import lcm,os;print(os.path.dirname(os.path.dirname(lcm.__file__)))'))"
