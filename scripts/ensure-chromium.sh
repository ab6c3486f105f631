#!/usr/bin/env bash
# Browser tests drive Debian's headless Chromium (Playwright cannot download its own browser here).
set -eu
if command -v chromium >/dev/null 2>&1; then exit 0; fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  apt-get update -qq && apt-get install -y -qq chromium chromium-driver >/dev/null
else
  echo "chromium is missing: install Debian's chromium package (sudo apt-get install chromium) for the browser tests" >&2
  exit 1
fi
