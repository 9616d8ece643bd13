# R3PM server image. Build (see docs in deploy/):
#   podman build --network=host --format docker -t localhost/r3pm:latest .
# Builder: Debian 12 with the project's own dependency script, Release build for
# a portable x86-64-v3 (AVX2 + FMA) CPU baseline rather than the build host's CPU.
FROM debian:bookworm AS builder
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN scripts/install-deps.sh --no-trainer
COPY . .
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DR3PM_NATIVE=OFF -DR3PM_MARCH=x86-64-v3 \
      -DR3PM_BUILD_TESTS=OFF -DR3PM_BUILD_BENCH=OFF \
    && cmake --build /build -j "$(nproc)" --target r3pm-server r3pm-client r3pm

# Runtime: only the shared libraries the binaries need, the binaries, the model
# and the CAD library; runs as an unprivileged user.
FROM debian:bookworm-slim
RUN apt-get update -qq \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
       libgrpc++1.51 libprotobuf32 libspdlog1.10 libfmt9 libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 \
       libpcl-common1.13 libpcl-kdtree1.13 libpcl-search1.13 libpcl-registration1.13 libpcl-features1.13 \
       libpcl-filters1.13 libpcl-sample-consensus1.13 zlib1g ca-certificates \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 10001 --no-create-home r3pm
COPY --from=builder /build/server/r3pm-server /build/client/r3pm-client /build/core/cli/r3pm /usr/local/bin/
COPY models/ /opt/r3pm/models/
ENV R3PM_MODEL=/opt/r3pm/models/r3pm-default.r3w \
    R3PM_CAD_DIR=/opt/r3pm/models/cad \
    R3PM_ADDRESS=0.0.0.0:50051 \
    R3PM_METRICS_ADDRESS=0.0.0.0:9464 \
    R3PM_LOG_FORMAT=json
USER 10001
EXPOSE 50051 9464
HEALTHCHECK --interval=10s --timeout=3s --start-period=20s --retries=3 \
  CMD ["r3pm-client", "health", "--server", "127.0.0.1:50051"]
STOPSIGNAL SIGTERM
ENTRYPOINT ["r3pm-server"]
