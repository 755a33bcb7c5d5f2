# Sourced by the benchmarks that need a server: builds the release binary, starts `clausal serve`
# (one worker) on a free port with a fresh data directory, and stops it, removing its folders, when
# the script exits; returns once the server answers. Needs `repo` set; sets `port` and `work` (a
# scratch folder).
cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
data="$(mktemp -d)"
work="$(mktemp -d)"
"$repo/target/release/clausal" serve --addr "127.0.0.1:$port" --workers 1 --data-dir "$data" \
  >"$work/server.log" 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; rm -rf "$data" "$work"' EXIT
python3 - "$port" <<'PY'
import sys, time, urllib.request

for _ in range(200):
    try:
        urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/v1/health", timeout=1)
        break
    except OSError:
        time.sleep(0.05)
else:
    sys.exit("the server did not start")
PY
