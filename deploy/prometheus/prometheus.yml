# A clinic's Prometheus for armcap (install as /etc/prometheus/prometheus.yml, with
# armcap-alerts.yml beside it): the hub's /metrics on the clinic's server, and each kiosk's
# own /metrics over the WireGuard tunnel (deploy/wireguard/armcap-wg).
# `promtool check config` accepts it (tests/deploy/check_monitoring.sh).
global:
  scrape_interval: 60s
  evaluation_interval: 60s

rule_files:
  - armcap-alerts.yml

scrape_configs:
  - job_name: armcap-hub
    static_configs:
      - targets: ["127.0.0.1:9810"]          # [hub] metrics_listen

  # One scrape config per kiosk, because each kiosk has its own API token (the kiosk's
  # STATE_DIR/api.token, copied here readable by the prometheus user) and its own
  # self-signed certificate (its cert.pem: the certificate is its own CA; it must name the
  # tunnel address, subjectAltName=IP:10.77.0.N). Every kiosk's targets carry
  # job="armcap-kiosk" and kiosk=NAME, the hub's name for it, which the alerts use.
  - job_name: armcap-kiosk-ann
    scheme: https
    authorization:
      type: Bearer
      credentials_file: /etc/prometheus/armcap/ann.token
    tls_config:
      ca_file: /etc/prometheus/armcap/ann.pem
    static_configs:
      - targets: ["10.77.0.2:8080"]           # the kiosk's tunnel address, [api] listen
        labels: {job: armcap-kiosk, kiosk: ann}
