"""A remote Gymnasium CartPole trains as the embedded one does (live server).

Both agents have the same configuration and seed; the remote one declares the
embedded environment's own features, actions and limits, so nothing but
where the environment runs differs. The server decides every reset and its
seed, so the training episodes, the evaluations, the learnt Q-values and a
greedy rollout must agree to the last bit.
"""

from __future__ import annotations

import random
from typing import Any

import gymnasium
import pytest

import clausal
from conftest import cartpole_config

SEED = 11
STEPS = 3000
EVAL_EVERY = (
    20  # episodes; CartPole's first episodes are short, so several happen
)
EVAL_EPISODES = 3

pytestmark = pytest.mark.live


def embedded_spec(client: clausal.Client, name: str) -> dict[str, Any]:
    return next(e for e in client.environments() if e["name"] == name)


def declaration(spec: dict[str, Any]) -> dict[str, Any]:
    """The remote declaration of an embedded environment's description."""
    return {
        "observations": [
            {"name": f["name"], "low": f["low"], "high": f["high"]}
            for f in spec["observations"]
        ],
        "actions": list(spec["actions"]),
        "max_episode_steps": spec["max_episode_steps"],
        "solved_threshold": spec["solved_threshold"],
        # Without these a remote environment counts a win by its return and
        # knows no reward per step; the embedded CartPole has both.
        "win": spec["win"],
        "reward_per_step": spec["reward_per_step"],
    }


def without(record: dict[str, Any], *keys: str) -> dict[str, Any]:
    return {k: v for k, v in record.items() if k not in keys}


def test_remote_cartpole_matches_the_embedded_one(
    client: clausal.Client,
) -> None:
    spec = embedded_spec(client, "CartPole-v1")
    assert [f["name"] for f in spec["observations"]] == [
        "cart_position",
        "cart_velocity",
        "pole_angle",
        "pole_angular_velocity",
    ]
    preset = next(p for p in client.presets() if p["name"] == "cartpole-tm")
    assert preset["config"]["env"] == "CartPole-v1"

    patch = cartpole_config(SEED)
    embedded = client.create_agent(preset="cartpole-tm", config=patch)
    remote = client.create_agent(
        preset="cartpole-tm",
        config={**patch, "env": "CartPole-v1", "remote": declaration(spec)},
    )
    try:
        e_config = embedded.refresh()["config"]
        r_config = remote.refresh()["config"]
        assert e_config["seed"] == SEED
        assert (
            e_config["approximator"]["kind"]
            == preset["config"]["approximator"]["kind"]
        )
        assert without(r_config, "remote") == without(e_config, "remote")

        embedded.train(
            steps=STEPS, eval_every=EVAL_EVERY, eval_episodes=EVAL_EPISODES
        )
        e_info = embedded.wait(timeout=600)
        r_info = remote.train(
            gymnasium.make("CartPole-v1"),
            steps=STEPS,
            eval_every=EVAL_EVERY,
            eval_episodes=EVAL_EPISODES,
            progress=False,
        )
        assert e_info["status"] == "finished", e_info
        assert r_info["status"] == "finished", r_info
        assert (
            r_info["progress"]["steps"] == e_info["progress"]["steps"] >= STEPS
        )
        assert r_info["progress"]["episodes"] == e_info["progress"]["episodes"]

        e_episodes = [
            without(e, "wall_s", "time") for e in embedded.episodes()
        ]
        r_episodes = [without(e, "wall_s", "time") for e in remote.episodes()]
        assert len(e_episodes) > EVAL_EVERY
        assert r_episodes == e_episodes

        e_evals = [without(e, "time") for e in embedded.evaluations()]
        r_evals = [without(e, "time") for e in remote.evaluations()]
        assert len(e_evals) >= 1
        assert r_evals == e_evals

        # The learnt Q-values on observations of a Gymnasium run.
        env = gymnasium.make("CartPole-v1")
        rng = random.Random(SEED)
        observations: list[Any] = []
        observation, _ = env.reset(seed=SEED)
        while len(observations) < 50:
            observations.append(observation)
            observation, _, terminated, truncated, _ = env.step(
                rng.randrange(2)
            )
            if terminated or truncated:
                observation, _ = env.reset()
        for observation in observations:
            e_act = embedded.act(observation)
            r_act = remote.act(observation)
            assert r_act["q_values"] == e_act["q_values"]
            assert r_act["action"] == e_act["action"]

        # A greedy rollout on the same seed.
        e_rollout = embedded.rollout(seed=SEED + 1)
        r_rollout = remote.rollout(
            gymnasium.make("CartPole-v1"), seed=SEED + 1
        )
        assert [f["action"] for f in r_rollout["frames"]] == [
            f["action"] for f in e_rollout["frames"]
        ]
        assert r_rollout["return"] == e_rollout["return"]
    finally:
        embedded.delete()
        remote.delete()


