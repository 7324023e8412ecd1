#!/bin/sh
# armcap cameras and armcap process through the freenect backend on fakenect's replay of
# DUMPS/sim (make_dumps.sh), as Debian's `fakenect` wrapper runs a program: LD_LIBRARY_PATH
# at fakenect's libfreenect, FAKENECT_PATH at the dump.
#
# Usage: fakenect_cli_test.sh ARMCAP DUMPS FAKENECT_DIR
#
# 1. `armcap cameras --list` and `armcap cameras` name the replay, the depth path and the
#    accelerometer, stream to the end of the dump and report that end as a lost device.
# 2. `armcap cameras --record DIR` records the stream; `armcap process DIR` (given the
#    recording's camera.json: the body_from_camera a Kinect cannot carry) gives the angles
#    of `armcap process` on the simulated recording itself. They differ by what a Kinect v1
#    does to depth: raw 11-bit steps (6.5 mm at 1.5 m, +-3.3 mm) and the re-projection
#    through the IR camera's view move a marker's depth by a few millimetres; over the
#    30 cm segments that is up to ~1 degree, most for the shoulder's rotation (from the
#    forearm's direction, short when the elbow is nearly straight). Tolerance per joint:
#    RMS <= 1 deg, max <= 3 deg (measured: RMS <= 0.58, max 1.75 deg, shoulder rotation).
#    Before that, the recording as made (no body_from_camera) takes its gravity from the
#    accelerometer readings it kept (gravity.txt).
# 3. Without a dump (FAKENECT_PATH unset) the open fails with one line instead of fakenect
#    ending the process.
set -eu
armcap=$1
dumps=$2
fakenect_dir=$3
if [ ! -e "$fakenect_dir/libfreenect.so.0.5" ]; then
  echo "SKIP: fakenect's libfreenect.so.0.5 is not in $fakenect_dir (Debian: libfreenect0.5)"
  exit 77
fi
work=$(mktemp -d "${TMPDIR:-/tmp}/armcap-fakenect-cli.XXXXXX")
trap 'rm -rf "$work"' EXIT INT TERM
fail() { echo "FAIL: $*"; exit 1; }
expect_line() {  # FILE TEXT
  grep -qF -- "$2" "$1" || { cat "$1"; fail "no line with '$2'"; }
}

LD_LIBRARY_PATH="$fakenect_dir" FAKENECT_PATH="$dumps/sim" "$armcap" cameras --list >"$work/list.txt"
cat "$work/list.txt"
expect_line "$work/list.txt" "freenect: 1 Kinect for Xbox 360"
expect_line "$work/list.txt" "  [1] Kinect for Xbox 360  fakenect replay of $dumps/sim (no serial)"

# Long enough for the whole dump on a loaded machine: the end of the dump ends the check.
LD_LIBRARY_PATH="$fakenect_dir" FAKENECT_PATH="$dumps/sim" \
  "$armcap" cameras --seconds 40 --record "$work/rec-freenect" >"$work/cameras.txt"
cat "$work/cameras.txt"
expect_line "$work/cameras.txt" "opened: Kinect for Xbox 360 (fakenect replay), serial #0, 640x480, fx 525.0 fy 525.0 px, 30 Hz nominal, raw 11-bit depth registered by armcap (nominal Kinect geometry), accelerometer"
expect_line "$work/cameras.txt" "100% with depth"
expect_line "$work/cameras.txt" "then: fakenect's dump $dumps/sim ended (libfreenect's event loop failed, as for an unplugged Kinect)"
expect_line "$work/cameras.txt" "1 of 1 camera passed"
frames=$(grep -c . "$dumps/rec/rgb.txt")
frames=$((frames - 2))  # two comment lines
expect_line "$work/cameras.txt" "recorded $frames frames to $work/rec-freenect"

# The accelerometer is kept (gravity.txt, a reading per colour frame after the first) and `armcap process`
# of the recording as made (camera.json without body_from_camera: a Kinect cannot know its
# mounting) takes its gravity from it: the mean of the readings at the 5 frames over the
# first 2 s it measures on (0, 0.5, ... 2 s), to 0.01 deg; the dump's camera is tilted 15
# deg up and pitches 5 more from 1.5 s on, so the first reading is 15 deg within the
# accelerometer's counts (0.1 deg).
[ -s "$work/rec-freenect/gravity.txt" ] || fail "no gravity.txt in the recording"
# (fakenect plays a tilt state after each colour frame: the first frame comes before any.)
readings=$(grep -vc '^#' "$work/rec-freenect/gravity.txt")
[ "$readings" -ge $((frames - 1)) ] || fail "gravity.txt has $readings readings for $frames frames"
"$armcap" process "$work/rec-freenect" --out "$work/out-gravity" --quiet
python3 - "$work/rec-freenect" "$work/out-gravity/report.json" <<'PY'
import json, math, sys
def rows(name):
    return [l.split() for l in open(sys.argv[1] + "/" + name) if not l.startswith("#")]
