#!/usr/bin/env bash
# Tools the test suite drives, from Debian's packages: headless Chromium for the browser tests (Playwright
# cannot download its own browser here) and a docker-compose client to validate docker-compose.yml.
set -eu
missing=""
command -v chromium >/dev/null 2>&1 || missing="$missing chromium chromium-driver"
command -v docker-compose >/dev/null 2>&1 || docker compose version >/dev/null 2>&1 || missing="$missing docker-compose"
if [ -z "$missing" ]; then exit 0; fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  apt-get update -qq && apt-get install -y -qq $missing >/dev/null
else
  echo "missing test tools:$missing (install Debian's packages: sudo apt-get install$missing)" >&2
  exit 1
fi
