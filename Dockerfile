# R3PM server image: r3pm-server, r3pm-client (health checks, smoke tests, load)
# and the offline r3pm tool, with the bundled model and CAD library.
#   podman build --network=host --format docker -t localhost/r3pm:latest .
#   (--format docker keeps HEALTHCHECK; deploy/test-container.sh builds and checks it here)
#
# Builder: Debian 12 with the project's own dependency script, Release, for a
# portable x86-64-v3 (AVX2 + FMA) CPU baseline instead of the build host's CPU.
FROM debian:bookworm AS builder
# Sources live at the runtime's model path, so the defaults compiled into the
# binaries (models/ next to the sources) are also right inside the image.
WORKDIR /opt/r3pm
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN scripts/install-deps.sh --no-trainer && rm -rf /var/lib/apt/lists/*
# Only what the build reads, so that edits to docs, deploy/ or tests/ keep the
# compile layer cached.
COPY CMakeLists.txt CMakePresets.json ./
COPY proto/ proto/
COPY core/ core/
COPY server/ server/
COPY client/ client/
# Declared here, not at the top: a different value rebuilds only the compile step.
ARG R3PM_MARCH=x86-64-v3
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DR3PM_NATIVE=OFF -DR3PM_MARCH="${R3PM_MARCH}" \
      -DR3PM_BUILD_TESTS=OFF -DR3PM_BUILD_BENCH=OFF \
    && cmake --build /build -j "$(nproc)" --target r3pm-server r3pm-client r3pm \
    && strip /build/server/r3pm-server /build/client/r3pm-client /build/core/cli/r3pm

# Runtime: the shared libraries the three binaries link (ldd + dpkg -S on a
# build: gRPC, protobuf, PCL common/search, spdlog/fmt, prometheus-cpp, OpenSSL,
# Embree (inspection), cairo (the CLI's report picture);
# their own dependencies come along), the binaries, the model and CAD library.
FROM debian:bookworm-slim
RUN apt-get update -qq \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
       libgrpc++1.51 libgrpc29 libprotobuf32 libabsl20220623 libssl3 libspdlog1.10 libfmt9 \
       libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 libpcl-common1.13 libpcl-search1.13 \
       libembree3-3 libcairo2 \
       ca-certificates \
    && rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb \
    && groupadd --system --gid 10001 r3pm \
    && useradd --system --uid 10001 --gid 10001 --no-create-home --home-dir /nonexistent --shell /usr/sbin/nologin r3pm
COPY --from=builder /build/server/r3pm-server /build/client/r3pm-client /build/core/cli/r3pm /usr/local/bin/
# models/: r3pm-default.r3w, cad/ (the library served by default) and samples/
# (a scan for smoke tests). Replace with a volume and R3PM_MODEL / R3PM_CAD_DIR.
COPY models/ /opt/r3pm/models/
WORKDIR /opt/r3pm
# Metrics on every interface inside the container: the server's default is
# loopback, which the runtime's port mapping or a Prometheus pod cannot reach.
ENV R3PM_MODEL=/opt/r3pm/models/r3pm-default.r3w \
    R3PM_CAD_DIR=/opt/r3pm/models/cad \
    R3PM_ADDRESS=0.0.0.0:50051 \
    R3PM_METRICS_ADDRESS=0.0.0.0:9464 \
    R3PM_LOG_FORMAT=json
# Numeric, so that runtimes enforcing runAsNonRoot can check it without /etc/passwd.
USER 10001:10001
EXPOSE 50051 9464
# gRPC health service on whatever port R3PM_ADDRESS names (plaintext; with
# --tls-cert set, override this check or use the orchestrator's own probe).
HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=3 \
  CMD r3pm-client --timeout 3 --server "127.0.0.1:${R3PM_ADDRESS##*:}" health
# r3pm-server handles SIGTERM itself (also as PID 1): NOT_SERVING, in-flight
# requests finish within R3PM_SHUTDOWN_GRACE, exit 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["r3pm-server"]
