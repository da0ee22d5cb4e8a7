#!/usr/bin/env bash
# Renders a crackscan report.html in headless Chromium and saves a PNG screenshot, so one can check
# that the self-contained page renders (docs/pipeline.md). Optional test dependency: Debian
# `chromium` (apt-get install --no-install-recommends chromium); not needed to build or test.
#   bash scripts/check-report.sh REPORT.html [OUT.png] [WIDTHxHEIGHT]
# SCALE=0.5 renders at half the pixel density (a smaller PNG of the same layout).
set -euo pipefail
report="${1:?usage: check-report.sh REPORT.html [OUT.png] [WIDTHxHEIGHT]}"
out="${2:-${report%.html}.png}"
size="${3:-1200x2400}"
[ -f "$report" ] || { echo "check-report: $report not found" >&2; exit 1; }
browser="$(command -v chromium || command -v chromium-browser || true)"
[ -n "$browser" ] || { echo "check-report: chromium not installed (apt-get install chromium)" >&2; exit 2; }
# The page must not reference anything outside itself.
if grep -Eq 'https?://|<script|<link ' "$report"; then
  echo "check-report: $report is not self-contained (external reference found)" >&2; exit 1
fi
abs="$(cd "$(dirname "$report")" && pwd)/$(basename "$report")"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
timeout 120 "$browser" --headless --no-sandbox --disable-gpu --hide-scrollbars --user-data-dir="$tmp" \
  --window-size="${size/x/,}" --force-device-scale-factor="${SCALE:-1}" --screenshot="$out" "file://$abs" >/dev/null 2>"$tmp/log" || {
  cat "$tmp/log" >&2; echo "check-report: chromium failed" >&2; exit 1; }
[ -s "$out" ] || { echo "check-report: no screenshot written" >&2; exit 1; }
echo "check-report: $report rendered to $out ($(stat -c %s "$out") bytes)"
