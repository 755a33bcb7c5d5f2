"""Record Gymnasium reference traces used as test oracles by the Rust crate.

The Rust ports of CartPole-v1, CartPole-v0, MountainCar-v0 and Acrobot-v1 claim to be
step-for-step identical to Gymnasium: the same seeds give the same reset
states and the same actions give the same float64 states, float32
observations, rewards and terminated/truncated flags. This script records
what Gymnasium actually does, so the Rust tests can compare bit for bit.

It writes, under tests/data/gym/:

* resets.json       -- env.unwrapped.state and the float32 observation right
                       after env.reset(seed=s) for s in 0..=99, per env.
* <ENV>.jsonl       -- one episode per line: 20 random-action episodes
                       (reset seeds 0..=19, actions from
                       numpy.random.default_rng(1000 + seed).integers(n)),
                       3 more with large seeds (2**32 + 5, 2**63 + 11,
                       2**64 - 1), plus 5 deterministic episodes (seeds
                       100..=104): a linear balancing controller for CartPole
                       that must hit the time limit, an energy-pumping policy
                       for MountainCar that should reach the flag, and for
                       Acrobot a swing that torques along the second joint's
                       velocity and must reach the bar.
* numpy_f32_trig.json -- numpy's float32 cos and sin of float32 inputs
                       (Acrobot's first observation after a reset is computed
                       with them), to test the Rust reimplementation.
* pcg64_vectors.json -- SeedSequence / PCG64 states and first raw outputs,
                       to test the Rust reimplementation of numpy's seeding.

Floats are written with json's default repr (shortest round-trip), so
parsing them as f64 gives back the exact values; observations are float32
values widened to float64, so an f64 -> f32 cast in Rust is exact.

Run via record_gym_traces.sh, which sets up a virtualenv with
gymnasium>=1,<2 and numpy.
"""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np

OUT = Path(__file__).resolve().parent / "gym"
ENVS = ["CartPole-v1", "CartPole-v0", "MountainCar-v0", "Acrobot-v1"]
LARGE_SEEDS = [2**32 + 5, 2**63 + 11, 2**64 - 1]
SPECIAL = {"CartPole": "balance", "MountainCar": "energy", "Acrobot": "swing"}

# Linear state feedback on the CartPole observation (x, x_dot, theta, theta_dot):
# push right when the weighted sum is positive. The small x terms keep the
# cart from drifting off the track over 500 steps.
BALANCE_GAINS = np.array([0.2, 0.5, 10.0, 2.0])


def floats(values):
    return [float(v) for v in values]


def state_of(env):
    return floats(np.asarray(env.unwrapped.state, dtype=np.float64))


def balance(obs):
    return int(float(BALANCE_GAINS @ obs.astype(np.float64)) > 0.0)


def energy(obs):
    return 2 if obs[1] >= 0 else 0


def swing(obs):
    return 2 if obs[5] > 0 else 0


def run_episode(env_id, seed, policy):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    ep = {"env": env_id, "seed": seed, "policy": policy, "actions": [],
          "states": [state_of(env)], "observations": [floats(obs)],
          "rewards": [], "terminated": [], "truncated": []}
    rng = np.random.default_rng(1000 + seed)
    n_actions = int(env.action_space.n)
    while True:
        if policy == "random":
            action = int(rng.integers(n_actions))
        else:
            action = {"balance": balance, "energy": energy,
                      "swing": swing}[policy](obs)
        obs, reward, terminated, truncated, _ = env.step(action)
        ep["actions"].append(action)
        ep["states"].append(state_of(env))
        ep["observations"].append(floats(obs))
        ep["rewards"].append(float(reward))
        ep["terminated"].append(bool(terminated))
        ep["truncated"].append(bool(truncated))
        if terminated or truncated:
            env.close()
            return ep


def record_resets():
    states, observations = {}, {}
    for env_id in ENVS:
        env = gym.make(env_id)
        states[env_id], observations[env_id] = [], []
        for seed in range(100):
            obs, _ = env.reset(seed=seed)
            states[env_id].append(state_of(env))
            observations[env_id].append(floats(obs))
        env.close()
    return {"gymnasium_version": gym.__version__,
            "numpy_version": np.__version__,
            "envs": states, "observations": observations}


def record_episodes(env_id):
    limit = gym.spec(env_id).max_episode_steps
    seeds = list(range(20)) + LARGE_SEEDS
    episodes = [run_episode(env_id, s, "random") for s in seeds]
    special = SPECIAL[env_id.split("-")[0]]
    extra = [run_episode(env_id, s, special) for s in range(100, 105)]
    for ep in extra:
        steps, term = len(ep["actions"]), ep["terminated"][-1]
        print(f"  {env_id} {special} seed {ep['seed']}: {steps} steps, "
              f"terminated={term}, truncated={ep['truncated'][-1]}")
        if special == "balance":
            assert steps == limit and not term and ep["truncated"][-1], \
                "balancing policy failed to reach the time limit"
        if special == "swing":
            assert term, "the swing failed to reach the bar"
    return episodes + extra


def record_pcg64_vectors():
    vectors = []
    for seed in [0, 1, 42, 2**32 + 5]:
        seq = np.random.SeedSequence(seed)
        bitgen = np.random.PCG64(seed)
        st = bitgen.state["state"]
        vectors.append({
            "seed": seed,
            "seed_seq_state_u32": [int(v) for v in seq.generate_state(8, np.uint32)],
            "seed_seq_state_u64": [str(int(v)) for v in seq.generate_state(4, np.uint64)],
            "pcg_state": str(st["state"]),
            "pcg_inc": str(st["inc"]),
            "raw": [str(int(v)) for v in bitgen.random_raw(3)],
        })
    return {"vectors": vectors}


def check_uniform_formula():
    """Generator.uniform(low, high) == low + (high - low) * ((raw >> 11) * 2**-53)."""
    for seed in [0, 1, 42, 2**32 + 5]:
        raw = np.random.PCG64(seed).random_raw(8)
        expect = [-0.05 + 0.1 * (int(r >> 11) * 2.0**-53) for r in raw]
        got = np.random.Generator(np.random.PCG64(seed)).uniform(-0.05, 0.05, size=8)
        assert floats(got) == expect, seed


def record_f32_trig():
    """np.cos and np.sin of float32 inputs: Acrobot's reset range densely,
    then wider arguments in every quadrant."""
    rng = np.random.default_rng(7)
    inputs = np.concatenate([
        rng.uniform(-0.1, 0.1, 4000), rng.uniform(-10.0, 10.0, 2000),
        rng.uniform(-1e5, 1e5, 500)]).astype(np.float32)
    return {"numpy_version": np.__version__, "x": floats(inputs),
            "cos": floats(np.cos(inputs)), "sin": floats(np.sin(inputs))}


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    check_uniform_formula()
    (OUT / "resets.json").write_text(json.dumps(record_resets()) + "\n")
    (OUT / "numpy_f32_trig.json").write_text(
        json.dumps(record_f32_trig()) + "\n")
    (OUT / "pcg64_vectors.json").write_text(
        json.dumps(record_pcg64_vectors(), indent=1) + "\n")
    for env_id in ENVS:
        lines = [json.dumps(ep) for ep in record_episodes(env_id)]
        (OUT / f"{env_id}.jsonl").write_text("\n".join(lines) + "\n")
    total = sum(p.stat().st_size for p in OUT.iterdir())
    print(f"wrote {OUT} ({total} bytes)")


if __name__ == "__main__":
    main()
