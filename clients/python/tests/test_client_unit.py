"""The HTTP client on a mocked transport, and error parsing (no server)."""

from __future__ import annotations

import json
import socket
import threading
from collections.abc import Iterator
from typing import Any

import gymnasium
import httpx
import numpy as np
import pytest

import clausal
from clausal.cli import parser
from envs import Plain, box


def test_error_from_the_servers_body() -> None:
    e = clausal.ClausalError.from_body(
        404, b'{"error": {"code": "not_found", "message": "no agent x"}}'
    )
    assert (e.status, e.code, e.message) == (404, "not_found", "no agent x")
    assert str(e) == "404 not_found: no agent x"
    assert isinstance(e, Exception)


@pytest.mark.parametrize(
    "body, message",
    [
        (b"<html>Bad Gateway</html>", "<html>Bad Gateway</html>"),
        (b'{"detail": "nope"}', '{"detail": "nope"}'),
        (b'{"error": "flat"}', '{"error": "flat"}'),
        (b"", "Bad Gateway"),
    ],
)
def test_error_from_another_body(body: bytes, message: str) -> None:
    e = clausal.ClausalError.from_body(502, body, "Bad Gateway")
    assert (e.status, e.code, e.message) == (502, "http_error", message)


class Recorder:
    """A mock server: answers from a table and keeps every request."""

    def __init__(self, routes: dict[tuple[str, str], Any]) -> None:
        self.routes = routes
        self.requests: list[httpx.Request] = []

    def __call__(self, request: httpx.Request) -> httpx.Response:
        self.requests.append(request)
        answer = self.routes.get((request.method, request.url.path))
        if answer is None:
            return httpx.Response(
                404,
                json={"error": {"code": "not_found", "message": "no route"}},
            )
        if callable(answer):
            result: httpx.Response = answer(request)
            return result
        return httpx.Response(200, json=answer)

    def body(self, index: int = -1) -> Any:
        return json.loads(self.requests[index].content)


def client_for(recorder: Recorder, token: str | None = None) -> clausal.Client:
    return clausal.Client(
        "http://clausal.test", token, transport=httpx.MockTransport(recorder)
    )


AGENT: dict[str, Any] = {
    "id": "a1",
    "name": None,
    "preset": "cartpole-tm",
    "env": "CartPole-v1",
    "status": "created",
    "reason": None,
    "progress": {},
}


def created(request: httpx.Request) -> httpx.Response:
    return httpx.Response(201, json=AGENT)


def test_token_header_and_errors() -> None:
    recorder = Recorder({("GET", "/v1/health"): {"status": "ok"}})
    client = client_for(recorder, token="secret")
    assert client.health() == {"status": "ok"}
    assert recorder.requests[0].headers["authorization"] == "Bearer secret"
    with pytest.raises(clausal.ClausalError) as raised:
        client.agent("nope")
    assert (raised.value.status, raised.value.code) == (404, "not_found")
    assert "authorization" not in client_for(recorder).auth_headers()


def test_non_json_error_body() -> None:
    recorder = Recorder(
        {
            ("GET", "/v1/health"): lambda r: httpx.Response(
                503, text="upstream down"
            )
        }
    )
    with pytest.raises(clausal.ClausalError) as raised:
        client_for(recorder).health()
    assert (raised.value.status, raised.value.code, raised.value.message) == (
        503,
        "http_error",
        "upstream down",
    )


def test_lists_follow_the_cursor() -> None:
    pages = {
        None: {"items": [{"id": "a"}, {"id": "b"}], "next_cursor": "2"},
        "2": {"items": [{"id": "c"}], "next_cursor": None},
    }

    def agents(request: httpx.Request) -> httpx.Response:
        return httpx.Response(
            200, json=pages[request.url.params.get("cursor")]
        )

    recorder = Recorder({("GET", "/v1/agents"): agents})
    assert [a.id for a in client_for(recorder).agents()] == ["a", "b", "c"]
    assert [r.url.params.get("limit") for r in recorder.requests] == [
        "1000",
        "1000",
    ]


