#!/usr/bin/env bash
# Builds the Debian packages from a finished build tree (the kiosk's armcap and, when the hub
# is built, armcap-hub) and checks their contents and metadata (dpkg-deb -c / -I) and, where
# lintian is installed, that it reports no errors or warnings beyond the ones explained in
# tests/deploy/lintian-explained.txt.
# Usage: check_package.sh BUILD_DIR VERSION [hub|nohub]
set -euo pipefail
build=$1
version=$2
with_hub=${3:-hub}
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

(cd "$build" && cpack -G DEB -B "$work" > "$work/cpack.log" 2>&1) || { cat "$work/cpack.log" >&2; exit 1; }
deb=$(ls "$work"/armcap_"$version"_*.deb 2>/dev/null | head -n 1)
[ -n "$deb" ] || { echo "no armcap_${version}_<arch>.deb in $work:" >&2; ls "$work" >&2; exit 1; }
echo "package: $(basename "$deb") ($(du -k "$deb" | cut -f1) KiB)"

fail=0
contents=$(dpkg-deb -c "$deb")
for path in ./usr/bin/armcap ./usr/sbin/armcapd ./lib/systemd/system/armcapd.service \
            ./lib/udev/rules.d/60-armcap-camera.rules ./lib/udev/rules.d/61-armcap-gpio.rules \
            ./usr/lib/sysusers.d/armcap.conf ./etc/armcap/armcapd.toml \
            ./usr/share/doc/armcap/README.md ./usr/share/man/man1/armcap.1.gz \
            ./usr/share/man/man8/armcapd.8.gz; do
  echo "$contents" | grep -q " $path\$" || { echo "missing from the package: $path" >&2; fail=1; }
done

info=$(dpkg-deb -I "$deb")
echo "$info" | grep -q "^ Package: armcap$" || { echo "wrong Package field" >&2; fail=1; }
echo "$info" | grep -q "^ Version: $version$" || { echo "Version is not $version" >&2; fail=1; }
# Depends derived from the shared libraries (dpkg-shlibdeps), plus systemd and udev.
for dep in libopencv-core libnlopt libsqlite3 systemd udev; do
  echo "$info" | grep "^ Depends:" | grep -q "$dep" || { echo "Depends lacks $dep" >&2; fail=1; }
done
# The Description as `apt show` prints it: the summary, then the extended lines exactly, each
# indented by one space (no CMake list separator leaking in).
dpkg-deb --field "$deb" Description > "$work/description"
cat > "$work/description.expected" <<'TEXT'
Affordable arm motion capture with one RGB-D camera
 armcap tracks three printed markers on a patient's arm with one RGB-D
 camera and computes shoulder and elbow joint angles with a constrained
 inverse kinematics (Bonnet et al.). It runs as the armcapd daemon with a
 start/stop button, status LEDs and a local REST API.
TEXT
diff -u "$work/description.expected" "$work/description" >&2 ||
  { echo "the control file's Description is not the text above" >&2; fail=1; }
for script in postinst prerm postrm conffiles; do
  echo "$info" | grep -qE "^ +[0-9]+ bytes, +[0-9]+ lines +\*? *$script" || { echo "no $script in control" >&2; fail=1; }
done
dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles > "$work/conffiles"
grep -qx "/etc/armcap/armcapd.toml" "$work/conffiles" || { echo "armcapd.toml is not a conffile" >&2; fail=1; }
# The installed unit must start the installed daemon.
dpkg-deb --fsys-tarfile "$deb" | tar -xO ./lib/systemd/system/armcapd.service > "$work/unit"
grep -qx "ExecStart=/usr/sbin/armcapd --config /etc/armcap/armcapd.toml" "$work/unit" ||
  { echo "armcapd.service does not start /usr/sbin/armcapd" >&2; fail=1; }

