#!/usr/bin/env bash
# The Docker image, built and run: installs Debian's Docker engine when missing and starts dockerd
# when no daemon answers (stopping only a daemon it started), builds the image's `prebuilt` target on
# a Debian bookworm base (debian:bookworm-slim when it can be pulled, else one made here with
# debootstrap and `docker import`), runs it with --network host on a free loopback port, waits for its
# HEALTHCHECK, checks it runs as the non-root user, trains an agent, `docker stop`s it (SIGTERM, a
# graceful checkpoint), starts a new container on the same volume and checks the agent, its episodes
# and its checkpoint are kept and that resuming continues exactly. The server runs with an API token
# and a metrics token, and Debian's Prometheus scrapes it with the compose profile's scrape
# configuration (docker/prometheus/prometheus.yml, its target pointed at the test port). Also checks
# that docker/compose.yaml parses, with and without its `metrics` profile. Removes its containers and
# volume; keeps the images (a second run reuses the base).
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
base_tag="clausal-ci/debian:bookworm-minbase"
image="clausal:ci"
volume="clausal-ci-data-$$"
work="$(mktemp -d /tmp/clausal-docker-XXXXXX)"
started_dockerd=""
containers=()
prometheus=""
export CLAUSAL_TOKEN="api-$$-$RANDOM"
metrics_token="scrape-$$-$RANDOM"

cleanup() {
  [ -z "$prometheus" ] || kill "$prometheus" 2>/dev/null || true
  for c in "${containers[@]}"; do docker rm -f "$c" >/dev/null 2>&1 || true; done
  docker volume rm -f "$volume" >/dev/null 2>&1 || true
  if [ -n "$started_dockerd" ]; then
    kill "$started_dockerd" 2>/dev/null || true
    for _ in $(seq 100); do kill -0 "$started_dockerd" 2>/dev/null || break; sleep 0.1; done
  fi
  rm -rf "$work"
}
trap cleanup EXIT

apt_install() {
  (DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null 2>&1) ||
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null)
}

# --- the engine ---------------------------------------------------------------------------------
command -v dockerd >/dev/null || apt_install docker.io
command -v docker-compose >/dev/null || docker compose version >/dev/null 2>&1 || apt_install docker-compose
command -v prometheus >/dev/null || apt_install prometheus
if ! docker info >/dev/null 2>&1; then
  # No bridge and no iptables rules: the containers use the host's network.
  dockerd --bridge=none --iptables=false --ip6tables=false >"$work/dockerd.log" 2>&1 &
  started_dockerd=$!
  for _ in $(seq 300); do docker info >/dev/null 2>&1 && break; sleep 0.1; done
  docker info >/dev/null 2>&1 || { cat "$work/dockerd.log"; echo "dockerd did not start"; exit 1; }
  echo "docker: started dockerd (pid $started_dockerd)"
fi

# --- the base image -----------------------------------------------------------------------------
if timeout 60 docker pull -q debian:bookworm-slim >/dev/null 2>&1; then
  base=debian:bookworm-slim
elif docker image inspect "$base_tag" >/dev/null 2>&1; then
  base="$base_tag"
else
  command -v debootstrap >/dev/null || apt_install debootstrap
  mirror="$(awk '/^URIs:/ {print $2; exit}' /etc/apt/sources.list.d/*.sources 2>/dev/null || true)"
  debootstrap --variant=minbase bookworm "$work/rootfs" "${mirror:-http://deb.debian.org/debian}" \
    >"$work/debootstrap.log" 2>&1 || { tail -20 "$work/debootstrap.log"; exit 1; }
  tar -C "$work/rootfs" -c . | docker import - "$base_tag" >/dev/null
  rm -rf "$work/rootfs"
  base="$base_tag"
  echo "docker: no registry; built $base_tag with debootstrap"
fi

# --- the image, from the binary built on this host ------------------------------------------------
cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
DOCKER_BUILDKIT=0 docker build -q -f "$repo/docker/Dockerfile" --target prebuilt \
  --build-arg "BASE_IMAGE=$base" -t "$image" "$repo" >/dev/null 2>"$work/build.log" ||
  { cat "$work/build.log"; exit 1; }
