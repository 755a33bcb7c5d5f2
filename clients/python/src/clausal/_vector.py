"""Serving a Gymnasium ``VectorEnv`` on the training slot (protocol 3).

A remote agent with ``training.envs`` K steps K sub-environments in
lockstep: the server sends one ``vector_step`` per vector step (K actions)
and one ``vector_reset`` for the sub-environments that start an episode
(a mask and a seed each). :class:`VectorSlot` answers them from one
``VectorEnv`` and says, at the handshake, how the vector starts the next
episode of a sub-environment whose episode ended:

* ``same_step``: in the step that ended it, whose answer carries the
  episode's last observation in ``final_observations`` (Gymnasium's
  ``SAME_STEP``). A ``SyncVectorEnv`` or ``AsyncVectorEnv`` in another mode
  is served this way too: the client resets the ended sub-environments
  itself with a ``reset_mask``, exactly as ``SAME_STEP`` would.
* ``next_step``: in the step after, which ignores its action (Gymnasium's
  ``NEXT_STEP``, the mode of vectors such as ``CartPoleVectorEnv`` that
  cannot reset some sub-environments alone).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeGuard, cast

from .spec import float32_list

__all__ = ["VectorRequestError", "VectorSlot", "single_factory", "whole"]

if TYPE_CHECKING:
    import gymnasium
    from gymnasium.vector import SyncVectorEnv, VectorEnv


class VectorRequestError(Exception):
    """A vector request this client cannot read."""


def single_factory(
    venv: VectorEnv[Any, Any, Any],
) -> Callable[[], gymnasium.Env[Any, Any]] | None:
    """A factory of single copies of ``venv``'s environment, for the slots
    the server steps one environment at a time (greedy evaluations): the
    vector's first environment function, else its spec without the
    vector's arguments, else ``None``."""
    import gymnasium

    env_fns = getattr(venv, "env_fns", None)
    if isinstance(env_fns, (list, tuple)) and env_fns and callable(env_fns[0]):
        first: Callable[[], gymnasium.Env[Any, Any]] = env_fns[0]
        return first
    spec = venv.spec
    if spec is None:
        return None
    vector_only = ("num_envs", "vectorization_mode", "vector_kwargs",
                   "wrappers")
    kwargs = {k: v for k, v in spec.kwargs.items() if k not in vector_only}
    env_id = spec.id

    def make() -> gymnasium.Env[Any, Any]:
        made: gymnasium.Env[Any, Any] = gymnasium.make(env_id, **kwargs)
        return made

    return make


