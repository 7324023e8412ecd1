#!/usr/bin/env bash
# deploy/wireguard/armcap-wg: a hub and two kiosks generated, each file accepted by wg-quick,
# the keys paired across the ends (the kiosk's peer is the hub's public key and the reverse),
# the kiosk dialling out with a keepalive and reaching only the hub, private keys mode 0600,
# and bad input refused (exit 2) without overwriting a key. A live tunnel needs root and the
# kernel module, which build machines do not give: the configuration is what is checked.
# Usage: check_wireguard.sh ARMCAP_WG
set -euo pipefail
tool=$1
command -v wg > /dev/null || { echo "wireguard-tools (wg) not installed" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail=0
check() { eval "$1" || { echo "not so: $2" >&2; fail=1; }; }
field() { awk -v s="$1" -v k="$2" '/^\[/{sec=$0} sec==s && $1==k {print $3}' "$3"; }

"$tool" hub --address 10.77.0.1/24 --port 51820 --out "$work/clinic" > /dev/null
hub_pub=$(cat "$work/clinic/hub.pub")
for kiosk in ann:10.77.0.2 ben:10.77.0.3; do
  "$tool" kiosk --name "${kiosk%%:*}" --address "${kiosk#*:}" --hub-endpoint hub.clinic.example:51820 \
    --hub-public-key "$hub_pub" --out "$work/clinic" > /dev/null
  cat "$work/clinic/${kiosk%%:*}/hub-peer.conf" >> "$work/clinic/armcap0.conf"
done

# wg-quick parses every file (it wants INTERFACE.conf: armcap0.conf).
for conf in "$work/clinic/armcap0.conf" "$work/clinic/ann/armcap0.conf" "$work/clinic/ben/armcap0.conf"; do
  wg-quick strip "$conf" > "$work/stripped" 2> "$work/strip.err" ||
    { echo "wg-quick rejects $conf:" >&2; cat "$work/strip.err" >&2; fail=1; }
  check '[ "$(stat -c %a "$conf")" = 600 ]' "$conf is mode 0600"
done

hub_private=$(field "[Interface]" PrivateKey "$work/clinic/armcap0.conf")
check '[ "$(echo "$hub_private" | wg pubkey)" = "$hub_pub" ]' "hub.pub is the hub's private key's"
for name in ann ben; do
  k="$work/clinic/$name/armcap0.conf"
  kiosk_pub=$(field "[Interface]" PrivateKey "$k" | wg pubkey)
  check '[ "$(field "[Peer]" PublicKey "$k")" = "$hub_pub" ]' "$name's peer is the hub"
  check 'grep -qx "PublicKey = $kiosk_pub" "$work/clinic/armcap0.conf"' "the hub knows $name's key"
  check '[ "$(field "[Peer]" PersistentKeepalive "$k")" = 25 ]' "$name keeps its NAT mapping open"
  check '[ "$(field "[Peer]" Endpoint "$k")" = hub.clinic.example:51820 ]' "$name dials the clinic"
  check '[ "$(field "[Peer]" AllowedIPs "$k")" = 10.77.0.1/32 ]' "$name reaches only the hub"
done
check '[ "$(grep -c "^AllowedIPs = 10.77.0.[23]/32$" "$work/clinic/armcap0.conf")" = 2 ]' \
  "the hub routes one address to each kiosk"
check '! grep -q "^Endpoint" "$work/clinic/armcap0.conf"' "the hub dials nobody (kiosks are behind NAT)"

# Bad input: exit 2 and one line; an existing key is never overwritten.
before=$(md5sum < "$work/clinic/ann/armcap0.conf")
refuse() {
  local why=$1
  shift
  if "$tool" "$@" > /dev/null 2> "$work/err"; then
    echo "accepted: $why" >&2; fail=1
  else
    rc=$?
    [ "$rc" = 2 ] && [ "$(wc -l < "$work/err")" = 1 ] ||
      { echo "$why: exit $rc, message: $(cat "$work/err")" >&2; fail=1; }
  fi
}
refuse "address 10.77.0.300" kiosk --name x --address 10.77.0.300 --hub-endpoint h:1 --hub-public-key "$hub_pub" --out "$work/clinic"
refuse "a key that is not one" kiosk --name x --address 10.77.0.9 --hub-endpoint h:1 --hub-public-key nokey --out "$work/clinic"
refuse "an endpoint without a port" kiosk --name x --address 10.77.0.9 --hub-endpoint h --hub-public-key "$hub_pub" --out "$work/clinic"
refuse "a kiosk name with a slash" kiosk --name a/b --address 10.77.0.9 --hub-endpoint h:1 --hub-public-key "$hub_pub" --out "$work/clinic"
refuse "the hub's own address" kiosk --name x --address 10.77.0.1 --hub-endpoint h:1 --hub-public-key "$hub_pub" --out "$work/clinic"
refuse "a hub without a prefix" hub --address 10.77.0.1 --out "$work/other"
refuse "kiosk ann again" kiosk --name ann --address 10.77.0.2 --hub-endpoint h:1 --hub-public-key "$hub_pub" --out "$work/clinic"
refuse "the hub again" hub --address 10.77.0.1/24 --out "$work/clinic"
check '[ "$(md5sum < "$work/clinic/ann/armcap0.conf")" = "$before" ]' "ann's key is unchanged"

[ "$fail" -eq 0 ] && echo "armcap-wg: hub and 2 kiosks paired, wg-quick accepts all 3, 8 bad inputs refused"
exit "$fail"