# The hub's package: its own program, unit, user, configuration and page, none of the
# kiosk's files, and the kiosk's package none of the hub's (a kiosk must not pull in libpq).
debs=("$deb")
if [ "$with_hub" = hub ]; then
  hub=$(ls "$work"/armcap-hub_"$version"_*.deb 2>/dev/null | head -n 1)
  [ -n "$hub" ] || { echo "no armcap-hub_${version}_<arch>.deb in $work" >&2; exit 1; }
  echo "package: $(basename "$hub") ($(du -k "$hub" | cut -f1) KiB)"
  debs+=("$hub")
  hub_contents=$(dpkg-deb -c "$hub")
  for path in ./usr/sbin/armcap-hub ./lib/systemd/system/armcap-hub.service \
              ./usr/lib/sysusers.d/armcap-hub.conf ./etc/armcap/armcap-hub.toml \
              ./usr/share/doc/armcap-hub/hub.md ./usr/share/doc/armcap-hub/copyright \
              ./usr/share/doc/armcap-hub/changelog.gz ./usr/share/man/man8/armcap-hub.8.gz \
              ./usr/share/armcap-hub/armcap-wg ./usr/share/doc/armcap-hub/examples/prometheus.yml \
              ./usr/share/doc/armcap-hub/examples/armcap-alerts.yml; do
    echo "$hub_contents" | grep -q " $path\$" || { echo "missing from armcap-hub: $path" >&2; fail=1; }
  done
  for path in ./usr/sbin/armcapd ./usr/bin/armcap ./etc/armcap/armcapd.toml; do
    echo "$hub_contents" | grep -q " $path\$" && { echo "armcap-hub carries the kiosk's $path" >&2; fail=1; }
  done
  echo "$contents" | grep -q "armcap-hub" && { echo "the kiosk's package carries hub files" >&2; fail=1; }
  hub_info=$(dpkg-deb -I "$hub")
  echo "$hub_info" | grep -q "^ Package: armcap-hub$" || { echo "armcap-hub: wrong Package field" >&2; fail=1; }
  echo "$hub_info" | grep "^ Depends:" | grep -q "libpq5" || { echo "armcap-hub: Depends lacks libpq5" >&2; fail=1; }
  echo "$info" | grep "^ Depends:" | grep -q "libpq" && { echo "the kiosk's package depends on libpq" >&2; fail=1; }
  dpkg-deb --field "$hub" Description > "$work/hub-description"
  cat > "$work/hub-description.expected" <<'TEXT'
Clinic hub for armcap arm motion-capture kiosks
 armcap-hub runs on the clinic's server and pulls the sessions, angles and
 outcome measures of every armcap kiosk it is configured with into one
 PostgreSQL database, resuming from a cursor per kiosk, with Prometheus
 metrics of each kiosk's pulls.
TEXT
  diff -u "$work/hub-description.expected" "$work/hub-description" >&2 ||
    { echo "armcap-hub's Description is not the text above" >&2; fail=1; }
  for script in postinst prerm postrm conffiles; do
    echo "$hub_info" | grep -qE "^ +[0-9]+ bytes, +[0-9]+ lines +\*? *$script" ||
      { echo "armcap-hub: no $script in control" >&2; fail=1; }
  done
  dpkg-deb --ctrl-tarfile "$hub" | tar -xO ./conffiles > "$work/hub-conffiles"
  grep -qx "/etc/armcap/armcap-hub.toml" "$work/hub-conffiles" ||
    { echo "armcap-hub.toml is not a conffile" >&2; fail=1; }
  dpkg-deb --fsys-tarfile "$hub" | tar -xO ./lib/systemd/system/armcap-hub.service > "$work/hub-unit"
  grep -qx "ExecStart=/usr/sbin/armcap-hub --config /etc/armcap/armcap-hub.toml" "$work/hub-unit" ||
    { echo "armcap-hub.service does not start /usr/sbin/armcap-hub" >&2; fail=1; }
fi

if command -v lintian > /dev/null; then
  lintian --tag-display-limit 0 "${debs[@]}" > "$work/lintian.txt" 2>&1 || true
  # Every E:/W: tag must be explained (tag name at the start of a line of the explanations).
  unexplained=$(grep -E "^[EW]: " "$work/lintian.txt" | awk '{print $3}' | sort -u |
                grep -vxFf <(grep -oE "^[a-z0-9-]+" "$here/lintian-explained.txt") || true)
  if [ -n "$unexplained" ]; then
    echo "lintian findings not fixed or explained:" >&2
    grep -E "^[EW]: " "$work/lintian.txt" >&2
    fail=1
  else
    echo "lintian: $(grep -cE '^[EW]: ' "$work/lintian.txt") explained findings, none new"
  fi
else
  echo "lintian not installed: skipped that check"
fi
exit $fail
