# R3PM replicas. Stateless: each pod holds the model and CAD library in memory.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: r3pm
  labels:
    app.kubernetes.io/name: r3pm
    app.kubernetes.io/component: server
spec:
  # The HorizontalPodAutoscaler owns the count once applied; this is the start.
  replicas: 3
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: r3pm
      app.kubernetes.io/component: server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      # Never below the serving count during a rollout: a new pod is ready first.
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: r3pm
        app.kubernetes.io/component: server
    spec:
      automountServiceAccountToken: false
      # preStop pause (5 s) + drain (R3PM_SHUTDOWN_GRACE, 20 s) + margin.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: r3pm
              app.kubernetes.io/component: server
      containers:
        - name: r3pm-server
          image: localhost/r3pm:latest
          imagePullPolicy: IfNotPresent
          # Own parts and weights: mount a volume (PVC, image volume, ConfigMap for
          # small libraries) and point R3PM_CAD_DIR / R3PM_MODEL at it, e.g.
          #   volumeMounts: [{name: parts, mountPath: /srv/parts, readOnly: true}]
          #   env: [{name: R3PM_CAD_DIR, value: /srv/parts}]
          envFrom:
            - configMapRef:
                name: r3pm-config
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9464
              protocol: TCP
          # Measured (deploy/test-container.sh): about 80 MB resident after a
          # load on the bundled library; the limit leaves room for large scans
          # (up to R3PM_MAX_SCAN_POINTS) and big CAD libraries. 2 workers use up
          # to 2 cores.
          resources:
            requests:
              cpu: "1"
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 1Gi
          # Kubernetes' own gRPC probe on grpc.health.v1 (plaintext only: with
          # TLS on the port, use an exec probe running r3pm-client --tls-ca ...).
          # Loading the model and library takes a few seconds; until SERVING the
          # startup probe holds the other two back.
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            failureThreshold: 60
          # NOT_SERVING while draining takes the pod out of the Services at once.
          readinessProbe:
            grpc:
              port: 50051
              service: r3pm.v1.Registration
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 1
          # 3 x 10 s > R3PM_SHUTDOWN_GRACE: a draining pod exits before it is killed.
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          lifecycle:
            # Let endpoint removal reach clients and proxies before SIGTERM
            # starts refusing new calls.
            preStop:
              exec:
                command: ["sleep", "5"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