colour = [float(r[0]) for r in rows("rgb.txt")]
readings = {r[0]: [float(v) for v in r[1:]] for r in rows("gravity.txt")}
m = json.load(open(sys.argv[2]))["tracking"]["mounting"]
def tilt(g):
    return math.degrees(math.asin(-g[2] / math.sqrt(sum(x * x for x in g))))
# The frames `armcap process` measures on: the first at or after 0, 0.5, ... 2 s.
picked = ["%.6f" % next(t for t in colour if t >= colour[0] + k * 0.5) for k in range(5)]
used = [readings[t] for t in picked if t in readings]
mean = [sum(r[i] for r in used) for i in range(3)]
expected = tilt(mean)
first = tilt(next(iter(readings.values())))
print("gravity: source %s, kind %s, tilt %.3f deg (mean of %d readings %.3f, first reading %.3f)"
      % (m["source"], m["kind"], m["tilt_deg"], len(used), expected, first))
ok = (m["source"] == "gravity (accelerometer)" and m["kind"] == "gravity"
      and abs(m["tilt_deg"] - expected) < 0.01 and abs(first - 15) < 0.1
      and m["status"] == "gravity only: tilt and roll measured, yaw assumed (not calibrated)")
sys.exit(0 if ok else "FAIL: the recording's accelerometer was not used: %s" % json.dumps(m))
PY

cp "$dumps/rec/camera.json" "$work/rec-freenect/camera.json"
flags=$(sed -n 's/.*"side": *"\([a-z]*\)".*/--side \1/p' "$dumps/rec/subject.json")
"$armcap" process "$dumps/rec" --out "$work/out-dir" --quiet
# shellcheck disable=SC2086
"$armcap" process "$work/rec-freenect" --out "$work/out-freenect" --quiet $flags \
  --upper-arm-length "$(sed -n 's/.*"upper_arm_length_m": *\([0-9.]*\).*/\1/p' "$dumps/rec/subject.json")" \
  --forearm-length "$(sed -n 's/.*"forearm_length_m": *\([0-9.]*\).*/\1/p' "$dumps/rec/subject.json")"

python3 - "$work/out-dir/angles.csv" "$work/out-freenect/angles.csv" <<'PY'
import csv, math, sys
def load(path):
    rows = list(csv.reader(open(path)))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]
header, directory = load(sys.argv[1])
_, freenect = load(sys.argv[2])
# The recording through freenect keeps the Kinect's clock: compare by offset from the start.
t0d, t0f = directory[0][0], freenect[0][0]
byOffset = {round((r[0] - t0f) * 1e3): r for r in freenect}
common = [(r, byOffset[round((r[0] - t0d) * 1e3)]) for r in directory
          if round((r[0] - t0d) * 1e3) in byOffset]
if len(common) < 0.95 * len(directory):
    sys.exit("FAIL: only %d common samples of %d" % (len(common), len(directory)))
failed = False
for j in range(1, len(header)):
    d = [a[j] - b[j] for a, b in common if not (math.isnan(a[j]) or math.isnan(b[j]))]
    if len(d) < 0.9 * len(common):
        print("FAIL %s: NaN in %d of %d samples" % (header[j], len(common) - len(d), len(common)))
        failed = True
        continue
    rms = math.sqrt(sum(x * x for x in d) / len(d))
    worst = max(abs(x) for x in d)
    ok = rms <= 1.0 and worst <= 3.0
    failed = failed or not ok
    print("%s %s: RMS %.3f deg, max %.3f deg over %d samples"
          % ("ok  " if ok else "FAIL", header[j], rms, worst, len(d)))
sys.exit(1 if failed else 0)
PY

# No dump: one line, exit 1, not fakenect's exit from inside the library.
if LD_LIBRARY_PATH="$fakenect_dir" env -u FAKENECT_PATH "$armcap" cameras --seconds 1 >"$work/nodump.txt" 2>&1; then
  cat "$work/nodump.txt"
  fail "a fakenect without a dump passed the check"
fi
cat "$work/nodump.txt"
expect_line "$work/nodump.txt" "open failed: fakenect (libfreenect's replay) has no dump to play: FAKENECT_PATH must name a folder with INDEX.txt, got (FAKENECT_PATH not set)"
echo "ok   fakenect cli"
