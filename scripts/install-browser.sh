#!/usr/bin/env bash
# Install Debian's Chromium and its WebDriver for the browser tests (tests/test_html_browser.py,
# tests/test_web.py) when they are missing. As root: apt-get; otherwise print the command and
# exit 0 (the browser tests then skip, naming the same command).
set -euo pipefail
if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then
    exit 0
fi
CMD="apt-get update && apt-get install -y chromium chromium-driver"
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing chromium and chromium-driver for the browser tests"
    export DEBIAN_FRONTEND=noninteractive
    if ! { apt-get update -qq && apt-get install -y -qq chromium chromium-driver >/dev/null; }; then
        echo "warning: could not install chromium; the browser tests will skip. Run: $CMD" >&2
    fi
else
    echo "browser tests need chromium and chromium-driver; as root run: $CMD"
fi
exit 0
