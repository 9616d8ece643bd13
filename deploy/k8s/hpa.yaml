# Scale on CPU: registrations are CPU-bound (one worker per core), so CPU tracks
# load well; the in-flight gauge would need a custom-metrics adapter.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: r3pm
  labels:
    app.kubernetes.io/name: r3pm
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: r3pm
  minReplicas: 3
  maxReplicas: 12
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          # Of the 1-core request: leaves headroom for bursts before queueing.
          averageUtilization: 70
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 30
      policies:
        - type: Percent
          value: 100
          periodSeconds: 60
    # Slow to shrink: a pod takes seconds to load and scale-down drains in-flight work.
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 1
          periodSeconds: 60
