#!/bin/sh
# Fixture of the fakenect tests: writes the dumps they replay.
#   DUMPS/rec  a 3.5 s simulated recording (armcap simulate), the reference
#   DUMPS/sim  its fakenect dump; the camera pitches up 5 degrees more from 1.5 s on
#   DUMPS/still  the first frame of DUMPS/rec as a still scene, 2.5 Hz for 32 s; the camera
#              rolls 3 degrees about its optical axis from 4 s on (the accelerometer only:
#              a knock the pictures do not show)
#   DUMPS/pcl  a real Kinect v1 frame (tests/data/pcl-kinect-frames, five people) as 10
#              frames at 30 Hz
# Usage: make_dumps.sh ARMCAP FAKENECT_DUMP DUMPS FAKENECT_DIR TEST_DATA
# Exit 77 (skipped) when fakenect's library is not installed.
set -eu
armcap=$1
dump=$2
dumps=$3
fakenect_dir=$4
data=$5
if [ ! -e "$fakenect_dir/libfreenect.so.0.5" ]; then
  echo "SKIP: fakenect's libfreenect.so.0.5 is not in $fakenect_dir (Debian: libfreenect0.5)"
  exit 77
fi
rm -rf "$dumps"
mkdir -p "$dumps"
"$armcap" simulate --out "$dumps/rec" --duration 3.5 --quiet
"$dump" --recording "$dumps/rec" --out "$dumps/sim" --pitch-change 1.5 5
first_rgb=$(grep -v '^#' "$dumps/rec/rgb.txt" | head -1 | cut -d' ' -f2)
first_depth=$(grep -v '^#' "$dumps/rec/depth.txt" | head -1 | cut -d' ' -f2)
factor=$(sed -n 's/.*"depth_factor": *\([0-9.]*\).*/\1/p' "$dumps/rec/camera.json")
"$dump" --frame "$dumps/rec/$first_rgb" "$dumps/rec/$first_depth" "$factor" 80 --rate 2.5 \
  --roll-change 4 3 --out "$dumps/still"
pcl=$data/pcl-kinect-frames
"$dump" --frame "$pcl/five_people_rgb.png" "$pcl/five_people_depth_mm.png" 1000 10 --out "$dumps/pcl"
