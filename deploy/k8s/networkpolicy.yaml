# Who may reach the pods (deploy/SECURITY.md): gRPC from any pod of the cluster
# (narrow it to your clients' labels), metrics only from the monitoring
# namespace, where the Prometheus operator runs; nothing else.
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: r3pm
  labels:
    app.kubernetes.io/name: r3pm
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: r3pm
      app.kubernetes.io/component: server
  policyTypes: [Ingress]
  ingress:
    - ports:
        - port: 50051
          protocol: TCP
      from:
        - namespaceSelector: {}
    - ports:
        - port: 9464
          protocol: TCP
      from:
        - namespaceSelector:
            matchLabels:
              kubernetes.io/metadata.name: monitoring
