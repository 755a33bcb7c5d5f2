# Clausal's image: a slim Debian runtime running `clausal serve` as a non-root user.
#
# With a registry (what users run): the multi-stage build compiles in the Rust image.
#   docker build -f docker/Dockerfile -t clausal .
#   docker run -p 8080:8080 -v clausal-data:/data clausal
# Without one (CI, air-gapped hosts): build the binary on the host and copy it into the runtime stage,
# on any Debian bookworm base image you have locally (tests/docker/run.sh makes one with debootstrap).
#   cargo build --release --locked
#   docker build -f docker/Dockerfile --target prebuilt --build-arg BASE_IMAGE=my/bookworm -t clausal .
# The prebuilt stage comes first so that the classic builder, which builds every stage up to the
# target, never needs the Rust image.
ARG BASE_IMAGE=debian:bookworm-slim

FROM ${BASE_IMAGE} AS runtime-base
RUN useradd --system --uid 10001 --home-dir /app clausal && mkdir -p /app /data && chown clausal /data
USER clausal
WORKDIR /app
VOLUME ["/data"]
# Both `clausal serve` and the health check read the address from CLAUSAL_ADDR; override it with
# `-e CLAUSAL_ADDR=127.0.0.1:9000` (e.g. with --network host) and the health check follows.
ENV CLAUSAL_ADDR=0.0.0.0:8080 CLAUSAL_DATA_DIR=/data
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=3s --start-period=10s CMD ["clausal", "health"]
ENTRYPOINT ["clausal"]
CMD ["serve"]

# The runtime with a binary built on the host (target/release/clausal in the build context).
FROM runtime-base AS prebuilt
COPY target/release/clausal /usr/local/bin/clausal

FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock build.rs ./
COPY src ./src
COPY static ./static
COPY benches ./benches
COPY openapi.yaml ./
RUN cargo build --release --locked --bin clausal

# The default target: the runtime with the binary compiled in the build stage.
FROM runtime-base AS runtime
COPY --from=build /src/target/release/clausal /usr/local/bin/clausal
