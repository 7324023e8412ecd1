# promtool test rules: each alert of deploy/prometheus/armcap-alerts.yml fires on the series
# that should raise it, only after its `for`, and not on a healthy kiosk or hub.
rule_files:
  - armcap-alerts.yml
evaluation_interval: 1m
tests:
  - interval: 1m
    input_series:
      - series: 'armcap_hub_database_up{job="armcap-hub"}'
        values: '1x5 0x20'
      - series: 'armcap_hub_last_good_pull_age_seconds{job="armcap-hub",kiosk="ann"}'
        values: '86000 86300 86600'
      - series: 'armcap_hub_last_good_pull_age_seconds{job="armcap-hub",kiosk="ben"}'
        values: '60 60 60'
      - series: 'armcap_hub_kiosk_failures{job="armcap-hub",kiosk="ann"}'
        values: '5x70'
      - series: 'armcap_hub_kiosk_failures{job="armcap-hub",kiosk="ben"}'
        values: '0x70'
    alert_rule_test:
      - {eval_time: 14m, alertname: ArmcapHubDatabaseDown}          # down 9 min: not yet
      - eval_time: 16m
        alertname: ArmcapHubDatabaseDown
        exp_alerts:
          - exp_labels: {severity: critical, job: armcap-hub}
            exp_annotations: {summary: "armcap-hub cannot reach its PostgreSQL database"}
      - {eval_time: 0m, alertname: ArmcapKioskSilent}
      - eval_time: 2m
        alertname: ArmcapKioskSilent
        exp_alerts:
          - exp_labels: {severity: warning, job: armcap-hub, kiosk: ann}
            exp_annotations: {summary: "no good pull of kiosk ann for more than a day"}
      - {eval_time: 59m, alertname: ArmcapKioskFailing}
      - eval_time: 61m
        alertname: ArmcapKioskFailing
        exp_alerts:
          - exp_labels: {severity: warning, job: armcap-hub, kiosk: ann}
            exp_annotations: {summary: "5 failed pulls in a row of kiosk ann"}

  - interval: 1m
    input_series:
      - series: 'up{job="armcap-kiosk",kiosk="ann"}'
        values: '0x40'
      - series: 'up{job="armcap-kiosk",kiosk="ben"}'
        values: '1x40'
      - series: 'armcap_state{job="armcap-kiosk",kiosk="ben",state="fault"}'
        values: '0x5 1x20'
      - series: 'armcap_state{job="armcap-kiosk",kiosk="ben",state="idle"}'
        values: '1x5 0x20'
      - series: 'armcap_storage_ok{job="armcap-kiosk",kiosk="ben"}'
        values: '1x5 0x10'
      - series: 'armcap_samples_dropped_total{job="armcap-kiosk",kiosk="ben"}'
        values: '0x30 3x30'
      - series: 'armcap_samples_dropped_total{job="armcap-kiosk",kiosk="cy"}'
        values: '7x60'
    alert_rule_test:
      - {eval_time: 29m, alertname: ArmcapKioskUnreachable}
      - eval_time: 31m
        alertname: ArmcapKioskUnreachable
        exp_alerts:
          - exp_labels: {severity: warning, job: armcap-kiosk, kiosk: ann}
            exp_annotations: {summary: "kiosk ann's API has not answered for 30 minutes"}
      - {eval_time: 19m, alertname: ArmcapKioskFault}
      - eval_time: 21m
        alertname: ArmcapKioskFault
        exp_alerts:
          - exp_labels: {severity: critical, job: armcap-kiosk, kiosk: ben, state: fault}
            exp_annotations: {summary: "kiosk ben is in fault: sessions cannot be recorded"}
      - {eval_time: 9m, alertname: ArmcapKioskStorageFailing}
      - eval_time: 11m
        alertname: ArmcapKioskStorageFailing
        exp_alerts:
          - exp_labels: {severity: critical, job: armcap-kiosk, kiosk: ben}
            exp_annotations: {summary: "kiosk ben's database does not accept writes"}
      - {eval_time: 30m, alertname: ArmcapKioskDroppingSamples}    # cy: a constant count
      - eval_time: 32m
        alertname: ArmcapKioskDroppingSamples
        exp_alerts:
          - exp_labels: {severity: warning, job: armcap-kiosk, kiosk: ben}
            exp_annotations: {summary: "kiosk ben dropped samples in the last hour"}

  - interval: 1m
    input_series:
      - series: 'armcap_job_queue_length{job="armcap-kiosk",kiosk="ann"}'
        values: '12x1600'
      - series: 'armcap_job_queue_length{job="armcap-kiosk",kiosk="ben"}'
        values: '3x1600'
    alert_rule_test:
      - {eval_time: 23h, alertname: ArmcapKioskJobsPiling}
      - eval_time: 25h
        alertname: ArmcapKioskJobsPiling
        exp_alerts:
          - exp_labels: {severity: warning, job: armcap-kiosk, kiosk: ann}
            exp_annotations: {summary: "12 sessions of kiosk ann wait for processing"}
