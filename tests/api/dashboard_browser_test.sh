#!/usr/bin/env bash
# The dashboard in a real headless browser against the real armcapd on loopback: the list
# shows the sessions, a processed session's plot has four traces, a download works.
#   dashboard_browser_test.sh ARMCAPD ARTEFACT_DIR
# Exit 77 (CTest SKIP_RETURN_CODE) when chromium or curl is missing. Leaves dom.html and
# dashboard.png in ARTEFACT_DIR.
set -euo pipefail

armcapd=$1
artefacts=$2
browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "SKIP: chromium is missing (deploy/bootstrap.sh installs it)"
  exit 77
fi
command -v curl >/dev/null || { echo "SKIP: curl is missing"; exit 77; }

mkdir -p "$artefacts"
work=$(mktemp -d /tmp/armcap-browser.XXXXXX)
pid=""
cleanup() {
  [ -n "$pid" ] && kill "$pid" 2>/dev/null && wait "$pid" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  echo "--- armcapd log"; tail -n 30 "$work/armcapd.log" || true
  exit 1
}

cat >"$work/armcapd.toml" <<EOF
[camera]
backend = "sim"
seed = 5
[gpio]
backend = "sim"
control = "$work/button.fifo"
[storage]
state_dir = "$work/state"
[api]
listen = "127.0.0.1:0"
[jobs]
schedule = "immediate"
EOF
"$armcapd" --config "$work/armcapd.toml" >"$work/armcapd.log" 2>&1 &
pid=$!
for _ in $(seq 300); do [ -s "$work/state/api.port" ] && break; sleep 0.1; done
[ -s "$work/state/api.port" ] || fail "armcapd wrote no api.port"
port=$(cat "$work/state/api.port")
token=$(cat "$work/state/api.token")
url="http://127.0.0.1:$port"
api() { curl -sf -H "Authorization: Bearer $token" "$@"; }

# The API answers before the camera's first frame: wait for an idle box with its camera up
# (as a client must) before starting a session.
idle() {
  local status
  status=$(api "$url/api/v1/status") || return 1
  grep -q '"state":"idle"' <<<"$status" && grep -q '"camera":{[^}]*"ok":true' <<<"$status"
}
for _ in $(seq 300); do idle && break; sleep 0.1; done
idle || fail "armcapd did not become idle with its camera up"

# One session recorded through the API and processed (jobs "immediate") for the plot.
api -X POST -d '' "$url/api/v1/sessions/start" >/dev/null || fail "start refused"
sleep 6
id=$(api -X POST -d '' "$url/api/v1/sessions/stop" | sed -n 's/.*"session_id":\([0-9]*\).*/\1/p')
[ -n "$id" ] || fail "stop gave no session id"
for _ in $(seq 240); do
  api "$url/api/v1/sessions/$id" | grep -q '"state":"done"' && break
  sleep 0.5
done
api "$url/api/v1/sessions/$id" | grep -q '"state":"done"' || fail "session $id was not processed"

profile=$(mktemp -d "$work/profile.XXXXXX")
flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
       --disable-background-networking --disable-component-update --disable-sync
       --user-data-dir="$profile" --virtual-time-budget=8000)
page="$url/#token=$token&session=$id&download=angles.csv"
timeout 120 "$browser" "${flags[@]}" --dump-dom "$page" >"$artefacts/dom.html" 2>"$work/chromium.log" ||
  { tail -n 20 "$work/chromium.log"; fail "chromium --dump-dom failed"; }

dom="$artefacts/dom.html"
traces=$(grep -o '<path class="trace j[0-3]"' "$dom" | sort -u | wc -l)
[ "$traces" -eq 4 ] || fail "expected 4 angle traces, found $traces"
grep -q '<path class="hand-path"' "$dom" || fail "no hand path"
rows=$(grep -o '<tr data-id="[0-9]*" class="session' "$dom" | wc -l)
[ "$rows" -eq 1 ] || fail "expected 1 session row, found $rows"
grep -q "Session $id — done" "$dom" || fail "session $id not shown as done"
joints=$(grep -o '<tr class="joint">' "$dom" | wc -l)
[ "$joints" -eq 4 ] || fail "expected 4 joint rows, found $joints"
# The download: fetched with the token into a blob link holding the CSV.
grep -q 'id="download-angles.csv"[^>]*data-first-line="time_s,shoulder_flexion_deg,shoulder_abduction_deg,shoulder_rotation_deg,elbow_flexion_deg"' "$dom" ||
  fail "angles.csv was not downloaded"
grep -q 'href="blob:' "$dom" || fail "no blob link for the download"
# Not a single path with NaN in it (null samples must break the line, not poison it).
! grep -q 'd="[^"]*NaN' "$dom" || fail "a plotted path contains NaN"

timeout 120 "$browser" "${flags[@]}" --window-size=1280,900 --screenshot="$artefacts/dashboard.png" \
  "$page" >/dev/null 2>>"$work/chromium.log" || fail "chromium --screenshot failed"
[ -s "$artefacts/dashboard.png" ] || fail "no screenshot"

echo "PASS: 4 traces, hand path, 1 session row, angles.csv downloaded"
echo "screenshot: $artefacts/dashboard.png"
echo "dom: $artefacts/dom.html"
