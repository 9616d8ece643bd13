# Two Services over the same pods:
# - r3pm: ClusterIP, one virtual IP (kube-proxy balances per connection; gRPC
#   keeps one connection, so one client sticks to one pod). Also the metrics port
#   the ServiceMonitor scrapes.
# - r3pm-headless: DNS returns every ready pod's IP, for client-side balancing:
#   r3pm-client --server dns:///r3pm-headless.<namespace>.svc:50051 --lb round_robin
apiVersion: v1
kind: Service
metadata:
  name: r3pm
  labels:
    app.kubernetes.io/name: r3pm
    app.kubernetes.io/component: server
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: r3pm
    app.kubernetes.io/component: server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
    - name: metrics
      port: 9464
      targetPort: metrics
      protocol: TCP
      appProtocol: http
---
apiVersion: v1
kind: Service
metadata:
  name: r3pm-headless
  labels:
    app.kubernetes.io/name: r3pm
    app.kubernetes.io/component: server-headless
spec:
  clusterIP: None
  # Only ready pods: a draining or loading replica leaves the DNS answer.
  publishNotReadyAddresses: false
  selector:
    app.kubernetes.io/name: r3pm
    app.kubernetes.io/component: server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
