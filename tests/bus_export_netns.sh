#!/usr/bin/env bash
# The bus export seen from outside the process, inside a private network namespace:
#   process 1: `maploc run` of the KITTI chain (camera -> vo -> mcl) on memq://, exporting
#              STATS_.* and POSE_.* (and every 5th PARTICLES) to udpm://...?ttl=0
#   process 2: `maploc top --url ... --once` sees the STATS_ and POSE_ channels, and none of the
#              in-process ones (CAMERA_STEREO, VO_DELTA stay in the process)
#   process 3: LCM's lcm-logger records the export; the recording holds every POSE_MCL the
#              filter published and every 5th PARTICLES
# usage: bus_export_netns.sh MAPLOC_BIN SOURCE_DIR WORK_DIR VENV
# Exit 77 (ctest: skipped) when no network namespace can be created (unprivileged CI).
set -euo pipefail
bin=$1 src=$2 work=$3 venv=$4
source "$(dirname "${BASH_SOURCE[0]}")/netns.sh"
maploc_enter_netns "$@"
maploc_netns_multicast
url="udpm://239.255.76.67:7667?ttl=0"
rm -rf "$work" && mkdir -p "$work" && cd "$work"
cat > chain.yaml <<YAML
bus:
  url: "memq://"
  export: {url: "$url", channels: ["STATS_.*", "POSE_.*"], decimate: {PARTICLES: 5}}
modules:
  camera: {kitti: "$src/data/kitti_06", rate_hz: 10}
  vo: {calib: "$src/data/kitti_06/calib.txt"}
  mcl: {osm: "$src/data/kitti_06/kitti_06.osm"}
YAML

logger_bin=$(ls "$venv"/lib/python3*/site-packages/bin/lcm-logger | head -n1)
"$logger_bin" -q -f -l "$url" --flush-interval=20 exported.lcm &
logger=$!
trap 'kill "$logger" 2>/dev/null || true' EXIT
sleep 0.5
# 40 frames at 10 Hz: about 4 s of data; top listens for 2.5 s of it.
"$bin" run --config chain.yaml > run_summary.txt 2> run_log.txt &
run=$!
sleep 1
"$bin" top --url "$url" --once --window 2.5 > top.txt
wait "$run"
sleep 0.5
kill -INT "$logger"
wait "$logger" || true
cat top.txt
cat run_summary.txt

ok=1
check() {  # check DESCRIPTION COMMAND...
  local what=$1; shift
  if "$@"; then echo "ok   $what"; else echo "FAIL $what"; ok=0; fi
}
check "top (another process) sees POSE_MCL" grep -q '^POSE_MCL ' top.txt
check "top sees STATS_VO" grep -q '^STATS_VO ' top.txt
check "top sees STATS_MCL" grep -q '^STATS_MCL ' top.txt
check "top shows the modules' state column" grep -Eq '^mcl .* (ok|STALE)' top.txt
check "top does not see CAMERA_STEREO (not exported)" bash -c '! grep -q "^CAMERA_STEREO " top.txt'
check "top does not see VO_DELTA (not exported)" bash -c '! grep -q "^VO_DELTA " top.txt'
check "the export dropped nothing" grep -q ' 0 dropped (queue full), 0 errors' run_summary.txt

published=$(sed -n 's/^  -> POSE_MCL *published \([0-9]*\),.*/\1/p' run_summary.txt)
particles=$(sed -n 's/^  -> PARTICLES *published \([0-9]*\),.*/\1/p' run_summary.txt)
"$bin" top --log exported.lcm --once > logged.txt
cat logged.txt
logged_pose=$(awk '$1 == "POSE_MCL" {print $3}' logged.txt)
logged_particles=$(awk '$1 == "PARTICLES" {print $3}' logged.txt)
# Every 5th message from the first: ceil(published / 5).
expect_particles=$(( (particles + 4) / 5 ))
check "lcm-logger recorded every POSE_MCL ($logged_pose of $published)" test "${logged_pose:-0}" = "$published"
check "lcm-logger recorded every 5th PARTICLES ($logged_particles, expected $expect_particles)" \
  test "${logged_particles:-0}" = "$expect_particles"
check "lcm-logger recorded STATS_BUS_EXPORT" grep -q '^STATS_BUS_EXPORT ' logged.txt
[ "$ok" = 1 ]
