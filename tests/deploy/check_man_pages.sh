#!/usr/bin/env bash
# The man pages render without warnings and keep up with the programs: every command of
# `armcap --help` and every long option of each command's --help is in armcap.1, every
# option of `armcapd --help` in armcapd.8 and of `armcap-hub --help` in armcap-hub.8 (an
# option added to the code but not to its page fails here).
# Usage: check_man_pages.sh MAN_DIR ARMCAP ARMCAPD [ARMCAP_HUB]  (no hub built: its page is
# only rendered)
set -euo pipefail
man_dir=$1
armcap=$2
armcapd=$3
hub=${4:-}
fail=0

for page in "$man_dir/armcap.1" "$man_dir/armcapd.8" "$man_dir/armcap-hub.8"; do
  # groff itself (groff-base, which deploy/bootstrap.sh installs), not man: minimal Debian
  # images have no man-db.
  warnings=$(groff -man -Tutf8 -ww -z "$page" 2>&1 || true)
  if [ -n "$warnings" ]; then
    echo "$(basename "$page"): groff warnings:" >&2
    echo "$warnings" >&2
    fail=1
  fi
done

# Long options of a --help text (CLI11 layout: "  --name TYPE  text" or "  -h,--help").
options_of() { grep -oE '^ +(-[a-z],)?--[a-z][a-z0-9-]*' | sed -E 's/^ +(-[a-z],)?//' | sort -u; }
# A page writes "--name" as "\-\-name".
in_page() { grep -qF -- "$(sed 's/-/\\-/g' <<<"$1")" "$2"; }

commands=$("$armcap" --help | sed -n '/^commands:/,/^$/p' | awk 'NF > 1 {print $1}' | grep -v '^commands:')
[ -n "$commands" ] || { echo "no commands in armcap --help" >&2; exit 1; }
for command in $commands; do
  grep -qE "^\.BI? \"?$command( |\"|$)" "$man_dir/armcap.1" ||
    { echo "armcap.1 has no entry for the command '$command'" >&2; fail=1; }
  for option in $("$armcap" "$command" --help | options_of); do
    [ "$option" = --help ] && continue
    in_page "$option" "$man_dir/armcap.1" ||
      { echo "armcap.1 lacks 'armcap $command $option'" >&2; fail=1; }
  done
done
for option in $("$armcapd" --help | options_of); do
  in_page "$option" "$man_dir/armcapd.8" || { echo "armcapd.8 lacks '$option'" >&2; fail=1; }
done
if [ -n "$hub" ]; then
  for option in $("$hub" --help | options_of); do
    in_page "$option" "$man_dir/armcap-hub.8" || { echo "armcap-hub.8 lacks '$option'" >&2; fail=1; }
  done
fi

[ "$fail" -eq 0 ] &&
  echo "man pages: armcap.1 ($(wc -w <<<"$commands") commands), armcapd.8 and armcap-hub.8 match --help"
exit "$fail"
