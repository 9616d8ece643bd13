# The stack's Prometheus, with a fixed uid that the dashboard refers to.
apiVersion: 1
datasources:
  - name: Prometheus
    uid: r3pm-prometheus
    type: prometheus
    access: proxy
    url: http://prometheus:9090
    isDefault: true
    editable: false
    jsonData:
      timeInterval: 5s
