#!/usr/bin/env bash
# Tools the test suite drives, from Debian's packages: headless Chromium for the browser tests (Playwright
# cannot download its own browser here), a docker-compose client to validate docker-compose.yml, Mono and npm.
set -eu
missing=""
command -v chromium >/dev/null 2>&1 || missing="$missing chromium chromium-driver"
command -v docker-compose >/dev/null 2>&1 || docker compose version >/dev/null 2>&1 || missing="$missing docker-compose"
# Mono's C# compiler and runtime build and run the Unity package's protocol core (tests/headsets).
{ command -v mcs && command -v mono; } >/dev/null 2>&1 || missing="$missing mono-mcs mono-runtime"
command -v npm >/dev/null 2>&1 || missing="$missing npm"
if [ -n "$missing" ]; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update -qq && apt-get install -y -qq $missing >/dev/null
  else
    echo "missing test tools:$missing (install Debian's packages: sudo apt-get install$missing)" >&2
    exit 1
  fi
fi
# iwer (npm), the emulated WebXR headset the headset tests inject into the page (tests only, never served).
iwer_dir="$(cd "$(dirname "$0")/.." && pwd)/tests/headsets/js"
[ -f "$iwer_dir/node_modules/iwer/build/iwer.js" ] || (cd "$iwer_dir" && npm ci --no-audit --no-fund --silent)
# The real dataset loaders the export tests load our files with (tests/exports/loaders-requirements.txt), in
# a venv of their own per machine: lerobot needs Python >= 3.12 (the project runs on 3.11) and its own torch
# (a CUDA build from PyPI, ~6.5 GB; built once, reused by every clone until the requirements change).
loaders_req="$(cd "$(dirname "$0")/.." && pwd)/tests/exports/loaders-requirements.txt"
loaders_venv="${DEXLAB_LOADERS_VENV:-$HOME/.cache/dexlab/loaders-$(sha256sum "$loaders_req" | cut -c1-12)}"
if [ ! -f "$loaders_venv/.complete" ]; then
  py=""
  for candidate in python3.13 python3.12 "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.1[2-9]*/bin/python3; do
    if "$candidate" -c 'import sys; assert sys.version_info >= (3, 12)' >/dev/null 2>&1; then py="$candidate"; break; fi
  done
  if [ -z "$py" ]; then
    echo "missing test tool: a Python >= 3.12 for the dataset-loader venv (lerobot needs it)" >&2
    exit 1
  fi
  echo "building the dataset-loader venv (lerobot, robomimic) in $loaders_venv with $py" >&2
  rm -rf "$loaders_venv" && "$py" -m venv "$loaders_venv"
  "$loaders_venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$loaders_req"
  touch "$loaders_venv/.complete"
fi
