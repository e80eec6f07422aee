#!/usr/bin/env bash
# Installs Debian's MathJax 2 (libjs-mathjax) for the notebook-export test when it is missing: exported
# notebooks load MathJax from /usr/share/javascript/mathjax (gddpg.course.export), never from a CDN.
# Never fails the build itself: tests/test_notebook_export.py fails with a clear message when it is still missing.
set -u
found() { [ -f /usr/share/javascript/mathjax/MathJax.js ] || [ -n "${GDDPG_MATHJAX:-}" ]; }
if found; then exit 0; fi
log=/tmp/gddpg-mathjax.log
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing libjs-mathjax for the notebook-export test (log: $log) ..."
  (apt-get update -qq -o DPkg::Lock::Timeout=300 && DEBIAN_FRONTEND=noninteractive apt-get install -o DPkg::Lock::Timeout=300 -y -qq libjs-mathjax) >>"$log" 2>&1 || echo "libjs-mathjax install failed (see $log)"
else
  echo "libjs-mathjax missing and cannot be installed here (needs root and apt-get); the export test will fail"
fi
found && echo "MathJax ready" || echo "MathJax still missing (see $log); the export test will fail"
exit 0
