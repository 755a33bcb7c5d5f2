# Prometheus scraping Clausal, for `docker compose --profile metrics up` (see docs/operations.md).
# The bearer token is the server's metrics token, which compose writes into /tmp/clausal-metrics-token
# from CLAUSAL_METRICS_TOKEN before Prometheus starts (empty, and ignored, when the API has no token).
global:
  scrape_interval: 15s
scrape_configs:
  - job_name: clausal
    metrics_path: /metrics
    authorization:
      type: Bearer
      credentials_file: /tmp/clausal-metrics-token
    static_configs:
      - targets: ["clausal:8080"]
