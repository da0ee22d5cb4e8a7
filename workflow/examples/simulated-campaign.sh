#!/usr/bin/env bash
# A small simulated campaign for trying `crackscan campaign` (docs/campaign.md): six members, three
# presets (demo, block, walkway-slab) and three scenes of the random family (tuning seeds), each
# cut short (--duration, 2 images per second at 1/5 resolution) so that a member's `crackscan run`
# takes about a minute on two cores; and a seventh member whose recording is a truncated copy of
# the demo's (it fails in the odometry, alone). Writes OUT/sims/<id>/ (simulations), OUT/members.csv
# and OUT/reduced.yaml (the pipeline options for 1/5-resolution images).
#
#   workflow/examples/simulated-campaign.sh OUT [CRACKSCAN] [SEEDS...]
#   crackscan campaign --recordings OUT/members.csv --config OUT/reduced.yaml --out OUT/campaign --jobs 2
set -euo pipefail
out=${1:?usage: simulated-campaign.sh OUT [CRACKSCAN] [SEEDS...]}
exe=${2:-crackscan}
shift $(( $# >= 2 ? 2 : 1 ))
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(21 22 23)
duration=${CRACKSCAN_CAMPAIGN_DURATION_S:-15}
mkdir -p "$out/sims"
short=(--duration "$duration" --image-scale 0.2 --camera-rate 2)

sim() {  # sim ID ARGS...: simulate once (kept when done)
  local id=$1; shift
  if [ -f "$out/sims/$id/summary.json" ]; then echo "simulated-campaign: $id already simulated"; return; fi
  rm -rf "$out/sims/$id"
  echo "simulated-campaign: crackscan simulate $* --out $out/sims/$id"
  "$exe" --log-level warn simulate "$@" --out "$out/sims/$id"
}

sim demo --preset demo                      # 12 s, 1/5 resolution, 2 Hz already
sim block --preset block "${short[@]}"
sim walkway --preset walkway-slab "${short[@]}"
for s in "${seeds[@]}"; do sim "random-$s" --random "$s" "${short[@]}"; done

# The broken member: the demo's bag cut in the middle (a copy interrupted on the way).
mkdir -p "$out/sims/broken"
size=$(stat -c %s "$out/sims/demo/recording.bag")
head -c $(( size / 2 )) "$out/sims/demo/recording.bag" >"$out/sims/broken/recording.bag"
cp "$out/sims/demo/calibration.yaml" "$out/sims/broken/calibration.yaml"

{
  echo "member,recording,calibration,gt"
  for id in demo block walkway $(printf 'random-%s ' "${seeds[@]}"); do
    echo "$id,sims/$id/recording.bag,sims/$id/calibration.yaml,sims/$id"
  done
  echo "broken,sims/broken/recording.bag,sims/broken/calibration.yaml,"
} >"$out/members.csv"

# 1/5-resolution images are 0.5-1 mm/px on the members: let such views measure (as `crackscan demo`).
cat >"$out/reduced.yaml" <<'YAML'
measurement:
  max_footprint_mm_per_px: 1.0
YAML
echo "simulated-campaign: $out/members.csv ($(($(wc -l <"$out/members.csv") - 1)) members), $out/reduced.yaml"
