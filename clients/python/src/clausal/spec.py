"""Remote-environment declarations built from Gymnasium environments.

A remote agent is told what its environment looks like when it is created:
the observation features with their bounds, the action names and the
episode limits. :func:`remote_spec` reads them off a Gymnasium environment
whose observation space is a ``Box`` and whose action space is a
``Discrete``, or off a Gymnasium ``VectorEnv``'s single-environment
spaces.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, Union

if TYPE_CHECKING:
    import gymnasium
    from gymnasium.vector import VectorEnv
    from typing_extensions import TypeIs

    from .types import RemoteDecl

    EnvLike = Union[
        gymnasium.Env[Any, Any],
        Callable[[], gymnasium.Env[Any, Any]],
        str,
        VectorEnv[Any, Any, Any],
    ]

#: Bounds at least this large in magnitude count as unbounded: Gymnasium
#: writes "unbounded" as the largest float32 (about 3.4e38).
UNBOUNDED = 1e30


def _gymnasium() -> Any:
    try:
        import gymnasium
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ImportError(
            "serving an environment needs Gymnasium: "
            "pip install 'clausal[gymnasium]'"
        ) from e
    return gymnasium


def is_vector(env: object) -> TypeIs[VectorEnv[Any, Any, Any]]:
    """Whether ``env`` is a Gymnasium ``VectorEnv``."""
    try:
        from gymnasium.vector import VectorEnv
    except ImportError:  # pragma: no cover - depends on the install
        return False
    return isinstance(env, VectorEnv)


def resolve_env(
    env: gymnasium.Env[Any, Any] | Callable[[], gymnasium.Env[Any, Any]] | str,
) -> tuple[
    gymnasium.Env[Any, Any],
    Callable[[], gymnasium.Env[Any, Any]] | None,
    bool,
]:
    """An environment instance for what a caller passed as ``env``.

    Returns the instance, a factory that makes fresh ones (``None`` when
    the caller passed an instance) and whether the instance was made here
    (so its closing is ours).
    """
    gym = _gymnasium()
    if isinstance(env, str):
        env_id = env

        def make() -> gymnasium.Env[Any, Any]:
            made: gymnasium.Env[Any, Any] = gym.make(env_id)
            return made

        return make(), make, True
    if isinstance(env, gym.Env):
        return env, None, False
    if callable(env):
        instance = env()
        if not isinstance(instance, gym.Env):
            raise TypeError(
                "an environment factory must return a gymnasium.Env, "
                f"got {type(instance).__name__}"
            )
        return instance, env, True
    raise TypeError(
        "env must be a gymnasium.Env, a zero-argument factory or a "
        f"registered environment id, got {type(env).__name__}"
    )


def env_name(env: gymnasium.Env[Any, Any] | VectorEnv[Any, Any, Any]) -> str:
    """The id of ``env``'s spec, or the class name of an unregistered env."""
    spec = env.spec
    if spec is not None:
        return str(spec.id)
    return type(env.unwrapped).__name__


def float32_list(values: Any) -> list[float]:
    """Values as float32, flattened: Python floats whose repr round-trips.

    ``np.asarray(values, dtype=np.float32).tolist()``, so what is sent is
    exactly the float32 an environment returned.
    """
    try:
        import numpy as np
    except ImportError:  # pragma: no cover - numpy comes with gymnasium
        import array

        return array.array("f", (float(v) for v in values)).tolist()
    flat: list[float] = (
        np.asarray(values, dtype=np.float32).ravel().tolist())
    return flat


def _bound(value: float) -> float | None:
    if not math.isfinite(value) or abs(value) >= UNBOUNDED:
        return None
    return value


def _declaration(
    env: gymnasium.Env[Any, Any] | VectorEnv[Any, Any, Any],
    feature_names: Sequence[str] | None,
    action_names: Sequence[str] | None,
) -> RemoteDecl:
    gym = _gymnasium()
    import numpy as np

    if is_vector(env):
        obs_space = env.single_observation_space
        act_space = env.single_action_space
    else:
        obs_space = env.observation_space
        act_space = env.action_space
    if not isinstance(obs_space, gym.spaces.Box):
        raise ValueError(
            "a remote environment needs a Box observation space, got "
            f"{obs_space!r}"
        )
    if not isinstance(act_space, gym.spaces.Discrete):
        raise ValueError(
            "a remote environment needs a Discrete action space, got "
            f"{act_space!r}"
        )
    low = np.asarray(obs_space.low, dtype=np.float64).ravel()
    high = np.asarray(obs_space.high, dtype=np.float64).ravel()
    size = int(low.size)
    if size == 0:
        raise ValueError("the observation space has no values")
    if feature_names is None:
        names = [f"x{i}" for i in range(size)]
    else:
        names = [str(n) for n in feature_names]
        if len(names) != size:
            raise ValueError(
                f"{len(names)} feature names for {size} observation values"
            )
    n_actions = int(act_space.n)
    if action_names is None:
        actions = [str(a) for a in range(n_actions)]
    else:
        actions = [str(a) for a in action_names]
        if len(actions) != n_actions:
            raise ValueError(
                f"{len(actions)} action names for {n_actions} actions"
            )
    spec: RemoteDecl = {
        "observations": [
            {"name": name, "low": _bound(float(lo)), "high": _bound(float(hi))}
            for name, lo, hi in zip(names, low.tolist(), high.tolist())
        ],
        "actions": actions,
    }
    if env.spec is not None:
        if env.spec.max_episode_steps is not None:
            spec["max_episode_steps"] = int(env.spec.max_episode_steps)
        if env.spec.reward_threshold is not None:
            spec["solved_threshold"] = float(env.spec.reward_threshold)
    return spec


def remote_spec(
    env: EnvLike,
    feature_names: Sequence[str] | None = None,
    action_names: Sequence[str] | None = None,
) -> RemoteDecl:
    """The remote-environment declaration of a Gymnasium environment.

    ``env`` is an environment, a zero-argument factory, a registered id or
    a ``VectorEnv`` (whose single-environment spaces are declared). Its
    observation space must be a ``Box`` (of any shape: observations
    are flattened in C order) and its action space a ``Discrete``; any
    other raises :class:`ValueError`. Bounds that are infinite or at least
    1e30 in magnitude are declared ``None`` (unbounded); the others are the
    space's values exactly (a float32 bound such as 4.8 is declared as
    4.800000190734863). Features are named ``feature_names`` or
    ``x0..x{n-1}``, actions ``action_names`` or ``"0".."{n-1}"``.
    ``max_episode_steps`` and ``solved_threshold`` come from the env's
    spec and are left out when it has none.
    """
    if is_vector(env):
        return _declaration(env, feature_names, action_names)
    instance, _, owned = resolve_env(env)
    try:
        return _declaration(instance, feature_names, action_names)
    finally:
        if owned:
            instance.close()
