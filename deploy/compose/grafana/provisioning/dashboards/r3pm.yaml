# Loads every dashboard JSON mounted at /var/lib/grafana/dashboards.
apiVersion: 1
providers:
  - name: r3pm
    folder: R3PM
    type: file
    disableDeletion: true
    allowUiUpdates: false
    options:
      path: /var/lib/grafana/dashboards
      foldersFromFilesStructure: false