echo "docker: built $image on $base"

# --- run, train, stop gracefully, run again on the same volume ------------------------------------
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
url="http://127.0.0.1:$port"
docker volume create "$volume" >/dev/null

run_server() {
  local name="clausal-ci-$$-$1"
  containers+=("$name")
  docker run -d --name "$name" --network host -e "CLAUSAL_ADDR=127.0.0.1:$port" \
    -e CLAUSAL_TOKEN -e "CLAUSAL_METRICS_TOKEN=$metrics_token" \
    --health-interval 1s -v "$volume:/data" "$image" serve --workers 1 >/dev/null
  for _ in $(seq 600); do
    [ "$(docker inspect -f '{{.State.Health.Status}}' "$name")" = healthy ] && break
    sleep 0.1
  done
  [ "$(docker inspect -f '{{.State.Health.Status}}' "$name")" = healthy ] ||
    { docker logs "$name"; echo "container $name never became healthy"; exit 1; }
  # The server itself (pid 1), not only a shell docker exec starts, runs as the image's user.
  local uid
  uid="$(docker exec "$name" awk '/^Uid:/ {print $2}' /proc/1/status)"
  [ "$uid" = 10001 ] || { echo "the server runs as uid $uid, not the clausal user"; exit 1; }
  echo "docker: $name is healthy, serving on $url as uid $uid"
}

run_server first
agent="$(python3 "$repo/tests/docker/drive.py" start "$url")"
docker stop -t 30 "clausal-ci-$$-first" >/dev/null
code="$(docker inspect -f '{{.State.ExitCode}}' "clausal-ci-$$-first")"
[ "$code" = 0 ] || { docker logs "clausal-ci-$$-first" | tail -20; echo "exit code $code after SIGTERM"; exit 1; }
docker logs "clausal-ci-$$-first" 2>&1 | grep -q "shut down cleanly" ||
  { docker logs "clausal-ci-$$-first" | tail -20; echo "no graceful shutdown in the log"; exit 1; }
echo "docker: docker stop ended the server cleanly (exit 0)"

run_server second
python3 "$repo/tests/docker/drive.py" check-restart "$url" "$agent"

# --- Prometheus scrapes it with the compose profile's configuration and the metrics token --------
printf %s "$metrics_token" >"$work/token"
sed -e "s|/tmp/clausal-metrics-token|$work/token|" -e "s|clausal:8080|127.0.0.1:$port|" \
  -e "s|scrape_interval: 15s|scrape_interval: 1s|" "$repo/docker/prometheus/prometheus.yml" >"$work/prometheus.yml"
promtool check config "$work/prometheus.yml" >/dev/null
prom_port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
prometheus --config.file="$work/prometheus.yml" --storage.tsdb.path="$work/tsdb" \
  --web.listen-address="127.0.0.1:$prom_port" >"$work/prometheus.log" 2>&1 &
prometheus=$!
python3 - "$prom_port" <<'PY'
import json, sys, time, urllib.parse, urllib.request
query = "http://127.0.0.1:%s/api/v1/query?" % sys.argv[1] + urllib.parse.urlencode(
    {"query": 'sum(clausal_agents{job="clausal"})'})
for _ in range(600):
    try:
        result = json.load(urllib.request.urlopen(query, timeout=2))["data"]["result"]
        if result and float(result[0]["value"][1]) >= 2:
            print("docker: Prometheus scrapes the container with the metrics token (%s agents)"
                  % result[0]["value"][1])
            break
    except OSError:
        pass
    time.sleep(0.1)
else:
    sys.exit("Prometheus never scraped the server")
PY
[ "$(curl -sS -o /dev/null -w '%{http_code}' "$url/metrics")" = 401 ] ||
  { echo "/metrics answered without a token"; exit 1; }

# --- compose --------------------------------------------------------------------------------------
compose=(docker-compose)
docker compose version >/dev/null 2>&1 && compose=(docker compose)
"${compose[@]}" -f "$repo/docker/compose.yaml" config -q
"${compose[@]}" -f "$repo/docker/compose.yaml" --profile metrics config -q
echo "docker: docker/compose.yaml parses, with and without its metrics profile"
echo "docker test passed"
