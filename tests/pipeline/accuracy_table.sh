#!/bin/sh
# Regenerates the accuracy table (the paper's Table I protocol on the simulated Kinect):
# 4 subjects x 2 trials with every sensor flaw on, plus the Fig. 5 case (elbow marker covered
# for 150 frames), each through `armcap simulate` -> `armcap process` -> `armcap eval`.
#
#   tests/pipeline/accuracy_table.sh [ARMCAP] [WORKDIR] [JOBS]
#     ARMCAP   the armcap binary (default: build/daemon/armcap/armcap)
#     WORKDIR  where recordings and outputs go (default: /tmp/armcap-accuracy); existing
#              recordings are reused, so a second run only re-processes.
#     JOBS     trials run in parallel (default 1)
# Prints per trial RMS [deg], NRMS [%], r per joint, then the mean +- sd over the 8 trials and
# the Fig. 5 case (whole trial, and inside the occlusion only). Takes ~1-2 min per trial.
set -eu
ARMCAP=${1:-build/daemon/armcap/armcap}
WORK=${2:-/tmp/armcap-accuracy}
JOBS=${3:-1}
OCCLUDE_FROM=12.0   # s: the elbow is covered during the second reach...
OCCLUDE_TO=17.0     # ...for 5 s = 150 frames at 30 Hz (paper Fig. 5)
mkdir -p "$WORK"

if [ "${ACCURACY_ONE:-}" = 1 ]; then  # ARMCAP WORK name subject trial seed [simulate options]
  shift 2
  name=$1 subject=$2 trial=$3 seed=$4
  shift 4
  if [ ! -f "$WORK/$name/rec/truth.csv" ]; then
    rm -rf "$WORK/$name/rec"
    mkdir -p "$WORK/$name"
    "$ARMCAP" simulate --out "$WORK/$name/rec" --subject "$subject" --trial "$trial" \
      --seed "$seed" --quiet "$@" > "$WORK/$name/simulate.txt"
  fi
  "$ARMCAP" process "$WORK/$name/rec" --out "$WORK/$name/out" --quiet
  "$ARMCAP" eval --truth "$WORK/$name/rec/truth.csv" --estimate "$WORK/$name/out/angles.csv" \
    --json > "$WORK/$name/eval.json"
  echo "done $name" >&2
  exit 0
fi

{
  for subject in 1 2 3 4; do
    for trial in 1 2; do
      echo "s${subject}t${trial} $subject $trial $((100 * subject + trial))"
    done
  done
  echo "fig5 1 1 101 --occlude elbow:$OCCLUDE_FROM:$OCCLUDE_TO"
} | ACCURACY_ONE=1 xargs -P "$JOBS" -L 1 sh -c 'shift; exec "$0" "$@"' "$0" _ "$ARMCAP" "$WORK" \
    2>&1 >/dev/null | grep -v '^$' >&2 || true
/usr/bin/python3 - "$WORK" "$OCCLUDE_FROM" "$OCCLUDE_TO" <<'PY'
import csv, json, math, sys
work, t0, t1 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
joints = ["shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion"]
short = ["theta1 flex", "theta2 abd", "theta3 rot", "theta4 elbow"]
trials = [f"s{s}t{t}" for s in range(1, 5) for t in (1, 2)]
ev = {n: json.load(open(f"{work}/{n}/eval.json")) for n in trials + ["fig5"]}
def row(label, key, fmt, names):
    cells = []
    for j in joints:
        cells.append("; ".join(fmt % ev[n]["joints"][j][key] for n in names))
    print(f"  {label:10s}" + "".join(f"{c:>16s}" for c in cells))
print(f"{'':12s}" + "".join(f"{s:>16s}" for s in short))
for s in range(1, 5):
    names = [f"s{s}t1", f"s{s}t2"]
    print(f"Subject {s} (trial 1; 2)")
    row("RMS [deg]", "rms_deg", "%.2f", names)
    row("NRMS [%]", "nrms_percent", "%.2f", names)
    row("r", "pearson_r", "%.3f", names)
def stats(key, j):
    v = [ev[n]["joints"][j][key] for n in trials]
    m = sum(v) / len(v)
    return m, math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1))
print("Mean +- sd over the 8 trials")
for key, label, fmt in (("rms_deg", "RMS [deg]", "%.2f+-%.2f"), ("nrms_percent", "NRMS [%]", "%.2f+-%.2f"),
                        ("pearson_r", "r", "%.3f+-%.3f")):
    print(f"  {label:10s}" + "".join(f"{fmt % stats(key, j):>16s}" for j in joints))
ok = all(stats("rms_deg", j)[0] <= 2.0 for j in joints) and all(stats("pearson_r", j)[0] >= 0.97 for j in joints)
print("target (mean RMS <= 2.0 deg and r >= 0.97 for every joint):", "met" if ok else "NOT met")
print("Fig. 5 case (subject 1 trial 1, elbow covered %.1f-%.1f s)" % (t0, t1))
row("RMS [deg]", "rms_deg", "%.2f", ["fig5"])
row("r", "pearson_r", "%.3f", ["fig5"])
def read(path):
    out = []
    with open(path) as f:
        for r in csv.DictReader(f):
            out.append((float(r["time_s"]), [float(r[j + "_deg"]) if r[j + "_deg"] else math.nan for j in joints]))
    return out
truth, est = read(f"{work}/fig5/rec/truth.csv"), read(f"{work}/fig5/out/angles.csv")
def interp(t):
    for k in range(1, len(est)):
        if est[k][0] >= t:
            (ta, a), (tb, b) = est[k - 1], est[k]
            w = (t - ta) / (tb - ta)
            return [x + w * (y - x) for x, y in zip(a, b)]
    return [math.nan] * 4
inside = [(interp(t), v) for t, v in truth if t0 <= t <= t1]
rms = []
for j in range(4):
    d = [(e[j] - v[j]) ** 2 for e, v in inside if not math.isnan(e[j])]
    rms.append("%.2f (%d)" % (math.sqrt(sum(d) / len(d)), len(d)) if d else "-")
print(f"  {'occluded':10s}" + "".join(f"{c:>16s}" for c in rms) + "   RMS [deg] (samples) inside the occlusion")
rep = json.load(open(f"{work}/fig5/out/report.json"))["tracking"]["markers"]["elbow"]
print("  elbow in report.json: lost %.3f, samples left to the occlusion IK %d, occlusion segments %d"
      % (rep["lost"], rep["samples_left_to_occlusion_ik"], rep["occlusion_segments"]))
PY
