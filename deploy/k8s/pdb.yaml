# Voluntary disruptions (node drains, upgrades) take one replica at a time.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: r3pm
  labels:
    app.kubernetes.io/name: r3pm
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: r3pm
      app.kubernetes.io/component: server
