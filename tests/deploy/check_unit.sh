#!/usr/bin/env bash
# Checks a unit of deploy/systemd (armcapd.service, armcap-hub.service): `systemd-analyze
# verify` (with ExecStart pointing at the built daemon, since verify checks that the binary
# exists), that it bounds memory and tasks, and the exposure score of
# `systemd-analyze security --offline=true` at or below 2.0 ("OK").
# Usage: check_unit.sh UNIT_TEMPLATE DAEMON_BINARY   (the template's @..._PATH@ is the binary)
set -euo pipefail
template=$1
binary=$2
unit=$(basename "$template" .in)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

sed -E "s|@[A-Z_]+_PATH@|$binary|" "$template" > "$work/$unit"
# verify also wants the units named in After=/Wants= to exist; on a build machine they may
# not, so only the unit's own errors count (lines naming the unit).
out=$(systemd-analyze verify "$work/$unit" 2>&1 || true)
if echo "$out" | grep -F "$unit" | grep -vE "Unit .* not found|Failed to create .*\.target|Failed to start transaction" ; then
  echo "systemd-analyze verify found problems in $unit:" >&2
  echo "$out" >&2
  exit 1
fi
echo "verify: ok"

# Bounded resources (the API's own bounds aside, a leak must not take the box's memory).
for key in MemoryHigh MemoryMax MemorySwapMax TasksMax; do
  if ! grep -q "^$key=" "$work/$unit"; then
    echo "$unit sets no $key=" >&2
    exit 1
  fi
done
echo "resource limits: ok"

# --threshold takes ten times the score: 20 = exposure 2.0.
systemd-analyze security --offline=true --threshold=20 "$work/$unit" > "$work/security.txt" 2>&1 || {
  cat "$work/security.txt" >&2
  echo "exposure above 2.0" >&2
  exit 1
}
grep "Overall exposure level" "$work/security.txt"
