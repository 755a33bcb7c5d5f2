# Sourced by the benchmark scripts (with $repo set): `start_server ARGS…` builds the release binary and
# starts `clausal serve ARGS…` on a free loopback port with a fresh data dir `$work/data`, logging to
# `$work/server.log`; it sets $base, $server and $work, and on exit stops the server and removes $work.
start_server() {
  cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
  local port
  port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
  base="http://127.0.0.1:$port"
  work="$(mktemp -d)"
  "$repo/target/release/clausal" serve --addr "127.0.0.1:$port" --data-dir "$work/data" "$@" \
    >"$work/server.log" 2>&1 &
  server=$!
  trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; rm -rf "$work"' EXIT
}
