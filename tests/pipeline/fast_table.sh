#!/bin/sh
# Fast movement end to end: the protocol performed at peak joint velocities of 200, 400 and
# 800 deg/s (`armcap simulate --peak-velocity`, every sensor flaw on, the motion blur
# integrated over the colour exposure), each through `armcap process` -> `armcap eval`.
#
#   tests/pipeline/fast_table.sh [ARMCAP] [WORKDIR] [EXPOSURE_MS]
#     ARMCAP       the armcap binary (default: build/daemon/armcap/armcap)
#     WORKDIR      where recordings and outputs go (default: /tmp/armcap-fast); existing
#                  recordings are reused, so a second run only re-processes.
#     EXPOSURE_MS  the colour exposure (default 25, a Kinect v1 indoors; shorter shows what
#                  a brighter room or a camera with a set exposure would keep).
# Prints per speed and marker the fraction of frames located (detected + tracked, from
# report.json; the part tracked by the blob search in brackets), the fraction of samples
# with angles, and per joint the RMS against the truth (on the samples that have angles).
# Per-frame detail, and whether each located position is right: bench_fast_tracking.
# About 15 s per speed to simulate and 30 s to process.
set -eu
ARMCAP=${1:-build/daemon/armcap/armcap}
WORK=${2:-/tmp/armcap-fast}
EXPOSURE=${3:-25}
mkdir -p "$WORK"
for speed in 200 400 800; do
  dir="$WORK/v$speed-e$EXPOSURE"
  if [ ! -f "$dir/rec/truth.csv" ]; then
    rm -rf "$dir/rec"
    mkdir -p "$dir"
    "$ARMCAP" simulate --out "$dir/rec" --subject 1 --trial 1 --seed 101 \
      --peak-velocity "$speed" --exposure "$EXPOSURE" --quiet
  fi
  "$ARMCAP" process "$dir/rec" --out "$dir/out" --quiet
  "$ARMCAP" eval --truth "$dir/rec/truth.csv" --estimate "$dir/out/angles.csv" --json \
    > "$dir/eval.json"
done
/usr/bin/python3 - "$WORK" "$EXPOSURE" <<'PY'
import csv, json, sys
work, exposure = sys.argv[1], sys.argv[2]
joints = ["shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion"]
print(f"colour exposure {exposure} ms")
print("peak deg/s  located: shoulder   elbow   hand   (by blob)   angles   RMS deg: th1   th2   th3   th4  mean")
for speed in (200, 400, 800):
    rep = json.load(open(f"{work}/v{speed}-e{exposure}/out/report.json"))["tracking"]["markers"]
    ev = json.load(open(f"{work}/v{speed}-e{exposure}/eval.json"))
    with open(f"{work}/v{speed}-e{exposure}/out/angles.csv") as f:
        rows = list(csv.DictReader(f))
    given = sum(1 for r in rows if r["elbow_flexion_deg"]) / max(1, len(rows))
    loc = [rep[m]["detected"] + rep[m]["tracked"] for m in ("shoulder", "elbow", "hand")]
    blob = [rep[m].get("tracked_by_blob", 0.0) for m in ("shoulder", "elbow", "hand")]
    rms = [ev["joints"][j]["rms_deg"] for j in joints]
    print(f"{speed:10d}  {100 * loc[0]:16.1f}% {100 * loc[1]:6.1f}% {100 * loc[2]:5.1f}%"
          f"   ({100 * max(blob):.1f}%)  {100 * given:7.1f}%   "
          + " ".join(f"{r:5.2f}" for r in rms) + f" {ev['mean']['rms_deg']:5.2f}")
PY
