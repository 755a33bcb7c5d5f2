"""remote_spec: declarations read off Gymnasium environments (no server)."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces

import clausal
from envs import Plain, box


def test_cartpole_from_gymnasium() -> None:
    spec = clausal.remote_spec(gymnasium.make("CartPole-v1"))
    f32 = np.finfo(np.float32)
    assert f32.max > 1e30  # the reason for the 1e30 cut-off
    assert spec == {
        "observations": [
            {
                "name": "x0",
                "low": float(np.float32(-4.8)),
                "high": float(np.float32(4.8)),
            },
            {"name": "x1", "low": None, "high": None},
            {
                "name": "x2",
                "low": float(np.float32(-12 * 2 * np.pi / 360 * 2)),
                "high": float(np.float32(12 * 2 * np.pi / 360 * 2)),
            },
            {"name": "x3", "low": None, "high": None},
        ],
        "actions": ["0", "1"],
        "max_episode_steps": 500,
        "solved_threshold": 475.0,
    }


def test_registered_id_and_factory_give_the_same_declaration() -> None:
    direct = clausal.remote_spec(gymnasium.make("MountainCar-v0"))
    assert clausal.remote_spec("MountainCar-v0") == direct
    assert (
        clausal.remote_spec(lambda: gymnasium.make("MountainCar-v0")) == direct
    )
    assert direct["max_episode_steps"] == 200
    assert direct["solved_threshold"] == -110.0
    assert [f["low"] for f in direct["observations"]] == [
        float(np.float32(-1.2)),
        float(np.float32(-0.07)),
    ]


def test_names_and_no_spec() -> None:
    env = Plain(
        box([-1, -np.inf, -1e30], [1, np.inf, 2.5]), spaces.Discrete(3)
    )
    spec = clausal.remote_spec(
        env,
        feature_names=["angle", "speed", "height"],
        action_names=["left", "stay", "right"],
    )
    assert spec == {
        "observations": [
            {"name": "angle", "low": -1.0, "high": 1.0},
            {"name": "speed", "low": None, "high": None},
            {"name": "height", "low": None, "high": 2.5},
        ],
        "actions": ["left", "stay", "right"],
    }


def test_multidimensional_box_is_flattened() -> None:
    env = Plain(box(np.zeros((2, 2)), np.ones((2, 2))), spaces.Discrete(2))
    spec = clausal.remote_spec(env)
    assert [f["name"] for f in spec["observations"]] == [
        "x0",
        "x1",
        "x2",
        "x3",
    ]


def test_wrong_name_counts() -> None:
    env = Plain(box([0, 0], [1, 1]), spaces.Discrete(2))
    with pytest.raises(ValueError, match="feature names"):
        clausal.remote_spec(env, feature_names=["a"])
    with pytest.raises(ValueError, match="action names"):
        clausal.remote_spec(env, action_names=["a", "b", "c"])


@pytest.mark.parametrize(
    "observation_space, action_space, what",
    [
        (spaces.Discrete(4), spaces.Discrete(2), "Box observation"),
        (
            spaces.Dict({"a": spaces.Discrete(2)}),
            spaces.Discrete(2),
            "Box observation",
        ),
        (spaces.Box(0, 1, (2,)), spaces.Box(-1, 1, (1,)), "Discrete action"),
        (
            spaces.Box(0, 1, (2,)),
            spaces.MultiDiscrete([2, 2]),
            "Discrete action",
        ),
    ],
)
def test_other_spaces_are_refused(
    observation_space: spaces.Space[Any],
    action_space: spaces.Space[Any],
    what: str,
) -> None:
    with pytest.raises(ValueError, match=what):
        clausal.remote_spec(Plain(observation_space, action_space))


def test_not_an_env() -> None:
    with pytest.raises(TypeError):
        clausal.remote_spec(42)  # type: ignore[arg-type]
