# Prometheus operator: scrape every pod behind the r3pm Service on its metrics
# port (the headless Service has no metrics port, so no pod is scraped twice).
apiVersion: monitoring.coreos.com/v1
kind: ServiceMonitor
metadata:
  name: r3pm
  labels:
    app.kubernetes.io/name: r3pm
spec:
  selector:
    matchLabels:
      app.kubernetes.io/name: r3pm
      app.kubernetes.io/component: server
  endpoints:
    - port: metrics
      path: /metrics
      interval: 15s
      scrapeTimeout: 10s
      relabelings:
        - sourceLabels: [__meta_kubernetes_pod_name]
          targetLabel: pod
