# Server flags as environment (every flag has an R3PM_* variable: server/README.md).
# Secrets (R3PM_AUTH_TOKEN, TLS keys) belong in a Secret, never here.
apiVersion: v1
kind: ConfigMap
metadata:
  name: r3pm-config
  labels:
    app.kubernetes.io/name: r3pm
data:
  R3PM_ADDRESS: "0.0.0.0:50051"
  # Every interface inside the pod, so Prometheus can scrape it; limit who may
  # reach it with a NetworkPolicy (deploy/SECURITY.md).
  R3PM_METRICS_ADDRESS: "0.0.0.0:9464"
  # Match the CPU limit: one pipeline thread per core the pod may use.
  R3PM_WORKERS: "2"
  R3PM_THREADS_PER_REQUEST: "1"
  R3PM_MAX_INFLIGHT: "8"
  # Shorter than terminationGracePeriodSeconds minus the preStop pause.
  R3PM_SHUTDOWN_GRACE: "20"
  R3PM_CAD_UNIT: "mm"
  R3PM_LOG_FORMAT: "json"
  R3PM_LOG_LEVEL: "info"
