#!/usr/bin/env bash
# deploy/prometheus: promtool accepts the clinic's Prometheus configuration (with its kiosk's
# token and certificate files in place) and the alert rules, and the rules' unit tests
# (tests/deploy/armcap-alerts.test.yml) pass: each alert fires when it should, not before.
# Then a real Prometheus scrapes a real armcapd (simulated camera, HTTPS with a self-signed
# certificate, its own token) with the shipped kiosk scrape config, only its address changed
# to loopback: armcap_up is 1 under job="armcap-kiosk", kiosk="ann".
# Usage: check_monitoring.sh DEPLOY_PROMETHEUS_DIR TEST_FILE ARMCAPD
set -euo pipefail
src=$1
test_file=$2
armcapd=$3
for tool in promtool prometheus openssl curl; do
  command -v $tool > /dev/null || { echo "$tool not installed (deploy/bootstrap.sh installs it)" >&2; exit 1; }
done
work=$(mktemp -d /tmp/armcap-monitoring.XXXXXX)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2> /dev/null && wait "$pid" 2> /dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  for log in "$work"/*.log; do echo "--- $log" >&2; tail -n 20 "$log" >&2; done
  exit 1
}

cp "$src/armcap-alerts.yml" "$test_file" "$work/"
# The files a clinic puts under /etc/prometheus/armcap: a token and a self-signed certificate.
mkdir -p "$work/armcap"
echo "token-of-ann" > "$work/armcap/ann.token"
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 1 \
  -subj "/CN=armcap kiosk ann" -addext "subjectAltName=IP:10.77.0.2,IP:127.0.0.1" \
  -keyout "$work/armcap/ann.key" -out "$work/armcap/ann.pem" 2> /dev/null
sed "s|/etc/prometheus/armcap/|$work/armcap/|g" "$src/prometheus.yml" > "$work/prometheus.yml"

(cd "$work" && promtool check config prometheus.yml) ||
  { echo "promtool refuses deploy/prometheus/prometheus.yml" >&2; exit 1; }
(cd "$work" && promtool test rules "$(basename "$test_file")") ||
  { echo "the alert rules' unit tests fail" >&2; exit 1; }

# The live scrape: armcapd serving HTTPS on loopback with the certificate above.
cat > "$work/armcapd.toml" <<CONF
[camera]
backend = "sim"
[gpio]
backend = "none"
[storage]
state_dir = "$work/state"
[api]
listen = "127.0.0.1:0"
tls_cert = "$work/armcap/ann.pem"
tls_key = "$work/armcap/ann.key"
CONF
"$armcapd" --config "$work/armcapd.toml" > "$work/armcapd.log" 2>&1 &
pids+=($!)
for _ in $(seq 300); do [ -s "$work/state/api.port" ] && break; sleep 0.1; done
[ -s "$work/state/api.port" ] || fail "armcapd wrote no api.port"
kiosk_port=$(cat "$work/state/api.port")
cp "$work/state/api.token" "$work/armcap/ann.token"
# The shipped file, scraped every second, the kiosk at loopback, and a free port for the
# server itself (the port armcapd was given is taken; the kernel picks the next one).
sed -e "s|10.77.0.2:8080|127.0.0.1:$kiosk_port|" -e "s|scrape_interval: 60s|scrape_interval: 1s|" \
  "$work/prometheus.yml" > "$work/live.yml"
prom_port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
prometheus --config.file="$work/live.yml" --storage.tsdb.path="$work/tsdb" \
  --web.listen-address="127.0.0.1:$prom_port" > "$work/prometheus.log" 2>&1 &
pids+=($!)
query() {
  curl -sf "http://127.0.0.1:$prom_port/api/v1/query" --data-urlencode "query=$1" 2> /dev/null || true
}
answer=""
for _ in $(seq 60); do
  answer=$(query 'armcap_up{job="armcap-kiosk",kiosk="ann"}')
  echo "$answer" | grep -q '"value":\[[0-9.]*,"1"\]' && break
  sleep 0.5
done
echo "$answer" | grep -q '"value":\[[0-9.]*,"1"\]' ||
  fail "Prometheus did not scrape armcap_up=1 from the kiosk: $answer $(query 'up')"
# Scraped through the token and the pinned certificate: the target is healthy.
query 'up{job="armcap-kiosk"}' | grep -q '"value":\[[0-9.]*,"1"\]' || fail "the kiosk target is not up"
echo "prometheus.yml and $(grep -c -- '- alert:' "$src/armcap-alerts.yml") alert rules: accepted and tested;" \
  "a real Prometheus scraped armcapd over HTTPS with its token (armcap_up = 1)"