VECTOR_ENVS = 3
VECTOR_STEPS = 2400


@pytest.mark.parametrize(
    ("mode", "autoreset"),
    [
        ("sync", gymnasium.vector.AutoresetMode.SAME_STEP),
        # Served as SAME_STEP: the client resets ended sub-environments
        # itself with a reset_mask.
        ("sync", gymnasium.vector.AutoresetMode.NEXT_STEP),
        ("async", gymnasium.vector.AutoresetMode.NEXT_STEP),
    ],
)
def test_remote_vector_matches_the_embedded_vector(
    client: clausal.Client,
    mode: str,
    autoreset: gymnasium.vector.AutoresetMode,
) -> None:
    spec = embedded_spec(client, "CartPole-v1")
    patch = {**cartpole_config(SEED), "training": {"envs": VECTOR_ENVS}}
    embedded = client.create_agent(preset="cartpole-tm", config=patch)

    def vector() -> gymnasium.vector.VectorEnv[Any, Any, Any]:
        return gymnasium.make_vec(
            "CartPole-v1",
            num_envs=VECTOR_ENVS,
            vectorization_mode=mode,
            vector_kwargs={"autoreset_mode": autoreset},
        )

    # The declaration comes from the embedded environment (as above); the
    # width from the vector, which create_agent reads off it.
    remote = client.create_agent(
        preset="cartpole-tm",
        env=vector(),
        config={
            **cartpole_config(SEED),
            "env": "CartPole-v1",
            "remote": declaration(spec),
        },
    )
    try:
        r_config = remote.refresh()["config"]
        assert r_config["training"]["envs"] == VECTOR_ENVS
        assert without(r_config, "remote") == without(
            embedded.refresh()["config"], "remote"
        )
        embedded.train(
            steps=VECTOR_STEPS,
            eval_every=EVAL_EVERY,
            eval_episodes=EVAL_EPISODES,
        )
        e_info = embedded.wait(timeout=600)
        r_info = remote.train(
            vector(),
            steps=VECTOR_STEPS,
            eval_every=EVAL_EVERY,
            eval_episodes=EVAL_EPISODES,
            progress=False,
        )
        assert e_info["status"] == r_info["status"] == "finished", r_info
        for count in ("steps", "episodes"):
            assert r_info["progress"][count] == e_info["progress"][count]
        e_episodes = [
            without(e, "wall_s", "time") for e in embedded.episodes()
        ]
        r_episodes = [without(e, "wall_s", "time") for e in remote.episodes()]
        # Every sub-environment finished episodes of its own.
        assert {e["sub_env"] for e in e_episodes} == set(range(VECTOR_ENVS))
        assert r_episodes == e_episodes
        e_evals = [without(e, "time") for e in embedded.evaluations()]
        assert len(e_evals) >= 1
        assert [without(e, "time") for e in remote.evaluations()] == e_evals
    finally:
        embedded.delete()
        remote.delete()
