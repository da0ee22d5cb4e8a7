#!/usr/bin/env bash
# Loads a crackscan report.html in headless Chromium, checks it and saves a PNG screenshot
# (docs/viewer.md, docs/pipeline.md). Optional test dependency: Debian `chromium`
# (apt-get install --no-install-recommends chromium); not needed to build or test.
#   bash scripts/check-report.sh [--expect-viewer] REPORT.html[#HASH] [OUT.png] [WIDTHxHEIGHT]
# Checks: the page references nothing outside itself; the browser logs no script error; with
# --expect-viewer the 3D view reports "viewer-ready" in #viewer-status (and no "viewer-error").
# A #HASH is handed to the page (e.g. '#view=crack:3&solo=1', docs/viewer.md).
# Prints the status line and the time from navigation to the view's ready state.
# Exit: 0 passed, 1 failed, 2 usage, 77 chromium not installed (ctest SKIP_RETURN_CODE).
# SCALE=0.5 renders at half the pixel density; WAIT_MS (default 8000) is the page's virtual-time
# budget, REPORT_TIMEOUT_S (default 120) the wall-clock limit per browser run.
# WebGL runs on SwiftShader (software), which Chromium asks to opt in to for trusted pages.
set -euo pipefail
expect_viewer=0
if [ "${1:-}" = "--expect-viewer" ]; then expect_viewer=1; shift; fi
usage="usage: check-report.sh [--expect-viewer] REPORT.html[#HASH] [OUT.png] [WIDTHxHEIGHT]"
[ $# -ge 1 ] && [ $# -le 3 ] || { echo "$usage" >&2; exit 2; }
arg="$1"
report="${arg%%#*}"
hash=""
[ "$report" != "$arg" ] && hash="#${arg#*#}"
out="${2:-${report%.html}.png}"
size="${3:-1200x2400}"
[[ "$size" =~ ^[0-9]+x[0-9]+$ ]] || { echo "check-report: size '$size' is not WIDTHxHEIGHT" >&2; exit 2; }
[ -f "$report" ] || { echo "check-report: $report not found" >&2; exit 1; }
browser="$(command -v chromium || command -v chromium-browser || true)"
[ -n "$browser" ] || { echo "check-report: chromium not installed (apt-get install chromium): skipped" >&2; exit 77; }

# The page must not reference anything outside itself (inline scripts, styles and data: URIs only).
if grep -Eiq '<script[^>]*[[:space:]]src=|<link[[:space:]]|(src|href)="(https?:|//|file:)|url\((["'"'"']?)(https?:|//)|@import' "$report"; then
  echo "check-report: $report is not self-contained (external reference found)" >&2; exit 1
fi

abs="$(cd "$(dirname "$report")" && pwd)/$(basename "$report")"
url="file://$abs$hash"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
flags=(--headless --no-sandbox --enable-unsafe-swiftshader --hide-scrollbars --mute-audio --no-first-run
       --window-size="${size/x/,}" --force-device-scale-factor="${SCALE:-1}"
       --virtual-time-budget="${WAIT_MS:-8000}")

# 1. The DOM after the page's scripts ran, with the browser's console log.
rm -rf "$tmp/profile"
if ! timeout "${REPORT_TIMEOUT_S:-120}" "$browser" "${flags[@]}" --user-data-dir="$tmp/profile" \
    --enable-logging=stderr --v=0 --dump-dom "$url" >"$tmp/dom.html" 2>"$tmp/log"; then
  tail -n 20 "$tmp/log" >&2; echo "check-report: chromium failed to load $report" >&2; exit 1
fi
grep -a 'CONSOLE' "$tmp/log" | sed -E 's/^\[[^]]*\] /check-report: console: /' >"$tmp/console" || true
cat "$tmp/console"
fail=0
if grep -Eq 'Uncaught|[Ee]rror' "$tmp/console"; then
  echo "check-report: the page logged an error (above)" >&2; fail=1
fi
status="$(grep -ao '<p id="viewer-status"[^>]*>[^<]*' "$tmp/dom.html" | head -n 1 | sed 's/.*>//' || true)"
if [ -n "$status" ]; then
  echo "check-report: status: $status"
  ready_ms="$(grep -ao 'data-ready-ms="[0-9.]*"' "$tmp/dom.html" | head -n 1 | grep -o '[0-9.]*' || true)"
  [ -n "$ready_ms" ] && echo "check-report: viewer ready ${ready_ms} ms after navigation"
fi
if [ "$expect_viewer" = 1 ]; then
  case "$status" in
    viewer-ready*) ;;
    "") echo "check-report: no 3D view in $report (#viewer-status missing)" >&2; fail=1 ;;
    *) echo "check-report: the 3D view is not ready: $status" >&2; fail=1 ;;
  esac
fi
[ "$fail" = 0 ] || exit 1

# 2. The screenshot (a fresh profile: nothing cached from the first load).
rm -rf "$tmp/profile"
if ! timeout "${REPORT_TIMEOUT_S:-120}" "$browser" "${flags[@]}" --user-data-dir="$tmp/profile" \
    --screenshot="$out" "$url" >/dev/null 2>"$tmp/log2"; then
  tail -n 20 "$tmp/log2" >&2; echo "check-report: chromium failed to take the screenshot" >&2; exit 1
fi
[ -s "$out" ] || { echo "check-report: no screenshot written" >&2; exit 1; }
echo "check-report: $report$hash rendered to $out ($(stat -c %s "$out") bytes)"
