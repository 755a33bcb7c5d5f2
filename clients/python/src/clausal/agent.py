"""One agent on a Clausal server."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal, TypeVar, cast, overload

from ._progress import progress_bar
from .envserver import EnvServer
from .errors import ClausalError
from .events import EventStream
from .spec import float32_list

if TYPE_CHECKING:
    from .client import Client
    from .spec import EnvLike
    from .types import (
        ActResponse,
        AgentInfo,
        ClauseReport,
        CompactDecision,
        CompactPolicy,
        Decision,
        Episode,
        Evaluation,
        EvaluationResult,
        ExportFile,
        Rollout,
        Status,
        Verification,
    )

#: Statuses of an agent whose training request is under way.
ACTIVE = frozenset({"queued", "training"})

#: Longest time between two looks at the agent while a job runs.
POLL_S = 5.0

#: The policy a call uses: the one the agent serves, its machine or its
#: compact policy.
PolicyChoice = Literal["served", "full", "compact"]

T = TypeVar("T")


class Agent:
    """An agent: its JSON (:attr:`info`) and everything it can be asked.

    Get one from :meth:`Client.create_agent`, :meth:`Client.agent` or
    :meth:`Client.agents`. Methods that take an ``env`` serve it (an
    :class:`EnvServer` on a background thread) for the length of the call;
    a remote agent needs that to train, evaluate, roll out or build a
    policy. ``env`` is a ``gymnasium.Env``, a zero-argument factory or a
    registered id. Every answer is typed (see :mod:`clausal.types`).
    """

    def __init__(self, client: Client, info: AgentInfo) -> None:
        self.client = client
        self.id: str = info["id"]
        self._info = info

    def __repr__(self) -> str:
        return f"Agent({self.id!r}, status={self.status!r})"

    @property
    def info(self) -> AgentInfo:
        """The agent's JSON as last received (see :meth:`refresh`)."""
        return self._info

    @property
    def status(self) -> Status | None:
        """The status as last received."""
        return self._info.get("status")

    def _path(self, tail: str = "") -> str:
        return f"/v1/agents/{self.id}{tail}"

    def _update(self, body: Any) -> Any:
        if isinstance(body, dict) and body.get("id") == self.id:
            self._info = cast("AgentInfo", body)
        return body

    def refresh(self) -> AgentInfo:
        """``GET /v1/agents/{id}``: configuration, status and progress."""
        body: AgentInfo = self._update(
            self.client.request("GET", self._path()))
        return body

    def wait(self, timeout: float | None = None,
             interval: float = 0.25) -> AgentInfo:
        """Polls until the agent is neither queued nor training.

        Returns its JSON; raises :class:`TimeoutError` after ``timeout``
        seconds. Useful after :meth:`train` without an env (an embedded
        environment trains on the server on its own).
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            info = self.refresh()
            if info["status"] not in ACTIVE:
                return info
            if deadline is not None and time.monotonic() >= deadline:
                raise TimeoutError(
                    f"agent {self.id} still {info['status']} "
                    f"after {timeout} s")
            time.sleep(interval)

    # -- serving an environment --------------------------------------------

    def connect(self, env: EnvLike, **options: Any) -> EnvServer:
        """An :class:`EnvServer` for this agent, connected and serving.

        Use it as a context manager. ``options`` go to :class:`EnvServer`.
        """
        server = EnvServer(self.client, self.id, env, **options)
        server.start()
        return server

    def _with_env(self, env: EnvLike | None, call: Callable[[], T]) -> T:
        if env is None:
            return call()
        server = self.connect(env)
        try:
            try:
                result = call()
            except ClausalError as e:
                # The server's refusal may stem from the environment's failure.
                failure = server.failure
                if failure is not None:
                    raise failure from e
                raise
        finally:
            server.close()
        server.raise_if_failed()
        return result

    def _serve_job(self, env: EnvLike, start: Callable[[], Any],
                   total: int | None, unit: str,
                   progress: bool | None) -> AgentInfo:
        """Serves ``env`` while ``start()`` launches a job, until it ends;
        returns the agent's JSON if it finished, else raises."""
        bar = progress_bar(progress, total, unit, self.id)
        # The return of each sub-environment's episode under way: a vector
        # step reports every sub-environment once, in order.
        returns: list[float] = [0.0]
        counts = {"episodes": 0, "steps": 0}

        def on_step(slot: int, reward: float, terminated: bool,
                    truncated: bool) -> None:
            if slot != 0 or bar is None:
                return
            lane = counts["steps"] % len(returns)
            counts["steps"] += 1
            returns[lane] += reward
            if unit == "step":
                bar.update(1)
            if terminated or truncated:
                counts["episodes"] += 1
                bar.set_postfix(episodes=counts["episodes"],
                                last_return=f"{returns[lane]:g}",
                                refresh=False)
                returns[lane] = 0.0
                if unit == "episode":
                    bar.update(1)

        server = self.connect(env, on_step=on_step)
        hello = server.hello
        returns[:] = [0.0] * max(1, hello.get("envs", 1) if hello else 1)
        try:
            seen = len(server.statuses)
            try:
                self._update(start())
            except ClausalError as e:
                failure = server.failure
                if failure is not None:
                    raise failure from e
                raise
            self._until_job_ends(server, seen)
        finally:
            server.close()
            if bar is not None:
                bar.close()
        server.raise_if_failed()
        return _finished(self.refresh())

    def _until_job_ends(self, server: EnvServer, seen: int) -> None:
        """Waits for a status frame (confirmed by the agent's JSON) that says
        the job has ended, or for the connection to end."""
        last_look = time.monotonic()
        while True:
            server.wait(lambda: len(server.statuses) > seen, timeout=POLL_S)
            server.raise_if_failed()
            statuses = server.statuses
            ended = any(s["status"] not in ACTIVE for s in statuses[seen:])
            seen = len(statuses)
            stale = time.monotonic() - last_look >= POLL_S
            if ended or server.finished or stale:
                # A status frame can predate the request; the agent's JSON,
                # read after the request was accepted, cannot.
                last_look = time.monotonic()
                info = self.refresh()
                if info["status"] not in ACTIVE:
                    return
                if server.finished:
                    server.raise_if_failed()
                    raise ClausalError(
                        0, "environment_disconnected",
                        "the environment connection ended "
                        f"({server.close_reason}) while agent {self.id} "
                        f"was {info['status']}")

    def _check_served(self, call: str) -> None:
        """Raises :class:`ClausalError` (``no_environment``) for a remote
        agent that no client serves, before a job is asked of it.

        An embedded agent (JSON without ``remote``) needs no look; a remote
        one is read afresh, since a client may have connected since.
        """
        if "env" in self._info and "remote" not in self._info:
            return
        remote = self.refresh().get("remote")
        if remote is not None and not remote["connected"]:
            raise ClausalError(
                0, "no_environment",
                f"agent {self.id} has a remote environment and no client "
                f"is connected to step it: pass the environment, "
                f"agent.{call}")

    # -- training ------------------------------------------------------------

    def train(
        self,
        env: EnvLike | None = None,
        steps: int | None = None,
        episodes: int | None = None,
        eval_every: int | None = None,
        eval_episodes: int | None = None,
        progress: bool | None = None,
    ) -> AgentInfo:
        """``POST …/train``: this many more steps or episodes (exactly one).

        With ``env``, serves it until the job ends and returns the agent's
        JSON, once its status is ``finished`` (also when it stopped early,
        solved); a job that ends otherwise (paused, say because the
        environment connection was lost, stopped or failed) raises
        :class:`ClausalError` with code ``job_paused``, ``job_stopped`` or
        ``job_failed``, the server's ``reason_code`` and its reason as the
        message. A progress bar is drawn when stderr is a terminal or in a
        Jupyter kernel (``progress=None``), always with ``progress=True``,
        never with ``False``.

        Without ``env``, returns the accepted agent at once (see
        :meth:`wait`); a remote agent then needs a client connected
        elsewhere (another process, or :meth:`connect`), else
        :class:`ClausalError` (``no_environment``) is raised before the
        request is sent. ``eval_every`` is in episodes.
        """
        if (steps is None) == (episodes is None):
            raise ValueError("give steps or episodes, not both or neither")
        body: dict[str, Any] = (
            {"steps": steps} if steps is not None else {"episodes": episodes})
        if eval_every is not None:
            body["eval_every"] = eval_every
        if eval_episodes is not None:
            body["eval_episodes"] = eval_episodes

        def start() -> Any:
            return self.client.request("POST", self._path("/train"), json=body)

        if env is None:
            budget = "steps" if steps is not None else "episodes"
            self._check_served(f"train(env, {budget}=...)")
            accepted: AgentInfo = self._update(start())
            return accepted
        return self._serve_job(
            env, start, steps if steps is not None else episodes,
            "step" if steps is not None else "episode", progress)

    def pause(self) -> AgentInfo:
        """``POST …/pause``: pause at the next step boundary."""
        body: AgentInfo = self._update(
            self.client.request("POST", self._path("/pause")))
        return body

    def resume(self, env: EnvLike | None = None,
               progress: bool | None = None) -> AgentInfo:
        """``POST …/resume``: resume a paused agent.

        With ``env``, serves it until the job ends, as :meth:`train` does
        (returning the agent's JSON once it finished, raising
        :class:`ClausalError` otherwise). Without, returns the accepted
        agent at once; a remote agent then needs a client connected
        elsewhere (else :class:`ClausalError`, ``no_environment``).
        """
        def start() -> Any:
            return self.client.request("POST", self._path("/resume"))

        if env is None:
            self._check_served("resume(env)")
            accepted: AgentInfo = self._update(start())
            return accepted
        return self._serve_job(env, start, None, "step", progress)

    def stop(self) -> AgentInfo:
        """``POST …/stop``: stop a queued, training or paused agent."""
        body: AgentInfo = self._update(
            self.client.request("POST", self._path("/stop")))
        return body

    def delete(self) -> None:
        """``DELETE /v1/agents/{id}``: stop it if training and remove it."""
        self.client.request("DELETE", self._path())

    # -- history -------------------------------------------------------------

    def episodes(self) -> list[Episode]:
        """Every training episode, oldest first (all pages)."""
        return list(self.client.pages(self._path("/episodes")))

    def evaluations(self) -> list[Evaluation]:
        """Every evaluation made during training, oldest first (all pages)."""
        return list(self.client.pages(self._path("/evaluations")))

    def events(self, timeout: float | None = None) -> EventStream:
        """This agent's events (WebSocket ``…/stream``), typed
        :data:`clausal.types.Event` dicts.

        The connection opens at once; iterate in a ``with`` block or call
        ``close()``. See :class:`EventStream`.
        """
        return EventStream(self.client, self._path("/stream"), timeout)

    # -- using the policy ----------------------------------------------------

    def evaluate(
        self,
        env: EnvLike | None = None,
        episodes: int = 100,
        seed: int | None = None,
        policy: PolicyChoice = "served",
    ) -> EvaluationResult:
        """``POST …/evaluate``: greedy episodes of the policy the agent serves
        (``served``), of its machine (``full``) or of its compact policy
        (``compact``), with every episode's return."""
        body: dict[str, Any] = {"episodes": episodes, "policy": policy}
        if seed is not None:
            body["seed"] = seed
        result: EvaluationResult = self._with_env(
            env, lambda: self.client.request(
                "POST", self._path("/evaluate"), json=body))
        return result

    @overload
    def act(self, observation: Sequence[float] | Any, explain: bool = ...,
            explain_top: int | None = ..., *,
            policy: Literal["full"]) -> Decision: ...

    @overload
    def act(self, observation: Sequence[float] | Any, explain: bool = ...,
            explain_top: int | None = ..., *,
            policy: Literal["compact"]) -> CompactDecision: ...

    @overload
    def act(self, observation: Sequence[float] | Any, explain: bool = ...,
            explain_top: int | None = ...,
            policy: PolicyChoice | None = ...) -> ActResponse: ...

    def act(
        self,
        observation: Sequence[float] | Any,
        explain: bool = False,
        explain_top: int | None = None,
        policy: PolicyChoice | None = None,
    ) -> ActResponse:
        """``POST …/act``: the greedy action of the policy the agent serves
        (its machine: a :class:`~clausal.types.Decision` with every Q-value
        and, with ``explain``, the clauses behind them; its compact policy:
        a :class:`~clausal.types.CompactDecision` with the rules that
        fired; ``["policy"]`` tells which). ``policy="full"`` or
        ``policy="compact"`` asks for one of the two."""
        body: dict[str, Any] = {"observation": float32_list(observation),
                                "explain": explain}
        if explain_top is not None:
            body["explain_top"] = explain_top
        if policy is not None:
            body["policy"] = policy
        decision: ActResponse = self.client.request(
            "POST", self._path("/act"), json=body)
        return decision

    def rollout(self, env: EnvLike | None = None,
                seed: int | None = None) -> Rollout:
        """``GET …/rollout``: one greedy episode's frames (the agent's eval
        seed unless ``seed`` is given)."""
        result: Rollout = self._with_env(
            env, lambda: self.client.request(
                "GET", self._path("/rollout"), params={"seed": seed}))
        return result

    def clauses(self, action: int | str | None = None,
                limit: int | None = None,
                sort: Literal["weight", "fired"] | None = None
                ) -> ClauseReport:
        """``GET …/clauses``: clause summaries per action, and literal
        importance."""
        report: ClauseReport = self.client.request(
            "GET", self._path("/clauses"),
            params={"action": action, "limit": limit, "sort": sort})
        return report

    def build_policy(self, env: EnvLike | None = None,
                     **options: Any) -> CompactPolicy:
        """``POST …/policy``: distil a compact rule policy.

        ``options``: ``max_rules_per_action``, ``max_conditions``,
        ``min_interval_share``, ``seed``.
        """
        result: CompactPolicy = self._with_env(
            env, lambda: self.client.request(
                "POST", self._path("/policy"), json=options))
        return result

    def prune(self, max_clauses: int, seed: int | None = None,
              name: str | None = None, fine_tune_steps: int | None = None,
              env: EnvLike | None = None) -> Agent:
        """``POST …/prune``: a new agent, derived from this one, whose
        machines keep at most ``max_clauses`` clauses in all, re-weighted to
        act as this one does (its ``info["pruning"]``, a
        :class:`~clausal.types.PruneReport`, says how well);
        ``fine_tune_steps`` starts a training job on it at once."""
        body: dict[str, Any] = {"max_clauses": max_clauses}
        if seed is not None:
            body["seed"] = seed
        if name is not None:
            body["name"] = name
        if fine_tune_steps is not None:
            body["fine_tune_steps"] = fine_tune_steps
        info: AgentInfo = self._with_env(
            env, lambda: self.client.request(
                "POST", self._path("/prune"), json=body))
        return Agent(self.client, info)

    @overload
    def policy(self, format: Literal["json"] = ...) -> CompactPolicy: ...

    @overload
    def policy(self, format: Literal["c", "python", "rust"]) -> str: ...

    @overload
    def policy(self, format: str) -> CompactPolicy | str: ...

    def policy(self, format: str = "json") -> CompactPolicy | str:
        """``GET …/policy``: the compact policy as JSON (a
        :class:`~clausal.types.CompactPolicy`), or as source code (a string)
        with ``format="c"``, ``"python"`` or ``"rust"``
        (:meth:`export_policy` with ``policy="compact"``)."""
        answer: CompactPolicy | str = self.client.request(
            "GET", self._path("/policy"), params={"format": format})
        return answer

    def export_policy(self, format: Literal["c", "rust", "python"] = "c",
                      policy: PolicyChoice = "served") -> str:
        """``GET …/policy/export``: the policy as one dependency-free
        source file that decides exactly as the server does: C99
        (``clausal_act``, ``clausal_q``), ``no_std`` Rust or Python."""
        source: str = self.client.request(
            "GET", self._path("/policy/export"),
            params={"format": format, "policy": policy})
        return source

    def verify(self, region: Mapping[str, Sequence[float | None]]
               | None = None, *, never: Sequence[str | int] | None = None,
               always: str | int | None = None,
               q_margin_at_least: float | None = None,
               policy: PolicyChoice = "served",
               max_cells: int | None = None) -> Verification:
        """``POST …/verify``: whether a property holds on every observation
        in ``region`` (feature name → ``(low, high)``, ``None`` for an open
        end; features not named are unbounded), checked exactly cell by
        cell. Give one property: ``never`` (actions never taken),
        ``always`` (the action always taken) or ``q_margin_at_least``
        (machines: the greedy action's lead). A failing answer carries a
        counterexample that :meth:`act` reproduces."""
        named = {"never": list(never) if never is not None else None,
                 "always": always, "q_margin_at_least": q_margin_at_least}
        body: dict[str, Any] = {
            "region": {name: list(bounds)
                       for name, bounds in (region or {}).items()},
            "property": {k: v for k, v in named.items() if v is not None},
            "policy": policy,
        }
        if max_cells is not None:
            body["max_cells"] = max_cells
        answer: Verification = self.client.request(
            "POST", self._path("/verify"), json=body)
        return answer

    def policy_map_svg(self, x: str | None = None, y: str | None = None,
                       policy: PolicyChoice = "served",
                       resolution: int | None = None,
                       seed: int | None = None,
                       env: EnvLike | None = None) -> str:
        """``GET …/policy-map.svg``: the action the policy chooses over two
        features (by default the two it is most sensitive to), with a
        greedy episode drawn over it, as SVG text (save it, or show it in a
        notebook with ``IPython.display.SVG``)."""
        svg: str = self._with_env(env, lambda: self.client.request(
            "GET", self._path("/policy-map.svg"),
            params={"x": x, "y": y, "policy": policy,
                    "resolution": resolution, "seed": seed}))
        return svg

    def export(self) -> ExportFile:
        """``GET …/export``: the self-contained export file, parsed."""
        body = self.client.request("GET", self._path("/export"))
        if isinstance(body, str):  # served as an attachment, whatever its type
            body = json.loads(body)
        export: ExportFile = body
        return export


def _finished(info: AgentInfo) -> AgentInfo:
    """``info`` of an agent whose job finished; else raises the job's end as
    a :class:`ClausalError` (``job_paused``, ``job_stopped``, ...) with the
    server's reason and reason code."""
    status = info["status"]
    if status == "finished":
        return info
    reason = info.get("reason")
    if reason:
        message = f"agent {info['id']} is {status}: {reason}"
    else:
        message = f"agent {info['id']} was {status} before its job ended"
    if status == "paused":
        message += "; agent.resume(env) goes on"
    raise ClausalError(0, f"job_{status}", message, info.get("reason_code"))
