#!/usr/bin/env bash
# Training speed through the remote-environment protocol: a Python client steps Gymnasium's own
# CartPole-v1 for a Clausal agent over the agent's WebSocket on loopback. First what a user gets: the
# preset with its defaults, evaluations included, as wall-clock training steps per second over the
# client's whole train() call, and the greedy steps per second of a 200-episode evaluation of that
# agent on each protocol version (1: a frame per request; 2: side-by-side steps batched), and the
# preset with its defaults on one client's vector of 8 CartPoles (protocol 3, training.envs 8): as
# gymnasium.make_vec gives it by default (CartPoleVectorEnv, next_step autoreset) and as a
# SyncVectorEnv (same_step), each as a ratio to the single environment's rate. Then, with
# keep-best evaluations off, beside the same configuration trained on the
# embedded CartPole-v1 in the same server: both rates (training steps per second, as the agent
# reports them; the one evaluation at the end of each job counts in the time, not the steps) and
# their ratio, the remote rate on a vector of 8, then the remote rate with the training round after
# each step instead of overlapping it, and with no training at all.
#   benches/remote_env.sh [--steps N] [--preset P]   (default auto-tm, what a client gets with no preset)
# Installs the Python client and Gymnasium into a venv outside the repo on first use.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
steps=20000
preset=auto-tm
while [ $# -gt 0 ]; do
  case "$1" in
    --steps) steps="$2"; shift 2 ;;
    --preset) preset="$2"; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
venv="${CLAUSAL_PYTHON_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/clausal-python-venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet "$repo/clients/python[gymnasium]"
cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
data="$(mktemp -d)"
log="$(mktemp)"
"$repo/target/release/clausal" serve --addr "127.0.0.1:$port" --workers 1 --data-dir "$data" >"$log" 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; rm -rf "$data" "$log"' EXIT
"$venv/bin/python" - "http://127.0.0.1:$port" "$steps" "$preset" <<'PY'
import sys
import time

import gymnasium as gym

import clausal

url, steps, preset = sys.argv[1], int(sys.argv[2]), sys.argv[3]
client = clausal.Client(url)
for _ in range(200):
    try:
        client.health()
        break
    except Exception:
        time.sleep(0.05)
# What a user gets: the preset as it is, evaluations and confirmations included.
env = gym.make("CartPole-v1")
defaults = client.create_agent(preset=preset, config={"seed": 1}, env=env)
started = time.perf_counter()
defaults.train(env=env, steps=steps, progress=False)
defaults_wall = time.perf_counter() - started
vector_rates = {}
for mode in ("vector_entry_point", "sync"):
    venv = gym.make_vec("CartPole-v1", num_envs=8, vectorization_mode=mode)
    # create_agent reads training.envs (8) off the vector.
    vector = client.create_agent(preset=preset, config={"seed": 1}, env=venv)
    started = time.perf_counter()
    vector.train(env=venv, steps=steps, progress=False)
    vector_rates[type(venv).__name__] = steps / (time.perf_counter() - started)
evaluation_rates = {}
for version in (1, 2):
    with clausal.EnvServer(client, defaults.id, gym.make("CartPole-v1"), protocol=version):
        started = time.perf_counter()
        report = defaults.evaluate(episodes=200, seed=777)
        # CartPole-v1 rewards 1 per step: the returns add up to the greedy steps.
        evaluation_rates[version] = sum(report["returns"]) / (time.perf_counter() - started)
# Keep-best evaluations and their confirmations (greedy steps, which run through the client too)
# are switched off below, so both rates are of training steps.
config = {"seed": 1, "selection": {"keep_best": False, "stop_when_solved": False}}
if preset != "auto-tm":
    # Gymnasium declares CartPole's velocities unbounded; a thermometer over bounds gets
    # cartpole-tm's own ranges (auto-tm fits quantiles on warm-up observations instead).
    ranges = [[-2.4, 2.4], [-3.0, 3.0], [-0.2095, 0.2095], [-3.5, 3.5]]
    config["approximator"] = {"encoder": {"kind": "thermometer", "bins": 32,
                                          "ranges": {"explicit": ranges}}}
embedded = client.create_agent(preset=preset, config=config)
embedded.train(steps=steps)
while embedded.refresh()["status"] in ("queued", "training"):
    time.sleep(0.2)
embedded_rate = embedded.refresh()["progress"]["steps_per_s"]
env = gym.make("CartPole-v1")
remote = client.create_agent(preset=preset, config=config, env=env)
started = time.perf_counter()
remote.train(env=env, steps=steps, progress=False)
wall = time.perf_counter() - started
remote_rate = remote.refresh()["progress"]["steps_per_s"]
# The same configuration on one client's vector of 8 (make_vec's default, CartPoleVectorEnv).
venv = gym.make_vec("CartPole-v1", num_envs=8)
wide = client.create_agent(preset=preset, config=config, env=venv)
wide.train(env=venv, steps=steps, progress=False)
wide_rate = wide.refresh()["progress"]["steps_per_s"]
# The same agent with each step's training round after the step, not overlapping it.
serial_config = dict(config, training={"overlap_env_step": False})
serial = client.create_agent(preset=preset, config=serial_config, env=env)
serial.train(env=env, steps=steps, progress=False)
serial_rate = serial.refresh()["progress"]["steps_per_s"]
# The protocol alone: the same agent with learning never starting (acting, replay, no updates).
idle = dict(config, training={"learning_starts": 10**9})
protocol = client.create_agent(preset=preset, config=idle, env=env)
protocol.train(env=env, steps=steps, progress=False)
protocol_rate = protocol.refresh()["progress"]["steps_per_s"]
print(f"preset {preset}, {steps} training steps each")
print(f"remote Gymnasium CartPole-v1, the preset's defaults, evaluations included: "
      f"{steps / defaults_wall:.0f} steps/s wall-clock")
for name, rate in vector_rates.items():
    print(f"the same on one client's vector of 8 ({name}, training.envs 8): {rate:.0f} steps/s "
          f"wall-clock, {rate * defaults_wall / steps:.2f}x the single environment")
print(f"a 200-episode evaluation of it: protocol 1 {evaluation_rates[1]:.0f} greedy steps/s, "
      f"protocol 2 {evaluation_rates[2]:.0f}")
print(f"embedded CartPole-v1:                {embedded_rate:10.0f} steps/s")
print(f"remote Gymnasium CartPole-v1 (Python): {remote_rate:8.0f} steps/s "
      f"({steps / wall:.0f} steps/s over the client's whole call)")
print(f"remote / embedded: {remote_rate / embedded_rate:.3f}")
print(f"remote, one client's vector of 8 (training.envs 8): {wide_rate:.0f} steps/s, "
      f"{wide_rate / remote_rate:.2f}x the single environment")
print(f"remote, training round after each step (overlap_env_step false): {serial_rate:.0f} steps/s")
print(f"remote, no learning updates (the protocol and acting alone): {protocol_rate:.0f} steps/s")
PY
