# Multi-stage build: a release binary built with the same install script CI runs, on a slim,
# non-root runtime image.
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN scripts/install-deps.sh build
COPY . .
RUN cargo build --release --locked --bin sdmc-codesign

FROM debian:bookworm-slim
COPY scripts/install-deps.sh /usr/local/lib/sdmc-codesign/install-deps.sh
RUN /usr/local/lib/sdmc-codesign/install-deps.sh runtime && rm -rf /var/lib/apt/lists/* \
    && groupadd --system --gid 10001 sdmc \
    && useradd --system --uid 10001 --gid sdmc --no-create-home sdmc \
    && mkdir /data && chown sdmc:sdmc /data
COPY --from=build /src/target/release/sdmc-codesign /usr/local/bin/sdmc-codesign
# Numeric, so that Kubernetes can check `runAsNonRoot` (deploy/kubernetes.yaml runs it as the same).
USER 10001:10001
# Jobs go to an SQLite file in /data unless SDMC_DATABASE_URL names PostgreSQL.
VOLUME /data
ENV SDMC_ADDR=0.0.0.0:8080 \
    SDMC_DATA_DIR=/data \
    SDMC_LOG_JSON=1 \
    OPENBLAS_NUM_THREADS=1
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=3s --start-period=5s --retries=3 \
    CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
# `serve` by default; any command of `sdmc-codesign --help` otherwise, e.g.
# `docker run -i --rm IMAGE codesign - < request.json` answers one request without a server.
ENTRYPOINT ["sdmc-codesign"]
CMD ["serve"]
