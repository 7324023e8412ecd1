# deploy: systemd units, udev rules, packaging
