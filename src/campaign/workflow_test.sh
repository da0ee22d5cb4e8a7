#!/usr/bin/env bash
# The campaign workflow end to end (docs/campaign.md): `crackscan campaign` -> snakemake ->
# workflow/Snakefile -> `crackscan campaign member` jobs -> index, on three members whose
# `crackscan run` is a stand-in script (--member-exe) so that it takes seconds: one ok member, one
# whose recording is broken (fails alone, named in the index), one that is added later. Checks
# that a re-run redoes only the failed member, and with --profile slurm (PROFILE=slurm, run by
# the campaign_workflow_slurm test) the same through a local single-node Slurm.
#
#   workflow_test.sh CRACKSCAN SOURCE_DIR [local|slurm]
# Exit 77 (skip) without snakemake, or for slurm where scripts/slurm-local.sh cannot start one.
set -euo pipefail
crackscan=$1
src=$2
mode=${3:-local}
skip=77
command -v snakemake >/dev/null 2>&1 || { echo "SKIP: snakemake not installed (apt-get install snakemake)"; exit $skip; }

work=$(mktemp -d "${TMPDIR:-/tmp}/campaign_workflow_${mode}.XXXXXX")
slurm_dir=""
cleanup() {
  if [ -n "$slurm_dir" ]; then bash "$src/scripts/slurm-local.sh" stop "$slurm_dir" >/dev/null 2>&1 || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

profile_args=()
if [ "$mode" = slurm ]; then
  slurm_dir=$work/slurm
  # Its own ports and folder: a cluster started by hand (scripts/slurm-local.sh start) is left alone.
  # Tests install nothing: without Slurm installed this skips.
  rc=0
  out=$(CRACKSCAN_SLURM_INSTALL=0 CRACKSCAN_SLURM_CTLD_PORT=16837 CRACKSCAN_SLURM_SLURMD_PORT=16838 \
        bash "$src/scripts/slurm-local.sh" start "$slurm_dir") || rc=$?
  if [ $rc -ne 0 ]; then slurm_dir=""; echo "SKIP: no local Slurm (exit $rc)"; exit $skip; fi
  eval "$out"
  # The test cluster's partition is the default one. (The profile's one status check per second
  # is the most Snakemake 7.21 keeps: a higher rate becomes one check every 33 s.)
  profile_args=(--profile slurm --snakemake-arg --latency-wait --snakemake-arg 5)
fi

# Stand-in for `crackscan run`: writes what the report reads (timings.json, cracks.json,
# report.html) and counts its calls; a recording that says "truncated" fails in the cleaning.
cat >"$work/fake-run.sh" <<'EOF'
#!/bin/sh
out=""; rec=""
while [ $# -gt 0 ]; do
  case "$1" in --out) out="$2"; shift;; --recording) rec="$2"; shift;; esac; shift
done
echo "$rec" >>"$(dirname "$0")/calls.txt"
echo "[info] [1/8] odometry"
if grep -q truncated "$rec"; then
  echo '{"stages":[{"stage":"odometry","seconds":1.5}]}' >"$out/timings.json"
  echo "[error] $rec: bag ends inside a chunk (truncated?)"; exit 1
fi
echo '{"stages":[{"stage":"odometry","seconds":1.5},{"stage":"report","seconds":0.5}],
 "odometry_quality":{"ok":true,"scans":{"suspect":0,"lost":0}}}' >"$out/timings.json"
echo '{"cracks":[{"max_width_mm":0.4},{"max_width_mm":1.1}],"summary":{"stations":10,"stations_measured":8}}' >"$out/cracks.json"
echo "<html></html>" >"$out/report.html"
EOF
chmod +x "$work/fake-run.sh"
echo fine >"$work/a.bag"
echo truncated >"$work/b.bag"
echo fine >"$work/c.bag"
printf 'member,recording,calibration\nm-a,a.bag,cal.yaml\nm-b,b.bag,cal.yaml\n' >"$work/r.csv"

campaign() {
  "$crackscan" campaign --recordings "$work/r.csv" --out "$work/c" --jobs 2 --threads 1 --mem-mb 200 \
    --runtime-min 5 --compare off --workflow "$src/workflow" --member-exe "$work/fake-run.sh" \
    "${profile_args[@]}" "$@"
}
json() { python3 -c "import json,sys; j=json.load(open('$work/c/index.json')); print($1)"; }
fail() { echo "FAIL: $*"; exit 1; }

echo "== first run: m-b fails alone"
rc=0; campaign >"$work/run1.txt" 2>&1 || rc=$?
cat "$work/run1.txt"
[ $rc -eq 1 ] || fail "exit status $rc, expected 1 (one member failed)"
[ "$(json "j['counts']['ok'], j['counts']['failed']")" = "1 1" ] || fail "counts $(json "j['counts']")"
[ "$(json "j['members'][1]['failure']['stage']")" = cleaning ] || fail "stage of m-b"
grep -q "m-b" "$work/c/index.html" && grep -q "failed in stage cleaning" "$work/c/index.html" || fail "index.html"
[ "$(wc -l <"$work/calls.txt")" -eq 2 ] || fail "$(wc -l <"$work/calls.txt") member runs, expected 2"

echo "== second run: repaired recording, a new member: only m-b and m-c run"
echo fine >"$work/b.bag"
printf 'm-c,c.bag,cal.yaml\n' >>"$work/r.csv"
campaign >"$work/run2.txt" 2>&1 || { cat "$work/run2.txt"; fail "second run"; }
cat "$work/run2.txt"
[ "$(json "j['counts']['ok']")" = 3 ] || fail "counts $(json "j['counts']")"
[ "$(grep -c . "$work/calls.txt")" -eq 4 ] || fail "$(wc -l <"$work/calls.txt") member runs in all, expected 4"
[ "$(grep -c b.bag "$work/calls.txt")" -eq 2 ] && [ "$(grep -c a.bag "$work/calls.txt")" -eq 1 ] || fail "calls"

echo "== third run: nothing to do"
campaign >"$work/run3.txt" 2>&1 || { cat "$work/run3.txt"; fail "third run"; }
[ "$(grep -c . "$work/calls.txt")" -eq 4 ] || fail "a member ran again"
echo "== fourth run: against a previous campaign: the change is in the index, nothing runs again"
cp -a "$work/c" "$work/old"
campaign --previous "$work/old" >"$work/run4.txt" 2>&1 || { cat "$work/run4.txt"; fail "fourth run"; }
[ "$(grep -c . "$work/calls.txt")" -eq 4 ] || fail "a member ran again for --previous"
[ "$(json "j['members'][0]['change']['source'], j['members'][0]['change']['delta_cracks']")" = "previous run 0" ] ||
  fail "change $(json "j['members'][0]['change']")"
echo "PASS ($mode)"
