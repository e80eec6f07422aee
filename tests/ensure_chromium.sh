#!/usr/bin/env bash
# Installs Debian's chromium for the real-browser meshcat tests when it is missing.
set -u
if command -v chromium >/dev/null 2>&1; then exit 0; fi
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) >/tmp/gddpg-chromium.log 2>&1 \
    || echo "chromium install failed (see /tmp/gddpg-chromium.log); browser tests will fail"
else
  echo "chromium missing and cannot be installed here (need root and apt-get)"
fi
exit 0