class VectorSlot:
    """Answers ``vector_reset`` and ``vector_step`` requests from one
    ``VectorEnv`` (see the module's description of autoreset modes)."""

    def __init__(self, venv: VectorEnv[Any, Any, Any]) -> None:
        from gymnasium.vector import (
            AsyncVectorEnv,
            AutoresetMode,
            SyncVectorEnv,
        )

        self.venv = venv
        #: How many sub-environments the vector has.
        self.num_envs = int(venv.num_envs)
        mode = venv.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        self._maskable = isinstance(venv, (SyncVectorEnv, AsyncVectorEnv))
        self._resets_itself = (mode == AutoresetMode.SAME_STEP
                               or not self._maskable)
        if mode == AutoresetMode.DISABLED and not self._maskable:
            raise ValueError(
                "a vector with autoreset disabled must reset some "
                "sub-environments alone (options reset_mask), as "
                "SyncVectorEnv and AsyncVectorEnv do")
        same_step = mode == AutoresetMode.SAME_STEP or self._maskable
        #: The autoreset mode stated at the handshake.
        self.autoreset = "same_step" if same_step else "next_step"
        space = venv.single_action_space
        self._start = int(getattr(space, "start", 0))

    def reset(self, message: dict[str, Any]) -> dict[str, Any]:
        """The ``vector_reset_result`` of a ``vector_reset`` request."""
        seeds = _entries(message, "seeds", self.num_envs)
        mask = _entries(message, "mask", self.num_envs)
        if not all(isinstance(m, bool) for m in mask):
            raise VectorRequestError(f"bad mask {mask!r}")
        if not all(s is None or whole(s) for s in seeds):
            raise VectorRequestError(f"bad seeds {seeds!r}")
        observations, _ = self._reset(seeds, mask)
        return {
            "type": "vector_reset_result", "id": message["id"],
            "env": message.get("env", 0),
            "observations": _rows(observations),
        }

    def _reset(self, seeds: list[Any], mask: list[bool]) -> tuple[Any, Any]:
        import numpy as np

        width = self.num_envs
        if all(mask):
            first = seeds[0]
            if all(s is None for s in seeds):
                return self.venv.reset()
            if first is not None and seeds == list(
                    range(first, first + width)):
                # As Gymnasium seeds a vector: sub-environment i with seed + i.
                return self.venv.reset(seed=first)
            if self._maskable:
                return self._masked.reset(seed=seeds)
        elif self._maskable:
            return self._masked.reset(
                seed=seeds, options={"reset_mask": np.array(mask)})
        raise VectorRequestError(
            f"this {type(self.venv).__name__} cannot reset sub-environments "
            f"{[i for i in range(width) if mask[i]]} with seeds "
            f"{seeds} alone; serve a SyncVectorEnv or AsyncVectorEnv "
            "(gymnasium.make_vec(..., vectorization_mode='sync'))")

    @property
    def _masked(self) -> SyncVectorEnv:
        """The vector as a ``SyncVectorEnv`` or ``AsyncVectorEnv``, whose
        reset takes a seed per sub-environment."""
        return cast("SyncVectorEnv", self.venv)

    def step(self, message: dict[str, Any]) -> dict[str, Any]:
        """The ``vector_step_result`` of a ``vector_step`` request."""
        import numpy as np

        actions = _entries(message, "actions", self.num_envs)
        if not all(whole(a) for a in actions):
            raise VectorRequestError(f"bad actions {actions!r}")
        observations, rewards, terminated, truncated, info = self.venv.step(
            np.asarray(actions, dtype=np.int64) + self._start)
        ended = np.logical_or(terminated, truncated)
        finals: list[list[float] | None] = [None] * self.num_envs
        if self.autoreset == "same_step" and ended.any():
            if self._resets_itself:
                last = info.get("final_obs")
                if last is None:
                    raise VectorRequestError(
                        "a SAME_STEP vector's step ended an episode without "
                        "info['final_obs']")
                finals = [float32_list(last[i]) if ended[i] else None
                          for i in range(self.num_envs)]
            else:
                finals = [float32_list(observations[i]) if ended[i] else None
                          for i in range(self.num_envs)]
                # What SAME_STEP does: reset the ended sub-environments on
                # their own random streams.
                observations, _ = self.venv.reset(
                    options={"reset_mask": np.asarray(ended, dtype=np.bool_)})
        return {
            "type": "vector_step_result", "id": message["id"],
            "env": message.get("env", 0),
            "observations": _rows(observations),
            "final_observations": finals,
            "rewards": [float(r) for r in rewards],
            "terminated": [bool(t) for t in terminated],
            "truncated": [bool(t) for t in truncated],
        }

    def single_reset(self, seed: int | None) -> list[float]:
        """A vector of one answering a ``reset`` as one environment would
        (an agent with ``training.envs`` 1 sends single calls)."""
        observations, _ = self.venv.reset(seed=seed)
        return float32_list(observations[0])

    def single_step(
        self, action: int
    ) -> tuple[list[float], float, bool, bool]:
        """A vector of one answering a ``step`` as one environment would:
        the episode's last observation when it ends, whatever the vector's
        autoreset did (the server resets it next)."""
        import numpy as np

        observations, rewards, terminated, truncated, info = self.venv.step(
            np.asarray([action + self._start], dtype=np.int64))
        ended = bool(terminated[0] or truncated[0])
        last = info.get("final_obs") if ended else None
        observation = observations[0] if last is None else last[0]
        return (float32_list(observation), float(rewards[0]),
                bool(terminated[0]), bool(truncated[0]))


def _rows(observations: Any) -> list[list[float]]:
    """A vector's observations as float32 rows, one per sub-environment,
    each flattened (as :func:`float32_list` does one)."""
    import numpy as np

    batch = np.asarray(observations, dtype=np.float32)
    rows: list[list[float]] = batch.reshape(batch.shape[0], -1).tolist()
    return rows


def _entries(message: dict[str, Any], key: str, width: int) -> list[Any]:
    values = message.get(key)
    if not isinstance(values, list) or len(values) != width:
        raise VectorRequestError(
            f"{key} must be a list of {width} entries, one per "
            f"sub-environment, in {message!r}")
    return values


def whole(value: Any) -> TypeGuard[int]:
    """Whether a JSON value is a non-negative integer."""
    return (isinstance(value, int) and not isinstance(value, bool)
            and value >= 0)
