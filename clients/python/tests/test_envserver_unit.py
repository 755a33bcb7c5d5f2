"""EnvServer and Agent.train against a scripted fake (no Clausal server).

The fake speaks the environment protocol over a real WebSocket; the HTTP
side is an httpx mock transport. They check the client's half of the
protocol: replies, slots, seeds, ignored frames, failures and refusals.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Callable, Iterator
from http import HTTPStatus
from typing import Any

import gymnasium
import httpx
import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.frames import Close
from websockets.http11 import Request, Response
from websockets.sync.server import Server, ServerConnection, serve

import clausal
from clausal.envserver import _describe

Script = Callable[[ServerConnection], None]


class Fake:
    """A WebSocket server running ``script`` on each connection."""

    def __init__(
        self, script: Script, refuse: tuple[int, str] | None = None
    ) -> None:
        self.script = script
        self.refuse = refuse
        self.paths: list[str] = []
        self.headers: list[dict[str, str]] = []
        self.errors: list[BaseException] = []
        self.done = threading.Event()
        self.server: Server = serve(
            self._handle, "127.0.0.1", 0, process_request=self._process
        )
        self.thread = threading.Thread(
            target=self.server.serve_forever, daemon=True
        )
        self.thread.start()
        self.url = f"http://127.0.0.1:{self.server.socket.getsockname()[1]}"

    def _process(
        self, connection: ServerConnection, request: Request
    ) -> Response | None:
        self.paths.append(request.path)
        self.headers.append(dict(request.headers.raw_items()))
        if self.refuse is not None:
            status, code = self.refuse
            body = json.dumps(
                {"error": {"code": code, "message": f"refused: {code}"}}
            )
            return connection.respond(HTTPStatus(status), body)
        return None

    def _handle(self, connection: ServerConnection) -> None:
        try:
            self.script(connection)
        except BaseException as e:  # noqa: BLE001 - reported by the test
            self.errors.append(e)
        finally:
            self.done.set()

    def close(self) -> None:
        self.server.shutdown()
        self.thread.join(5)


@pytest.fixture
def fakes() -> Iterator[list[Fake]]:
    made: list[Fake] = []
    yield made
    for fake in made:
        fake.close()


def hello(connection: ServerConnection) -> None:
    connection.send(
        json.dumps(
            {
                "type": "hello",
                "agent": "a1",
                "spec": {"actions": ["0", "1"]},
                "timeout_ms": 30000,
            }
        )
    )


def ask(connection: ServerConnection, frame: dict[str, Any]) -> dict[str, Any]:
    connection.send(json.dumps(frame))
    answer: dict[str, Any] = json.loads(connection.recv(timeout=10))
    return answer


def until_closed(connection: ServerConnection) -> None:
    """Waits (at most 10 s) for the client to close the connection."""
    try:
        connection.recv(timeout=10)
    except ConnectionClosed:
        pass


def floats(observation: Any) -> list[float]:
    values: list[float] = np.asarray(observation, dtype=np.float32).tolist()
    return values


def test_protocol(fakes: list[Fake], caplog: pytest.LogCaptureFixture) -> None:
    seen: dict[str, Any] = {}

    def script(c: ServerConnection) -> None:
        hello(c)
        seen["reset0"] = ask(
            c, {"type": "reset", "id": 1, "env": 0, "seed": 5}
        )
        seen["step0"] = ask(
            c, {"type": "step", "id": 2, "env": 0, "action": 1}
        )
        c.send(json.dumps({"type": "something_new", "id": 99}))
        c.send("not json")
        seen["reset1"] = ask(
            c, {"type": "reset", "id": 3, "env": 1, "seed": 5}
        )
        seen["reset0b"] = ask(
            c, {"type": "reset", "id": 4, "env": 0, "seed": None}
        )
        c.send(
            json.dumps(
                {
                    "type": "status",
                    "status": "finished",
                    "reason": None,
                    "episodes": 1,
                    "steps": 1,
                }
            )
        )
        until_closed(c)

    fake = Fake(script)
    fakes.append(fake)
    env = gymnasium.make("CartPole-v1")
    client = clausal.Client(fake.url, "tok")
    with caplog.at_level(logging.WARNING, logger="clausal.env"):
        with clausal.EnvServer(client, "a1", env) as server:
            assert server.hello is not None and server.spec == {
                "actions": ["0", "1"]
            }
            assert server.wait(lambda: bool(server.statuses), timeout=10)
    fake.done.wait(10)
    assert not fake.errors, fake.errors
    assert fake.paths == ["/v1/agents/a1/env?protocol=3"]
    assert fake.headers[0]["Authorization"] == "Bearer tok"

    reference = gymnasium.make("CartPole-v1")
    first, _ = reference.reset(seed=5)
    after, reward, terminated, truncated, _ = reference.step(1)
    second, _ = reference.reset()
    assert seen["reset0"] == {
        "type": "reset_result",
        "id": 1,
        "env": 0,
        "observation": floats(first),
    }
    assert seen["step0"] == {
        "type": "step_result",
        "id": 2,
        "env": 0,
        "observation": floats(after),
        "reward": 1.0,
        "terminated": False,
        "truncated": False,
    }
    # Slot 1 is a fresh environment; slot 0 without a seed continues its
    # random stream.
    assert seen["reset1"]["observation"] == floats(first)
    assert seen["reset0b"]["observation"] == floats(second)
    assert any("not a JSON object" in r.getMessage() for r in caplog.records)
    assert server.statuses[0]["status"] == "finished"
    assert server.errors == [] and server.failure is None


def test_a_batch_gets_one_batch_result_in_order(fakes: list[Fake]) -> None:
    seen: dict[str, Any] = {}
    answered = threading.Event()

    def script(c: ServerConnection) -> None:
        hello(c)
        seen["resets"] = ask(c, {"type": "batch", "calls": [
            {"type": "reset", "id": 1, "env": 2, "seed": 7},
            {"type": "reset", "id": 2, "env": 3, "seed": 8},
        ]})
        seen["steps"] = ask(c, {"type": "batch", "calls": [
            {"type": "step", "id": 3, "env": 3, "action": 0},
            {"type": "step", "id": 4, "env": 2, "action": 1},
            {"type": "teleport", "id": 5, "env": 2},
        ]})
        answered.set()
        until_closed(c)

    fake = Fake(script)
    fakes.append(fake)
    stepped: list[tuple[int, float, bool, bool]] = []
    with clausal.EnvServer(clausal.Client(fake.url), "a1", "CartPole-v1",
                           on_step=lambda *step: stepped.append(step)):
        assert answered.wait(10)
    fake.done.wait(10)
    assert not fake.errors, fake.errors

    def reference(seed: int, action: int) -> tuple[list[float], list[float]]:
        env = gymnasium.make("CartPole-v1")
        first, _ = env.reset(seed=seed)
        after = env.step(action)[0]
        return floats(first), floats(after)

    (reset7, step7), (reset8, step8) = reference(7, 1), reference(8, 0)
    assert seen["resets"] == {"type": "batch_result", "results": [
        {"type": "reset_result", "id": 1, "env": 2, "observation": reset7},
        {"type": "reset_result", "id": 2, "env": 3, "observation": reset8},
    ]}
    results = seen["steps"]["results"]
    # The call this client cannot read is skipped; the others are answered
    # in the batch's order.
    assert [(r["id"], r["env"]) for r in results] == [(3, 3), (4, 2)]
    assert results[0]["observation"] == step8
    assert results[1]["observation"] == step7
    # Each step of the batch is reported, slot by slot, once it was sent.
    assert stepped == [(3, 1.0, False, False), (2, 1.0, False, False)]


def test_factory_makes_the_slots(fakes: list[Fake]) -> None:
    made: list[Any] = []

    def factory() -> Any:
        env = gymnasium.make("MountainCar-v0")
        made.append(env)
        return env

    def script(c: ServerConnection) -> None:
        hello(c)
        for slot in (0, 1, 2, 1):
            ask(c, {"type": "reset", "id": slot + 10, "env": slot, "seed": 1})
        until_closed(c)

    fake = Fake(script)
    fakes.append(fake)
    server = clausal.EnvServer(clausal.Client(fake.url), "a1", factory)
    server.start()
    assert server.wait(lambda: len(made) == 3, timeout=10)
    server.close()
    assert not server.running and server.failure is None


def test_close_while_answering_is_a_clean_stop(fakes: list[Fake]) -> None:
    """A reply the environment finishes after close() is dropped.

    The environment closes the server in the middle of a reset (as a
    caller's close() can land while a step is being computed): the reply
    cannot be sent, and that is the connection ending, not a failure.
    """
    holder: dict[str, clausal.EnvServer] = {}

    class ClosesOnReset(gymnasium.Wrapper[Any, Any, Any, Any]):
        def reset(self, **kwargs: Any) -> Any:
            holder["server"].close()
            return self.env.reset(**kwargs)

    def script(c: ServerConnection) -> None:
        hello(c)
        c.send(json.dumps({"type": "reset", "id": 1, "env": 0, "seed": 1}))
        until_closed(c)

    fake = Fake(script)
    fakes.append(fake)
    server = clausal.EnvServer(
        clausal.Client(fake.url), "a1",
        ClosesOnReset(gymnasium.make("CartPole-v1")))
    holder["server"] = server
    server.start()
    assert server.wait(lambda: False, timeout=10) is False
    assert server.finished and server.failure is None
    assert server.close_reason is not None
    assert server.close_reason.startswith("closed by the client")
    server.raise_if_failed()


def test_the_close_reason_names_who_sent_the_first_close_frame() -> None:
    """The peer's echo of our close frame does not make it the closer."""
    ours, theirs = Close(1000, ""), Close(1001, "going away")
    assert _describe(ConnectionClosed(ours, ours, False)) == (
        "closed by the client with code 1000")
    assert _describe(ConnectionClosed(theirs, theirs, True)) == (
        "closed by the server with code 1001: going away")
    assert _describe(ConnectionClosed(theirs, None)) == (
        "closed by the server with code 1001: going away")
    assert _describe(ConnectionClosed(None, ours)) == (
        "closed by the client with code 1000")
    assert _describe(ConnectionClosed(None, None)) == (
        "the connection was lost")


def test_environment_failure_is_raised_in_the_caller(
    fakes: list[Fake],
) -> None:
    closed: dict[str, Any] = {}

    class Broken(gymnasium.Wrapper[Any, Any, Any, Any]):
        def step(self, action: Any) -> Any:
            raise RuntimeError("simulator crashed")

    def script(c: ServerConnection) -> None:
        hello(c)
        ask(c, {"type": "reset", "id": 1, "env": 0, "seed": 1})
        c.send(json.dumps({"type": "step", "id": 2, "env": 0, "action": 0}))
        try:
            c.recv(timeout=10)
        except Exception as e:  # noqa: BLE001 - the close is what we expect
            closed["code"] = getattr(getattr(e, "rcvd", None), "code", None)

    fake = Fake(script)
    fakes.append(fake)
    with pytest.raises(RuntimeError, match="simulator crashed"):
        with clausal.EnvServer(
            clausal.Client(fake.url),
            "a1",
            Broken(gymnasium.make("CartPole-v1")),
        ) as server:
            server.wait(lambda: False, timeout=10)
    fake.done.wait(10)
    assert closed["code"] == 1011


def test_refusal_raises_clausal_error(fakes: list[Fake]) -> None:
    fake = Fake(hello, refuse=(409, "environment_connected"))
    fakes.append(fake)
    with pytest.raises(clausal.ClausalError) as raised:
        clausal.EnvServer(
            clausal.Client(fake.url), "a1", "CartPole-v1"
        ).start()
    assert (raised.value.status, raised.value.code) == (
        409,
        "environment_connected",
    )


def status_frame(status: str, **fields: Any) -> str:
    """A status frame."""
    return json.dumps({"type": "status", "status": status, "reason": None,
                       "reason_code": None, "episodes": 0, "steps": 0,
                       **fields})


class Job:
    """A fake server's training job of ``steps`` steps.

    ``POST …/train`` starts it; the WebSocket script steps the environment
    that many times, then ends the job as ``end`` says (the agent's status,
    reason and reason code) and waits for the client to leave. Every other
    HTTP request gets the agent's JSON.
    """

    def __init__(self, steps: int, end: dict[str, Any]) -> None:
        self.steps = steps
        self.end = end
        self.started = threading.Event()
        self.agent: dict[str, Any] = {"id": "a1", "status": "created",
                                      "reason": None, "reason_code": None}

    def script(self, c: ServerConnection) -> None:
        hello(c)
        # A status from before the request: it must not end train().
        c.send(status_frame("created"))
        assert self.started.wait(10)
        c.send(status_frame("training"))
        ask(c, {"type": "reset", "id": 1, "env": 0, "seed": 0})
        for i in range(self.steps):
            answer = ask(
                c, {"type": "step", "id": i + 2, "env": 0, "action": i % 2}
            )
            if answer["terminated"] or answer["truncated"]:
                ask(
                    c,
                    {"type": "reset", "id": 1000 + i, "env": 0, "seed": None},
                )
        self.agent.update(self.end)
        c.send(status_frame(**self.end, steps=self.steps))
        until_closed(c)

    def http(self, request: httpx.Request) -> httpx.Response:
        if (
            request.method == "POST"
            and request.url.path == "/v1/agents/a1/train"
        ):
            assert json.loads(request.content) == {"steps": self.steps}
            self.agent["status"] = "queued"
            self.started.set()
            return httpx.Response(202, json=dict(self.agent))
        return httpx.Response(200, json=dict(self.agent))

    def agent_of(self, fake: Fake) -> clausal.Agent:
        """The agent, on a client of ``fake`` and of this job's HTTP."""
        client = clausal.Client(
            fake.url, transport=httpx.MockTransport(self.http))
        return clausal.Agent(client, {"id": "a1", "status": "created"})


def run_job(fakes: list[Fake], end: dict[str, Any]) -> clausal.AgentInfo:
    """Trains on a fake server whose job ends as ``end`` says."""
    job = Job(30, end)
    fake = Fake(job.script)
    fakes.append(fake)
    try:
        return job.agent_of(fake).train(
            "CartPole-v1", steps=job.steps, progress=True)
    finally:
        fake.done.wait(10)
        assert not fake.errors, fake.errors


def test_train_serves_until_the_job_ends(fakes: list[Fake]) -> None:
    summary = run_job(fakes, {"status": "finished"})
    assert summary["status"] == "finished"


def test_a_job_stopped_early_because_solved_is_a_success(
    fakes: list[Fake],
) -> None:
    end = {"status": "finished", "reason": "solved: mean 500 ≥ 475",
           "reason_code": "solved"}
    summary = run_job(fakes, end)
    assert (summary["status"], summary["reason_code"]) == (
        "finished", "solved")


@pytest.mark.parametrize(
    "end, code, words",
    [
        (
            {
                "status": "paused",
                "reason": "environment lost: the environment client "
                "disconnected",
                "reason_code": "environment_lost",
            },
            "job_paused",
            ["environment lost: the environment client disconnected",
             "agent.resume(env)"],
        ),
        ({"status": "stopped"}, "job_stopped", ["was stopped"]),
        (
            {
                "status": "failed",
                "reason": "training panicked: index out of bounds",
                "reason_code": "training_panicked",
            },
            "job_failed",
            ["training panicked: index out of bounds"],
        ),
    ],
)
def test_a_job_that_does_not_finish_raises(
    fakes: list[Fake], end: dict[str, Any], code: str, words: list[str]
) -> None:
    with pytest.raises(clausal.ClausalError) as raised:
        run_job(fakes, end)
    error = raised.value
    assert (error.status, error.code, error.reason_code) == (
        0, code, end.get("reason_code"))
    for word in words:
        assert word in error.message
    assert str(error).startswith(
        f"{code} ({error.reason_code}): " if error.reason_code
        else f"{code}: ")


REFUSAL = {
    "type": "error",
    "code": "invalid_observation",
    "message": "expected 4 observation values, got 3",
    "id": 1,
}


def test_an_error_frame_ends_the_connection(fakes: list[Fake]) -> None:
    """A refused reply is the serving's failure: the request it answered
    would wait for ever for another, so the client leaves at once and
    answers nothing more."""
    seen: dict[str, Any] = {}

    def script(c: ServerConnection) -> None:
        hello(c)
        ask(c, {"type": "reset", "id": 1, "env": 0, "seed": 1})
        c.send(json.dumps(REFUSAL))
        try:
            # The client may have closed already, before this request.
            c.send(json.dumps({"type": "reset", "id": 2, "env": 0,
                               "seed": 1}))
            seen["answer"] = c.recv(timeout=10)
        except ConnectionClosed as e:
            seen["close"] = e.rcvd

    fake = Fake(script)
    fakes.append(fake)
    with pytest.raises(clausal.ClausalError) as raised:
        with clausal.EnvServer(
            clausal.Client(fake.url), "a1", "CartPole-v1"
        ) as server:
            assert server.wait(lambda: False, timeout=10) is False
    fake.done.wait(10)
    assert not fake.errors, fake.errors
    assert "answer" not in seen, seen
    assert seen["close"].code == 1002
    assert "invalid_observation" in seen["close"].reason
    error = raised.value
    assert server.failure is error and server.errors == [REFUSAL]
    assert (error.status, error.code) == (0, "invalid_observation")
    assert error.message == (
        "the server refused the reply to request 1: "
        "expected 4 observation values, got 3")
    assert server.close_reason == str(error)


def test_an_error_frame_ends_train_at_once(fakes: list[Fake]) -> None:
    """train() raises the refusal as soon as it comes, not after the
    server's reply timeout (the job stays queued here: the fake never ends
    it)."""
    job = Job(5, {})

    def script(c: ServerConnection) -> None:
        hello(c)
        assert job.started.wait(10)
        ask(c, {"type": "reset", "id": 1, "env": 0, "seed": 1})
        c.send(json.dumps(REFUSAL))
        until_closed(c)

    fake = Fake(script)
    fakes.append(fake)
    began = time.monotonic()
    with pytest.raises(clausal.ClausalError) as raised:
        job.agent_of(fake).train("CartPole-v1", steps=5, progress=False)
    assert time.monotonic() - began < 5
    assert raised.value.code == "invalid_observation"
    fake.done.wait(10)
    assert not fake.errors, fake.errors


def test_lost_connection_ends_train_with_an_error(fakes: list[Fake]) -> None:
    def script(c: ServerConnection) -> None:
        hello(c)
        c.close()

    def http(request: httpx.Request) -> httpx.Response:
        return httpx.Response(200, json={"id": "a1", "status": "training"})

    fake = Fake(script)
    fakes.append(fake)
    client = clausal.Client(fake.url, transport=httpx.MockTransport(http))
    agent = clausal.Agent(client, {"id": "a1", "status": "created"})
    with pytest.raises(clausal.ClausalError) as raised:
        agent.train("CartPole-v1", steps=5, progress=False)
    assert raised.value.code == "environment_disconnected"
