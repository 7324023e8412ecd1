# Alert rules for a clinic's armcap kiosks and hub (Prometheus rule file; install as
# /etc/prometheus/armcap-alerts.yml beside prometheus.yml). tests/deploy/armcap-alerts.test.yml
# checks with `promtool test rules` that each fires when it should and not before.
groups:
  - name: armcap-hub
    rules:
      - alert: ArmcapHubDatabaseDown
        expr: armcap_hub_database_up == 0
        for: 10m
        labels: {severity: critical}
        annotations:
          summary: "armcap-hub cannot reach its PostgreSQL database"
      - alert: ArmcapKioskSilent
        # No good pull for a day: the kiosk is offline, or its token or certificate changed.
        expr: armcap_hub_last_good_pull_age_seconds > 86400
        labels: {severity: warning}
        annotations:
          summary: "no good pull of kiosk {{ $labels.kiosk }} for more than a day"
      - alert: ArmcapKioskFailing
        expr: armcap_hub_kiosk_failures >= 5
        for: 1h
        labels: {severity: warning}
        annotations:
          summary: "{{ $value }} failed pulls in a row of kiosk {{ $labels.kiosk }}"

  - name: armcap-kiosk
    rules:
      - alert: ArmcapKioskUnreachable
        # The tunnel or the box is down (the hub's ArmcapKioskSilent follows a day later).
        expr: up{job="armcap-kiosk"} == 0
        for: 30m
        labels: {severity: warning}
        annotations:
          summary: "kiosk {{ $labels.kiosk }}'s API has not answered for 30 minutes"
      - alert: ArmcapKioskFault
        # A fault state: camera missing or lost, disk full, database refused (the kiosk's
        # /api/v1/status says which).
        expr: armcap_state{state="fault"} == 1
        for: 15m
        labels: {severity: critical}
        annotations:
          summary: "kiosk {{ $labels.kiosk }} is in fault: sessions cannot be recorded"
      - alert: ArmcapKioskStorageFailing
        expr: armcap_storage_ok == 0
        for: 5m
        labels: {severity: critical}
        annotations:
          summary: "kiosk {{ $labels.kiosk }}'s database does not accept writes"
      - alert: ArmcapKioskDroppingSamples
        # Samples lost because the database writer fell behind: a disk or load problem.
        expr: increase(armcap_samples_dropped_total[1h]) > 0
        labels: {severity: warning}
        annotations:
          summary: "kiosk {{ $labels.kiosk }} dropped samples in the last hour"
      - alert: ArmcapKioskJobsPiling
        # Sessions wait for the nightly IK longer than a night: the window is too short.
        expr: armcap_job_queue_length > 10
        for: 1d
        labels: {severity: warning}
        annotations:
          summary: "{{ $value }} sessions of kiosk {{ $labels.kiosk }} wait for processing"
