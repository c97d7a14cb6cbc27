apiVersion: 1
providers:
  - name: citf
    folder: citf
    type: file
    disableDeletion: true
    allowUiUpdates: false
    options:
      path: /var/lib/grafana/dashboards
