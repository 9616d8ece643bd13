# Prometheus for the compose stack: every R3PM replica by its service name
# (deploy/compose/compose.yaml); tests/deploy checks the two lists agree.
global:
  scrape_interval: 5s
  evaluation_interval: 15s

scrape_configs:
  - job_name: r3pm
    metrics_path: /metrics
    static_configs:
      - targets:
          - r3pm-1:9464
          - r3pm-2:9464
          - r3pm-3:9464
    relabel_configs:
      # instance = the replica's name, without the port
      - source_labels: [__address__]
        regex: "([^:]+):\\d+"
        target_label: instance
        replacement: "$1"

  - job_name: prometheus
    static_configs:
      - targets: ["localhost:9090"]
