# R3PM with three replicas, nginx in front of them, Prometheus and Grafana
# (see deploy/README.md).
#   podman build --format docker -t localhost/r3pm:latest .     # or: docker compose build
#   GRAFANA_ADMIN_PASSWORD=... docker compose -f deploy/compose/compose.yaml up -d
#   docker compose -f deploy/compose/compose.yaml --profile load run --rm load
#   r3pm-client --server 127.0.0.1:50050 ...    # through nginx: every call balanced
# This file uses the runtime's normal per-project network (every replica on its
# own address, gRPC on 50051 inside); the build machines of the project run
# containers with host networking only and do not start this stack.
name: r3pm

# Shared by every replica. A replica is one service (r3pm-N) so that Prometheus
# scrapes each by name and a host port reaches each one on its own; the common
# network alias "r3pm" lets clients use dns:///r3pm:50051 with round_robin.
x-r3pm-server: &r3pm-server
  image: ${R3PM_IMAGE:-localhost/r3pm:latest}
  build:
    context: ../..
    dockerfile: Dockerfile
  environment:
    R3PM_ADDRESS: 0.0.0.0:50051
    R3PM_METRICS_ADDRESS: 0.0.0.0:9464
    R3PM_CAD_DIR: /srv/r3pm/cad
    R3PM_MODEL: /srv/r3pm/model.r3w
    R3PM_WORKERS: ${R3PM_WORKERS:-2}
    R3PM_SHUTDOWN_GRACE: "10"
    R3PM_LOG_FORMAT: json
    # Behind nginx every client's calls come from nginx's one address: the
    # per-address bound (64 by default) is applied by nginx instead.
    R3PM_MAX_UPLOADS_PER_PEER: "1024"
  # Parts and weights come from the host, read-only: replace them without a rebuild.
  volumes:
    - ${R3PM_PARTS_DIR:-../../models/cad}:/srv/r3pm/cad:ro
    - ${R3PM_MODEL_FILE:-../../models/r3pm-default.r3w}:/srv/r3pm/model.r3w:ro
  user: "10001:10001"
  read_only: true
  cap_drop: [ALL]
  security_opt: ["no-new-privileges:true"]
  mem_limit: 1g
  cpus: 2
  pids_limit: 256
  # The server drains for up to R3PM_SHUTDOWN_GRACE after SIGTERM; stop waits longer.
  stop_signal: SIGTERM
  stop_grace_period: 20s
  restart: unless-stopped
  healthcheck:
    test: ["CMD", "r3pm-client", "--timeout", "3", "--server", "127.0.0.1:50051", "health"]
    interval: 10s
    timeout: 5s
    start_period: 30s
    retries: 3
  networks:
    default:
      aliases: [r3pm]

services:
  r3pm-1:
    <<: *r3pm-server
    ports: ["${R3PM_BIND:-127.0.0.1}:50051:50051"]
  r3pm-2:
    <<: *r3pm-server
    ports: ["${R3PM_BIND:-127.0.0.1}:50052:50051"]
  r3pm-3:
    <<: *r3pm-server
    ports: ["${R3PM_BIND:-127.0.0.1}:50053:50051"]

  # One gRPC endpoint on 50050 that balances every call over the replicas
  # (L7), for clients that keep a single connection: deploy/nginx/r3pm-grpc.conf.
  # Its upstream lists r3pm-1..3; a replica added here goes there too
  # (ctest deploy.nginx checks that both agree).
  nginx:
    image: docker.io/library/nginx:1.27
    volumes:
      - ../nginx/r3pm-grpc.conf:/etc/nginx/nginx.conf:ro
    environment:
      NGINX_ENTRYPOINT_QUIET_LOGS: "1"
    ports: ["${R3PM_BIND:-127.0.0.1}:50050:50050"]
    # The image's nginx user; it needs no root to listen on 50050. Writable
    # only: the pid file (/run) and nginx's temporary directories.
    user: "101:101"
    read_only: true
    tmpfs: [/run, /var/cache/nginx]
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    mem_limit: 256m
    cpus: 1
    pids_limit: 64
    # SIGQUIT: nginx stops accepting and lets the calls in flight finish; an
    # open RegisterStream holds it up to the grace period.
    stop_signal: SIGQUIT
    stop_grace_period: 20s
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "curl", "-fsS", "--max-time", "2", "http://127.0.0.1:8081/healthz"]
      interval: 10s
      timeout: 5s
      retries: 3
    # nginx resolves the replicas' names when it starts.
    depends_on:
      r3pm-1: {condition: service_healthy}
      r3pm-2: {condition: service_healthy}
      r3pm-3: {condition: service_healthy}

  prometheus:
    image: docker.io/prom/prometheus:v2.53.0
    command:
      - --config.file=/etc/prometheus/prometheus.yml
      - --storage.tsdb.path=/prometheus
      - --storage.tsdb.retention.time=15d
    volumes:
      - ./prometheus/prometheus.yml:/etc/prometheus/prometheus.yml:ro
      - prometheus-data:/prometheus
    ports: ["127.0.0.1:9090:9090"]
    restart: unless-stopped
    depends_on: [r3pm-1, r3pm-2, r3pm-3]

  grafana:
    image: docker.io/grafana/grafana:10.4.2
    environment:
      GF_SECURITY_ADMIN_USER: admin
      # No default password: the stack does not start until one is chosen.
      GF_SECURITY_ADMIN_PASSWORD: ${GRAFANA_ADMIN_PASSWORD:?set GRAFANA_ADMIN_PASSWORD}
      GF_USERS_ALLOW_SIGN_UP: "false"
      GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH: /var/lib/grafana/dashboards/r3pm.json
    volumes:
      - ./grafana/provisioning:/etc/grafana/provisioning:ro
      - ./grafana/dashboards:/var/lib/grafana/dashboards:ro
      - grafana-data:/var/lib/grafana
    ports: ["127.0.0.1:3000:3000"]
    restart: unless-stopped
    depends_on: [prometheus]

  # On demand (--profile load): closed-loop load over every replica, balanced
  # by the client (load's round_robin over the alias); LOAD_SERVER=nginx:50050
  # sends it through nginx instead.
  load:
    profiles: [load]
    image: ${R3PM_IMAGE:-localhost/r3pm:latest}
    entrypoint: ["r3pm-client"]
    command:
      - --server
      - ${LOAD_SERVER:-dns:///r3pm:50051}
      - --retries
      - "3"
      - load
      - --cad
      - angle_bracket
      - /opt/r3pm/models/samples/angle_bracket_scan.ply
      - --duration
      - ${LOAD_SECONDS:-60}
      - --concurrency
      - ${LOAD_CONCURRENCY:-6}
    read_only: true
    depends_on:
      r3pm-1: {condition: service_healthy}
      r3pm-2: {condition: service_healthy}
      r3pm-3: {condition: service_healthy}

volumes:
  prometheus-data: {}
  grafana-data: {}
