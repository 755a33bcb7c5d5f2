# Multi-stage build: compile in the Rust image, run in a slim Debian image as a non-root user.
#   docker build -f docker/Dockerfile -t clausal .
#   docker run -p 8080:8080 -v clausal-data:/data clausal
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock build.rs ./
COPY src ./src
COPY static ./static
COPY benches ./benches
COPY openapi.yaml ./
RUN cargo build --release --locked --bin clausal

FROM debian:bookworm-slim
RUN useradd --system --uid 10001 --home-dir /app clausal && mkdir -p /app /data && chown clausal /data
COPY --from=build /src/target/release/clausal /usr/local/bin/clausal
USER clausal
WORKDIR /app
VOLUME ["/data"]
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=3s --start-period=10s CMD ["clausal", "health", "--addr", "127.0.0.1:8080"]
ENTRYPOINT ["clausal"]
CMD ["serve", "--addr", "0.0.0.0:8080", "--data-dir", "/data"]
