#!/usr/bin/env bash
# Installs Debian's chromium for the real-browser meshcat tests when it is missing.
# Never fails the build itself: the browser tests fail with a clear message when
# chromium is still missing, so the cause shows up in the test report.
set -u
found() { command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; }
if found; then exit 0; fi
log=/tmp/gddpg-chromium.log
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing chromium for the browser tests (log: $log) ..."
  # Several checkouts may run `make test` at once: wait for apt's lock instead of failing.
  apt_opts=(-o DPkg::Lock::Timeout=300 -y -qq)
  for attempt in 1 2; do
    if (apt-get update -qq -o DPkg::Lock::Timeout=300 && DEBIAN_FRONTEND=noninteractive apt-get install "${apt_opts[@]}" chromium) >>"$log" 2>&1; then
      break
    fi
    echo "chromium install attempt $attempt failed (see $log)"
    sleep 5
  done
else
  echo "chromium missing and cannot be installed here (needs root and apt-get); browser tests will fail"
fi
if found; then
  echo "chromium ready: $( (chromium --version || chromium-browser --version) 2>/dev/null | tail -1)"
else
  echo "chromium still missing (see $log); browser tests will fail"
fi
exit 0
