"""Serving a Gymnasium environment to a remote agent.

The server drives: over the WebSocket ``GET /v1/agents/{id}/env`` it asks for
resets and steps, and an :class:`EnvServer` answers them from a background
thread, so that the caller's thread stays free for blocking HTTP calls
(evaluate, rollout, build_policy) that the server answers by stepping the
same connection. See docs/remote-environments.md for the protocol.
"""

from __future__ import annotations

import copy
import json
import logging
import threading
import time
from collections.abc import Callable
from types import TracebackType
from typing import TYPE_CHECKING, Any, cast

from websockets.exceptions import ConnectionClosed

from ._rawws import BlockingSocket
from ._vector import VectorRequestError, VectorSlot, single_factory, whole
from .errors import ClausalError
from .spec import float32_list, is_vector, resolve_env

if TYPE_CHECKING:
    import gymnasium

    from .client import Client
    from .spec import EnvLike
    from .types import RemoteDecl, RemoteError, RemoteHello, RemoteStatus

log = logging.getLogger("clausal.env")

#: The protocol this client speaks: 2 takes a ``batch`` of calls in one frame
#: and answers it with one ``batch_result``; 3 serves a vector of
#: environments on the training slot (``vector_reset``, ``vector_step``).
PROTOCOL = 3

#: The first protocol with vector calls.
VECTOR_PROTOCOL = 3

#: Called after every step the server asks for: (slot, reward, terminated,
#: truncated); for a vector step, once per sub-environment in their order,
#: with slot 0. It runs on the EnvServer's thread.
StepCallback = Callable[[int, float, bool, bool], None]


class _ProtocolError(Exception):
    """A server request this client cannot read (logged and skipped)."""


class _Refused(Exception):
    """An ``error`` frame: the server refused one of this client's replies,
    so the request it awaits can never be answered. Ends the serving with
    :attr:`error`, the caller's :class:`ClausalError`."""

    def __init__(self, frame: dict[str, Any]) -> None:
        code = frame.get("code")
        request = frame.get("id")
        what = ("gave up waiting for the reply" if code == "timeout"
                else "refused the reply")
        about = "" if request is None else f" to request {request}"
        self.error = ClausalError(
            0, code if isinstance(code, str) else "refused",
            f"the server {what}{about}: {frame.get('message')}")
        super().__init__(self.error.message)


class EnvServer:
    """Answers a remote agent's environment requests on a background thread.

    ``env`` is a ``gymnasium.Env``, a zero-argument factory returning one,
    or a registered environment id. Slot 0 is that environment; every other
    slot the server uses (evaluations, rollouts, policy builds) gets a fresh
    copy, made by the factory, else ``gymnasium.make(env.spec)``, else
    ``copy.deepcopy(env)``.

    ``env`` may also be a ``gymnasium.vector.VectorEnv`` of K environments
    for an agent with ``training.envs`` K: slot 0 is the vector, stepped
    in lockstep, and the other slots get single copies (the vector's first
    environment function, else its spec). A vector of another width, or a
    single environment for an agent that trains on a vector, raises
    :class:`ClausalError` (``vector_mismatch``) at :meth:`start`.

    ``protocol`` is the protocol version to speak (3, the default, serves
    vectors; 2 takes the steps of side-by-side greedy episodes in one
    frame; 1 takes every request in a frame of its own).

    Use it as a context manager, or call :meth:`start` and :meth:`close`.
    An exception raised by the environment stops the server (the socket is
    closed, so the server pauses the agent) and is re-raised in the
    caller's thread by :meth:`raise_if_failed`, and on leaving the
    ``with`` block. So does an ``error`` frame, the server's refusal of a
    reply (an observation of the wrong length, a non-finite value), as a
    :class:`ClausalError` with the server's code and message: the server
    would wait for a valid reply this client cannot give until its
    timeout.
    """

    def __init__(
        self,
        client: Client,
        agent_id: str,
        env: EnvLike,
        *,
        on_step: StepCallback | None = None,
        open_timeout: float = 10.0,
        protocol: int = PROTOCOL,
    ) -> None:
        if protocol not in range(1, PROTOCOL + 1):
            raise ValueError(
                f"protocol must be 1 to {PROTOCOL}, got {protocol!r}")
        self._protocol = protocol
        self._client = client
        self.agent_id = agent_id
        self._vector: VectorSlot | None = None
        self._env: gymnasium.Env[Any, Any] | None
        if is_vector(env):
            if protocol < VECTOR_PROTOCOL:
                raise ValueError(
                    f"serving a vector needs protocol {VECTOR_PROTOCOL}")
            self._vector = VectorSlot(env)
            self._env, self._factory, self._owns_env = (
                None, single_factory(self._vector.venv), False)
        else:
            self._env, self._factory, self._owns_env = resolve_env(env)
        self._on_step = on_step
        self._open_timeout = open_timeout
        self._envs: dict[int, gymnasium.Env[Any, Any]] = {}
        self._owned: list[gymnasium.Env[Any, Any]] = []
        self._conn: BlockingSocket | None = None
        self._thread: threading.Thread | None = None
        self._first: str | bytes | None = None
        self._cond = threading.Condition()
        self._statuses: list[RemoteStatus] = []
        self._errors: list[RemoteError] = []
        self._failure: BaseException | None = None
        self._finished = False
        self._close_reason: str | None = None
        #: The server's hello frame (its ``spec`` and ``timeout_ms``).
        self.hello: RemoteHello | None = None

    # -- lifecycle ---------------------------------------------------------

    def start(self) -> RemoteHello | None:
        """Connects, waits for the server's hello and starts answering.

        Returns the hello frame (``None`` if the server's first frame was
        another). A refused connection (404 unknown agent, 409
        ``not_remote`` or ``environment_connected``, 401) or one that could
        not be made raises :class:`ClausalError`.
        """
        if self._conn is not None:
            raise RuntimeError("this EnvServer was already started")
        query = {"protocol": str(self._protocol)}
        if self._vector is not None:
            query["autoreset"] = self._vector.autoreset
        try:
            conn = BlockingSocket.open(self._client,
                                       f"/v1/agents/{self.agent_id}/env",
                                       self._open_timeout, query)
        except BaseException:
            self._close_envs()
            raise
        self._conn = conn
        try:
            first = conn.recv(timeout=self._open_timeout)
        except TimeoutError:
            conn.close()
            self._close_envs()
            raise ClausalError(
                0, "no_hello",
                f"the server sent nothing within {self._open_timeout} s of "
                "connecting the environment") from None
        except ConnectionClosed as e:
            self._close_envs()
            raise ClausalError(
                0, "environment_disconnected",
                f"the server closed the environment connection at once ({e})"
            ) from None
        message = _parse(first)
        if message is not None and message.get("type") == "hello":
            self.hello = cast("RemoteHello", message)
            mismatch = self._vector_mismatch(message)
            if mismatch is not None:
                conn.close()
                self._close_envs()
                raise ClausalError(0, "vector_mismatch", mismatch)
        else:
            self._first = first
        self._thread = threading.Thread(
            target=self._run, name=f"clausal-env-{self.agent_id}", daemon=True)
        self._thread.start()
        return self.hello

    def _vector_mismatch(self, hello: dict[str, Any]) -> str | None:
        """Why what this client serves does not fit the agent's
        ``training.envs`` (the hello's ``envs``), if it does not."""
        envs = hello.get("envs", 1)
        served = 1 if self._vector is None else self._vector.num_envs
        if envs == served:
            return None
        if self._vector is None:
            return (f"agent {self.agent_id} trains on a vector of {envs} "
                    "environments (training.envs): serve a "
                    f"gymnasium.vector.VectorEnv of {envs}, such as "
                    f"gymnasium.make_vec(env_id, num_envs={envs})")
        return (f"agent {self.agent_id} trains on {envs} environment(s) "
                f"(training.envs) and this vector has {served}")

    def close(self, timeout: float = 10.0) -> None:
        """Closes the connection and waits for the thread to end.

        Environments this server made are closed; the one the caller passed
        is not. Never raises the environment's exception: see
        :meth:`raise_if_failed`.
        """
        if self._conn is not None:
            self._conn.close()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout)
        if self._thread is None:
            self._close_envs()

    def __enter__(self) -> EnvServer:
        if self._conn is None:
            self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
        if exc is None:
            self.raise_if_failed()

    # -- state -------------------------------------------------------------

    @property
    def spec(self) -> RemoteDecl | None:
        """The declaration the server holds for this agent (from hello)."""
        if self.hello is None:
            return None
        return self.hello["spec"]

    @property
    def running(self) -> bool:
        """Whether the connection is still being served."""
        with self._cond:
            return self._thread is not None and not self._finished

    @property
    def finished(self) -> bool:
        """Whether the connection has ended (closed by either side)."""
        with self._cond:
            return self._finished

    @property
    def close_reason(self) -> str | None:
        """How the connection ended, once it has."""
        with self._cond:
            return self._close_reason

    @property
    def failure(self) -> BaseException | None:
        """What stopped the serving, if something did: the exception the
        environment raised, or a :class:`ClausalError` for a reply the
        server refused."""
        with self._cond:
            return self._failure

    @property
    def statuses(self) -> list[RemoteStatus]:
        """Every status frame received so far, oldest first."""
        with self._cond:
            return list(self._statuses)

    @property
    def errors(self) -> list[RemoteError]:
        """Every error frame received so far (frames the server refused)."""
        with self._cond:
            return list(self._errors)

    def raise_if_failed(self) -> None:
        """Raises what stopped the serving (see :attr:`failure`), if
        something did."""
        failure = self.failure
        if failure is not None:
            raise failure

    def wait(self, predicate: Callable[[], bool],
             timeout: float | None = None) -> bool:
        """Waits until ``predicate()`` holds or the connection has ended.

        ``predicate`` is checked whenever a frame changes this server's
        state (and at least every half second). Returns its last value.
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._cond:
            while True:
                if predicate():
                    return True
                if self._finished:
                    return predicate()
                left = 0.5 if deadline is None else min(
                    0.5, deadline - time.monotonic())
                if left <= 0:
                    return predicate()
                self._cond.wait(left)

    # -- the serving thread ------------------------------------------------

    def _run(self) -> None:
        conn = self._conn
        assert conn is not None
        reason = "closed"
        try:
            if self._first is not None:
                first, self._first = self._first, None
                self._handle(conn, first)
            while True:
                raw = conn.recv()
                self._handle(conn, raw)
        except ConnectionClosed as e:
            reason = _describe(e)
        except BaseException as e:  # noqa: BLE001 - re-raised by the caller
            failure: BaseException = e
            if isinstance(e, _Refused):
                # 1002: a protocol error (a reply the server cannot take).
                failure, code = e.error, 1002
                reason = str(e.error)
            else:
                code = 1011
                reason = f"the environment raised {type(e).__name__}: {e}"
            log.error("stopping the environment connection of agent %s: %s",
                      self.agent_id, reason)
            with self._cond:
                self._failure = failure
            try:
                # A close reason has at most 123 bytes.
                short = reason.encode()[:120].decode(errors="ignore")
                conn.close(code=code, reason=short)
            except Exception:  # noqa: BLE001 - closing as best we can
                pass
        finally:
            self._close_envs()
            with self._cond:
                self._finished = True
                self._close_reason = reason
                self._cond.notify_all()

    def _handle(self, conn: BlockingSocket, raw: str | bytes) -> None:
        message = _parse(raw)
        if message is None:
            log.warning("ignoring a server frame that is not a JSON "
                        "object: %.200r", raw)
            return
        kind = message.get("type")
        if kind in ("reset", "step", "vector_reset", "vector_step"):
            result = self._answer(message)
            if result is not None:
                self._send(conn, result)
                self._stepped([result])
        elif kind == "batch":
            self._answer_batch(conn, message)
        elif kind == "status":
            with self._cond:
                self._statuses.append(cast("RemoteStatus", message))
                self._cond.notify_all()
            log.debug("agent %s is %s", self.agent_id,
                      message.get("status"))
        elif kind == "error":
            with self._cond:
                self._errors.append(cast("RemoteError", message))
                self._cond.notify_all()
            raise _Refused(message)
        elif kind == "hello":
            self.hello = cast("RemoteHello", message)
        else:
            log.debug("ignoring a server frame of type %r", kind)

    def _answer(self, message: dict[str, Any]) -> dict[str, Any] | None:
        """The result frame of a ``reset``, ``step``, ``vector_reset`` or
        ``vector_step`` request (``None`` for one this client cannot read,
        which is logged and skipped)."""
        answers: dict[str, Callable[[dict[str, Any]], dict[str, Any]]] = {
            "reset": self._reset, "step": self._step,
            "vector_reset": self._vector_call,
            "vector_step": self._vector_call,
        }
        answer = answers.get(str(message.get("type")))
        try:
            if answer is None:
                raise _ProtocolError(
                    f"a request is a reset or a step, not {message!r}")
            return answer(message)
        except _ProtocolError as e:
            log.warning("ignoring a server request: %s", e)
            return None

    def _vector_call(self, message: dict[str, Any]) -> dict[str, Any]:
        """The answer of the vector on slot 0 to a vector request."""
        _request_id(message)
        if self._vector is None or message.get("env", 0) != 0:
            raise _ProtocolError(
                f"a vector request for a client serving no vector there: "
                f"{message!r}")
        try:
            if message["type"] == "vector_reset":
                return self._vector.reset(message)
            return self._vector.step(message)
        except VectorRequestError as e:
            raise _ProtocolError(str(e)) from None

    def _stepped(self, results: list[dict[str, Any]]) -> None:
        """Reports the steps among ``results`` to ``on_step``, once they
        are sent (so the server goes on meanwhile)."""
        if self._on_step is None:
            return
        for result in results:
            if result["type"] == "step_result":
                self._on_step(result["env"], result["reward"],
                              result["terminated"], result["truncated"])
            elif result["type"] == "vector_step_result":
                for step in zip(result["rewards"], result["terminated"],
                                result["truncated"]):
                    self._on_step(result["env"], *step)

    def _answer_batch(self, conn: BlockingSocket,
                      message: dict[str, Any]) -> None:
        """Answers a protocol 2 ``batch`` with one ``batch_result``."""
        calls = message.get("calls")
        if not isinstance(calls, list):
            log.warning("ignoring a batch without a list of calls: %.200r",
                        message)
            return
        answered = [result for call in calls if isinstance(call, dict)
                    and (result := self._answer(call)) is not None]
        if answered:
            self._send(conn, {"type": "batch_result", "results": answered})
            self._stepped(answered)

    def _slot(
        self, message: dict[str, Any]
    ) -> tuple[int, gymnasium.Env[Any, Any]]:
        slot = message.get("env")
        if not whole(slot):
            raise _ProtocolError(f"bad env slot {slot!r} in {message!r}")
        env = self._envs.get(slot)
        if env is None:
            env = (self._env if slot == 0 and self._env is not None
                   else self._fresh())
            self._envs[slot] = env
        return slot, env

    def _fresh(self) -> gymnasium.Env[Any, Any]:
        env: gymnasium.Env[Any, Any] | None = None
        original = self._env
        if self._factory is not None:
            env = self._factory()
        elif original is None:
            raise ValueError(
                "the server steps one environment at a time here (a greedy "
                "evaluation) and this vector has neither env_fns nor a spec "
                "to make a single copy from")
        elif original.spec is not None:
            import gymnasium

            spec = original.spec
            try:
                env = gymnasium.make(spec)
            except Exception as e:  # noqa: BLE001 - fall back to a copy
                # A wrapper that keeps no record of its arguments cannot
                # be remade from the spec.
                log.debug("cannot make %s from its spec (%s); copying it",
                          spec.id, e)
        if env is None:
            assert original is not None  # else refused above
            env = copy.deepcopy(original)
        self._owned.append(env)
        return env

    def _one_of_vector(self, message: dict[str, Any]) -> VectorSlot | None:
        """The vector that answers a single call on slot 0 as one
        environment: a vector of one, for an agent that trains on one."""
        if message.get("env") != 0 or self._vector is None:
            return None
        if self._vector.num_envs != 1:
            raise _ProtocolError(
                f"slot 0 is a vector, stepped by vector requests: {message!r}")
        return self._vector

    def _reset(self, message: dict[str, Any]) -> dict[str, Any]:
        request = _request_id(message)
        seed = message.get("seed")
        if seed is not None and not whole(seed):
            raise _ProtocolError(f"bad seed {seed!r} in {message!r}")
        vector = self._one_of_vector(message)
        if vector is not None:
            return {"type": "reset_result", "id": request, "env": 0,
                    "observation": vector.single_reset(seed)}
        slot, env = self._slot(message)
        observation, _info = env.reset(seed=seed)
        return {
            "type": "reset_result", "id": request, "env": slot,
            "observation": float32_list(observation),
        }

    def _step(self, message: dict[str, Any]) -> dict[str, Any]:
        request = _request_id(message)
        action = message.get("action")
        if not whole(action):
            raise _ProtocolError(f"bad action {action!r} in {message!r}")
        vector = self._one_of_vector(message)
        if vector is not None:
            obs, gain, ended, cut = vector.single_step(action)
            return {
                "type": "step_result", "id": request, "env": 0,
                "observation": obs, "reward": gain,
                "terminated": ended, "truncated": cut,
            }
        slot, env = self._slot(message)
        # The server numbers actions from 0; a Discrete space may start
        # elsewhere.
        start = getattr(env.action_space, "start", 0)
        observation, reward, terminated, truncated, _info = env.step(
            int(start) + action)
        return {
            "type": "step_result", "id": request, "env": slot,
            "observation": float32_list(observation), "reward": float(reward),
            "terminated": bool(terminated), "truncated": bool(truncated),
        }

    @staticmethod
    def _send(conn: BlockingSocket, frame: dict[str, Any]) -> None:
        try:
            text = json.dumps(frame, allow_nan=False)
        except ValueError:
            raise ValueError(
                f"the environment returned a non-finite value in {frame!r}"
            ) from None
        conn.send(text)

    def _close_envs(self) -> None:
        owned, self._owned = self._owned, []
        if self._owns_env and self._env is not None:
            owned.append(self._env)
            self._owns_env = False
        for env in owned:
            try:
                env.close()
            except Exception as e:  # noqa: BLE001 - closing as best we can
                log.debug("closing an environment failed: %s", e)


def _parse(raw: str | bytes) -> dict[str, Any] | None:
    try:
        message = json.loads(raw)
    except ValueError:
        return None
    return message if isinstance(message, dict) else None


def _request_id(message: dict[str, Any]) -> Any:
    if "id" not in message:
        raise _ProtocolError(f"no id in {message!r}")
    return message["id"]


def _describe(e: ConnectionClosed) -> str:
    """Who closed the connection, with the code and reason they gave.

    The side that sent the first close frame closed it: when both frames
    went, the peer's echo of our close does not make the server the closer.
    """
    we_closed = e.sent is not None and (e.rcvd is None
                                        or e.rcvd_then_sent is False)
    side, frame = ("client", e.sent) if we_closed else ("server", e.rcvd)
    if frame is None:
        return "the connection was lost"
    text = f"closed by the {side} with code {frame.code}"
    return f"{text}: {frame.reason}" if frame.reason else text