def test_create_from_a_preset() -> None:
    recorder = Recorder({("POST", "/v1/agents"): created})
    agent = client_for(recorder).create_agent(preset="cartpole-tm", name="n")
    assert recorder.body() == {"name": "n", "preset": "cartpole-tm"}
    assert agent.id == "a1" and agent.status == "created"


def test_create_with_an_env_declares_it() -> None:
    recorder = Recorder({("POST", "/v1/agents"): created})
    client = client_for(recorder)
    env = gymnasium.make("CartPole-v1")
    client.create_agent(
        preset="cartpole-tm",
        config={"seed": 3},
        env=env,
        feature_names=["a", "b", "c", "d"],
        action_names=["l", "r"],
    )
    body = recorder.body()
    assert body["preset"] == "cartpole-tm"
    assert body["config"]["seed"] == 3
    assert body["config"]["env"] == "CartPole-v1"
    assert body["config"]["remote"] == clausal.remote_spec(
        env, ["a", "b", "c", "d"], ["l", "r"]
    )

    # An explicit env name is kept, and remote fields given are merged over.
    client.create_agent(
        config={"env": "mine", "remote": {"timeout_ms": 5000}},
        env="CartPole-v1",
    )
    body = recorder.body()
    assert body["config"]["env"] == "mine"
    assert body["config"]["remote"]["timeout_ms"] == 5000
    assert body["config"]["remote"]["actions"] == ["0", "1"]
    # With an env and no preset, the server derives auto-tm from the spaces;
    # a whole configuration (with an approximator) is sent as it is.
    assert body["preset"] == "auto-tm"
    client.create_agent(config={"approximator": {"kind": "mlp"}}, env=env)
    assert "preset" not in recorder.body()


def test_create_names_an_unregistered_env_by_its_class() -> None:
    recorder = Recorder({("POST", "/v1/agents"): created})
    env = Plain(box([0, 0], [1, 1]), gymnasium.spaces.Discrete(2))
    client_for(recorder).create_agent(preset="cartpole-tm", env=env)
    config = recorder.body()["config"]
    assert config["env"] == "Plain"
    assert "max_episode_steps" not in config["remote"]


def test_agent_routes() -> None:
    path = "/v1/agents/a1"
    recorder = Recorder(
        {
            ("GET", path): AGENT,
            ("POST", path + "/train"): {**AGENT, "status": "queued"},
            ("POST", path + "/evaluate"): {"mean_return": 9.5},
            ("POST", path + "/act"): {"action": 1, "q_values": [0.5, 1.5]},
            ("GET", path + "/rollout"): {"frames": []},
            ("POST", path + "/policy"): {"fidelity": 1.0},
            ("GET", path + "/policy"): lambda r: httpx.Response(
                200,
                text="def act(o): return 0",
                headers={"content-type": "text/x-python"},
            ),
            ("GET", path + "/policy-map.svg"): lambda r: httpx.Response(
                200, text="<svg/>", headers={"content-type": "image/svg+xml"}
            ),
            ("POST", path + "/pause"): {**AGENT, "status": "paused"},
            ("POST", path + "/prune"): {**AGENT, "id": "p1", "derived_from": "a1"},
            ("DELETE", path): lambda r: httpx.Response(204),
            ("GET", path + "/export"): {"format": "clausal-agent"},
        }
    )
    agent = client_for(recorder).agent("a1")

    assert agent.train(steps=10, eval_every=2)["status"] == "queued"
    assert recorder.body() == {"steps": 10, "eval_every": 2}
    assert agent.status == "queued"
    agent.train(episodes=3, eval_episodes=5)
    assert recorder.body() == {"episodes": 3, "eval_episodes": 5}
    with pytest.raises(ValueError):
        agent.train(steps=1, episodes=1)

    agent.evaluate(episodes=7, seed=3, policy="compact")
    assert recorder.body() == {"episodes": 7, "policy": "compact", "seed": 3}

    agent.act(np.array([0.1, 0.2, 0.3, 0.4]), explain=True)
    sent = recorder.body()
    assert sent == {
        "observation": np.array([0.1, 0.2, 0.3, 0.4], np.float32).tolist(),
        "explain": True,
    }
    assert sent["observation"][0] == float(np.float32(0.1))

    agent.rollout(seed=5)
    assert recorder.requests[-1].url.params["seed"] == "5"
    agent.rollout()
    assert "seed" not in recorder.requests[-1].url.params

    agent.build_policy(max_rules_per_action=3)
    assert recorder.body() == {"max_rules_per_action": 3}
    assert agent.policy(format="python") == "def act(o): return 0"
    assert recorder.requests[-1].url.params["format"] == "python"
    assert agent.policy_map_svg(x="a", y="b", resolution=8) == "<svg/>"
    sent_params = recorder.requests[-1].url.params
    assert (sent_params["x"], sent_params["y"]) == ("a", "b")
    assert sent_params["resolution"] == "8" and "seed" not in sent_params

    pruned = agent.prune(16, seed=2)
    assert recorder.body() == {"max_clauses": 16, "seed": 2}
    assert pruned.id == "p1" and pruned.info["derived_from"] == "a1"

    assert agent.pause()["status"] == "paused"
    assert agent.export() == {"format": "clausal-agent"}
    agent.delete()
    assert recorder.requests[-1].method == "DELETE"


def test_ws_urls() -> None:
    assert (
        clausal.Client("http://h:1/").ws_url("/v1/stream")
        == "ws://h:1/v1/stream"
    )
    assert (
        clausal.Client("https://h/base").ws_url("/v1/x") == "wss://h/base/v1/x"
    )


def test_cli_arguments() -> None:
    args = parser().parse_args(
        [
            "train",
            "--url",
            "http://h",
            "--gym-id",
            "CartPole-v1",
            "--preset",
            "cartpole-tm",
            "--config",
            '{"gamma": 0.9}',
            "--steps",
            "100",
            "--seed",
            "4",
        ]
    )
    assert (
        args.gym_id,
        args.preset,
        args.config,
        args.steps,
        args.seed,
        args.eval_episodes,
    ) == ("CartPole-v1", "cartpole-tm", {"gamma": 0.9}, 100, 4, 100)
    with pytest.raises(SystemExit):
        parser().parse_args(
            [
                "train",
                "--gym-id",
                "X",
                "--steps",
                "1",
                "--agent",
                "a",
                "--preset",
                "p",
            ]
        )
    with pytest.raises(SystemExit):
        parser().parse_args(["train", "--gym-id", "X"])


@pytest.mark.parametrize(
    "url",
    ["localhost:8080", "127.0.0.1:8080", "ftp://h/", "http://", "//h:1"],
)
def test_a_url_that_is_not_http_is_refused_at_once(url: str) -> None:
    with pytest.raises(clausal.ClausalError) as raised:
        clausal.Client(url)
    assert (raised.value.status, raised.value.code) == (0, "invalid_url")
    assert repr(url) in raised.value.message


def test_a_malformed_url_keeps_its_cause() -> None:
    with pytest.raises(clausal.ClausalError) as raised:
        clausal.Client("http://[::1")
    assert raised.value.code == "invalid_url"
    assert isinstance(raised.value.__cause__, httpx.InvalidURL)


