# docker compose -f docker/compose.yaml up --build
# With Prometheus scraping the server (http://127.0.0.1:9090):
#   CLAUSAL_METRICS_TOKEN=some-secret docker compose -f docker/compose.yaml --profile metrics up --build
services:
  clausal:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - clausal-data:/data
    environment:
      # Set a token to require `Authorization: Bearer <token>` on the API (and on /metrics).
      CLAUSAL_TOKEN: ${CLAUSAL_TOKEN:-}
      # A token that opens /metrics only, for the scraper below.
      CLAUSAL_METRICS_TOKEN: ${CLAUSAL_METRICS_TOKEN:-}
    restart: unless-stopped
  prometheus:
    profiles: ["metrics"]
    image: prom/prometheus:v2.53.0
    depends_on: [clausal]
    ports:
      - "127.0.0.1:9090:9090"
    volumes:
      - ./prometheus/prometheus.yml:/etc/prometheus/prometheus.yml:ro
      - prometheus-data:/prometheus
    environment:
      CLAUSAL_METRICS_TOKEN: ${CLAUSAL_METRICS_TOKEN:-}
    entrypoint: ["/bin/sh", "-c"]
    command:
      - >-
        printf %s "$$CLAUSAL_METRICS_TOKEN" > /tmp/clausal-metrics-token &&
        exec /bin/prometheus --config.file=/etc/prometheus/prometheus.yml --storage.tsdb.path=/prometheus
    restart: unless-stopped
volumes:
  clausal-data:
  prometheus-data:
