"""The HTTP client on a mocked transport, and error parsing (no server)."""

from __future__ import annotations

import json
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
