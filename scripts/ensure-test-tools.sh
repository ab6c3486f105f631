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