@pytest.fixture
def dead_url() -> str:
    """The URL of a port nothing listens on (it was free a moment ago)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    return f"http://127.0.0.1:{port}"


@pytest.fixture
def silent_url() -> Iterator[str]:
    """The URL of a server that accepts connections and never answers."""
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        yield f"http://127.0.0.1:{listener.getsockname()[1]}"


def test_a_dead_port_is_unreachable(dead_url: str) -> None:
    client = clausal.Client(dead_url)
    agent = clausal.Agent(client, AGENT)
    calls = [client.health, client.agents, lambda: agent.evaluate(),
             lambda: agent.connect("CartPole-v1"), agent.events]
    for call in calls:
        with pytest.raises(clausal.ClausalError) as raised:
            call()
        error = raised.value
        assert (error.status, error.code) == (0, "unreachable"), error
        assert dead_url.replace("http", "ws") in error.message or (
            dead_url in error.message)
        assert isinstance(error.__cause__, (httpx.ConnectError, OSError))


def test_an_unknown_host_is_unreachable() -> None:
    with pytest.raises(clausal.ClausalError) as raised:
        clausal.Client("http://no-such-host.invalid").health()
    assert raised.value.code == "unreachable"
    assert isinstance(raised.value.__cause__, httpx.ConnectError)


def test_a_silent_server_times_out(silent_url: str) -> None:
    with pytest.raises(clausal.ClausalError) as raised:
        clausal.Client(silent_url, timeout=0.2).health()
    assert (raised.value.status, raised.value.code) == (0, "timeout")
    assert isinstance(raised.value.__cause__, httpx.ReadTimeout)
    server = clausal.EnvServer(
        clausal.Client(silent_url), "a1", "CartPole-v1", open_timeout=0.2)
    with pytest.raises(clausal.ClausalError) as raised:
        server.start()
    assert raised.value.code == "timeout"
    assert isinstance(raised.value.__cause__, TimeoutError)


def test_an_answer_that_is_not_http_fails_the_handshake() -> None:
    """Both WebSocket clients (the event streams' and the environment's)."""
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen()

        def answer() -> None:
            for _ in range(2):
                connection, _ = listener.accept()
                with connection:
                    connection.recv(4096)
                    connection.sendall(b"garbage\r\n\r\n")

        thread = threading.Thread(target=answer, daemon=True)
        thread.start()
        agent = clausal.Agent(
            clausal.Client(f"http://127.0.0.1:{listener.getsockname()[1]}"),
            AGENT,
        )
        for call in (agent.events, lambda: agent.connect("CartPole-v1")):
            with pytest.raises(clausal.ClausalError) as raised:
                call()
            assert raised.value.code == "handshake_failed"
            assert raised.value.__cause__ is not None
        thread.join(5)


def remote_agent(connected: bool) -> dict[str, Any]:
    return {**AGENT, "status": "paused", "remote": {"connected": connected}}


def test_train_without_env_needs_a_connected_client() -> None:
    path = "/v1/agents/a1"
    state = {"connected": False}

    def agent_json(request: httpx.Request) -> httpx.Response:
        return httpx.Response(200, json=remote_agent(state["connected"]))

    def accepted(request: httpx.Request) -> httpx.Response:
        return httpx.Response(
            202, json={**remote_agent(True), "status": "queued"})

    recorder = Recorder({("GET", path): agent_json,
                         ("POST", path + "/train"): accepted,
                         ("POST", path + "/resume"): accepted})
    agent = clausal.Agent(client_for(recorder), remote_agent(True))
    calls = [(lambda: agent.train(steps=10), "train(env, steps=...)"),
             (lambda: agent.train(episodes=2), "train(env, episodes=...)"),
             (agent.resume, "resume(env)")]
    for call, hint in calls:
        with pytest.raises(clausal.ClausalError) as raised:
            call()
        error = raised.value
        assert (error.status, error.code) == (0, "no_environment")
        assert hint in error.message
    # Nothing but looks at the agent was sent.
    assert {r.method for r in recorder.requests} == {"GET"}

    # A client connected elsewhere steps the environment.
    state["connected"] = True
    assert agent.train(steps=10)["status"] == "queued"
    assert [(r.method, r.url.path) for r in recorder.requests[-2:]] == [
        ("GET", path), ("POST", path + "/train")]
    agent.resume()
    assert recorder.requests[-1].url.path == path + "/resume"


def test_train_without_env_of_an_embedded_agent_is_sent_at_once() -> None:
    recorder = Recorder({("POST", "/v1/agents/a1/train"): AGENT})
    agent = clausal.Agent(client_for(recorder), AGENT)
    agent.train(steps=10)
    assert [r.method for r in recorder.requests] == ["POST"]


def test_the_reason_code_is_optional_and_shown() -> None:
    old = clausal.ClausalError(409, "invalid_state", "not now")
    assert old.reason_code is None and str(old) == "409 invalid_state: not now"
    new = clausal.ClausalError(0, "job_paused", "lost", "environment_lost")
    assert new.reason_code == "environment_lost"
    assert str(new) == "job_paused (environment_lost): lost"
