"""Remote environments against a live server: disconnects, malformed replies,
refusals, and the README's example."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Any

import gymnasium
import httpx
import numpy as np
import pytest
from websockets.sync.client import ClientConnection, connect

import clausal
from conftest import Server, cartpole_config

pytestmark = pytest.mark.live


def remote_cartpole(client: clausal.Client, seed: int) -> clausal.Agent:
    """A remote cartpole-tm agent declared from Gymnasium's CartPole-v1."""
    return client.create_agent(
        preset="cartpole-tm", config=cartpole_config(seed), env="CartPole-v1"
    )


def wait_for(
    agent: clausal.Agent, status: str, timeout: float = 60
) -> clausal.AgentInfo:
    deadline = time.monotonic() + timeout
    while True:
        info = agent.refresh()
        if info["status"] == status:
            return info
        assert (
            time.monotonic() < deadline
        ), f"agent still {info['status']}: {info}"
        time.sleep(0.1)


class FailsMidEpisode(gymnasium.Wrapper[Any, Any, Any, Any]):
    """Raises once it has taken ``after`` steps, 3 steps into an episode."""

    def __init__(self, env: gymnasium.Env[Any, Any], after: int) -> None:
        super().__init__(env)
        self.after = after
        self.steps = 0
        self.in_episode = 0
        self.finished_episodes = 0

    def reset(self, **kwargs: Any) -> Any:
        self.in_episode = 0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> Any:
        if self.steps >= self.after and self.in_episode >= 3:
            raise RuntimeError("the simulator crashed")
        result = self.env.step(action)
        self.steps += 1
        self.in_episode += 1
        if result[2] or result[3]:
            self.finished_episodes += 1
        return result


def test_disconnect_mid_episode_then_resume(client: clausal.Client) -> None:
    agent = remote_cartpole(client, seed=2)
    try:
        flaky = FailsMidEpisode(gymnasium.make("CartPole-v1"), after=150)
        with pytest.raises(RuntimeError, match="simulator crashed"):
            agent.train(flaky, steps=600, progress=False)
        paused = wait_for(agent, "paused")
        assert "environment" in (paused["reason"] or "").lower(), paused
        # The episode under way when the client left is not recorded.
        assert flaky.finished_episodes >= 1
        assert paused["progress"]["episodes"] == flaky.finished_episodes
        assert len(agent.episodes()) == flaky.finished_episodes

        summary = agent.resume(gymnasium.make("CartPole-v1"), progress=False)
        assert summary["status"] == "finished", summary
        episodes = agent.episodes()
        assert (
            len(episodes)
            == summary["progress"]["episodes"]
            > flaky.finished_episodes
        )
    finally:
        agent.delete()


class ExtraValue(gymnasium.ObservationWrapper[Any, Any, Any]):
    """Observes one value more than the environment declares."""

    def observation(self, observation: Any) -> Any:
        return np.append(observation, np.float32(0.5))


def test_a_refused_reply_fails_at_once_and_the_agent_pauses(
    client: clausal.Client,
) -> None:
    """MountainCar declares 2 features and this env observes 3: the server
    refuses the first reset's reply with an error frame, and train() raises
    it at once, not after the server's 30 s reply timeout. The agent is
    paused, not lost: resume() with the right env does the whole job."""
    agent = client.create_agent(config={"seed": 12}, env="MountainCar-v0")
    try:
        assert agent.info["remote"]["observations"] == ["x0", "x1"]
        began = time.monotonic()
        with pytest.raises(clausal.ClausalError) as raised:
            agent.train(ExtraValue(gymnasium.make("MountainCar-v0")),
                        steps=200, progress=False)
        assert time.monotonic() - began < 10
        assert (raised.value.status, raised.value.code) == (
            0, "invalid_observation")
        assert "3" in raised.value.message, raised.value.message
        paused = wait_for(agent, "paused")
        assert paused["reason_code"] == "environment_lost", paused
        summary = agent.resume("MountainCar-v0", progress=False)
        assert summary["status"] == "finished", summary
        assert summary["progress"]["steps"] == 200
    finally:
        agent.delete()


def test_train_without_an_env_needs_a_client(client: clausal.Client) -> None:
    agent = remote_cartpole(client, seed=9)
    try:
        with pytest.raises(clausal.ClausalError) as raised:
            agent.train(steps=100)
        assert (raised.value.status, raised.value.code) == (
            0, "no_environment")
        assert "agent.train(env, steps=...)" in raised.value.message
        # Nothing was asked of the server.
        assert agent.refresh()["status"] == "created"
        # A client connected elsewhere (here, on another thread) serves it.
        with agent.connect("CartPole-v1"):
            assert agent.train(steps=100)["status"] in ("queued", "training")
            summary = agent.wait(timeout=60)
        assert summary["status"] == "finished", summary
        assert summary["progress"]["steps"] == 100
    finally:
        agent.delete()


@pytest.mark.parametrize("kind", ["instance", "registered id"])
def test_train_twice_with_an_env(client: clausal.Client, kind: str) -> None:
    """Each call's job starts afresh on its own connection, where the
    previous one ended mid-episode."""
    agent = remote_cartpole(client, seed=13)
    env: Any = gymnasium.make("CartPole-v1") if kind == "instance" else (
        "CartPole-v1")
    try:
        first = agent.train(env, steps=300, progress=False)
        assert first["status"] == "finished", first
        assert first["progress"]["steps"] == 300
        second = agent.train(env, steps=200, progress=False)
        assert second["status"] == "finished", second
        assert second["progress"]["steps"] == 500
    finally:
        agent.delete()


def test_an_embedded_preset_takes_its_ranges_for_gymnasiums_env(
    client: clausal.Client,
) -> None:
    """cartpole-tm with Gymnasium's CartPole-v1 (velocities unbounded) needs
    no ranges copied from anywhere: the server gives it the embedded
    CartPole-v1's, and says so in the agent's config."""
    env = gymnasium.make("CartPole-v1")
    agent = client.create_agent(preset="cartpole-tm", env=env)
    try:
        config = agent.info["config"]
        assert config["approximator"]["encoder"]["ranges"] == {
            "embedded": "CartPole-v1"}
        assert agent.train(env, steps=200, progress=False)["status"] == (
            "finished")
    finally:
        agent.delete()


def test_train_evaluate_train(client: clausal.Client) -> None:
    agent = remote_cartpole(client, seed=14)
    env = gymnasium.make("CartPole-v1")
    try:
        assert agent.train(env, steps=300, progress=False)["status"] == (
            "finished")
        assert len(agent.evaluate(env, episodes=2, seed=1)["returns"]) == 2
        summary = agent.train(env, steps=200, progress=False)
        assert summary["status"] == "finished", summary
        assert summary["progress"]["steps"] == 500
    finally:
        agent.delete()


def test_train_after_a_lost_client_then_resume(client: clausal.Client) -> None:
    """A paused agent resumes; train() on it is refused with the server's
    word for it, with an env (409) or without (no client to serve it)."""
    agent = remote_cartpole(client, seed=15)
    try:
        flaky = FailsMidEpisode(gymnasium.make("CartPole-v1"), after=150)
        with pytest.raises(RuntimeError, match="simulator crashed"):
            agent.train(flaky, steps=400, progress=False)
        wait_for(agent, "paused")
        with pytest.raises(clausal.ClausalError) as raised:
            agent.train("CartPole-v1", steps=100, progress=False)
        assert raised.value.status == 409, raised.value
        assert "resume" in raised.value.message, raised.value
        with pytest.raises(clausal.ClausalError) as raised:
            agent.train(steps=100)
        assert raised.value.code == "no_environment"

        summary = agent.resume("CartPole-v1", progress=False)
        assert summary["status"] == "finished", summary
        steps = summary["progress"]["steps"]
        again = agent.train("CartPole-v1", steps=100, progress=False)
        assert again["status"] == "finished", again
        assert again["progress"]["steps"] == steps + 100
    finally:
        agent.delete()


class StopsAfter(gymnasium.Wrapper[Any, Any, Any, Any]):
    """Stops its agent (as its user might, elsewhere) after ``after``
    steps."""

    def __init__(self, env: gymnasium.Env[Any, Any], agent: clausal.Agent,
                 after: int) -> None:
        super().__init__(env)
        self.agent = agent
        self.after = after
        self.steps = 0

    def step(self, action: Any) -> Any:
        self.steps += 1
        if self.steps == self.after:
            self.agent.stop()
        return self.env.step(action)


def test_a_job_stopped_elsewhere_raises(client: clausal.Client) -> None:
    agent = remote_cartpole(client, seed=16)
    try:
        env = StopsAfter(gymnasium.make("CartPole-v1"), agent, after=50)
        with pytest.raises(clausal.ClausalError) as raised:
            agent.train(env, steps=5000, progress=False)
        error = raised.value
        assert (error.status, error.code, error.reason_code) == (
            0, "job_stopped", None)
        assert agent.refresh()["status"] == "stopped"
        assert agent.info["progress"]["steps"] < 5000
    finally:
        agent.delete()


def test_greedy_calls_serve_the_env(client: clausal.Client) -> None:
    # Learning from step 100 on, and trained little: greedy episodes stay
    # short, so the policy build's 200-odd episodes over the socket are quick.
    config = cartpole_config(8)
    config["training"] = {"learning_starts": 100}
    agent = client.create_agent(
        preset="cartpole-tm", config=config, env="CartPole-v1"
    )
    try:
        with pytest.raises(clausal.ClausalError) as raised:
            agent.evaluate(episodes=1)
        assert (raised.value.status, raised.value.code) == (
            409,
            "no_environment",
        )
        info = agent.train("CartPole-v1", steps=200, progress=False)
        assert info["status"] == "finished"
        env = gymnasium.make("CartPole-v1")
        evaluation = agent.evaluate(env, episodes=2, seed=1)
        assert len(evaluation["returns"]) == 2
        policy = agent.build_policy(
            env, max_rules_per_action=2, max_conditions=2, seed=1
        )
        assert policy["limits"] == {
            "max_rules_per_action": 2,
            "max_conditions": 2,
            "min_interval_share": 0.02,
        }
        assert agent.policy()["fidelity"] == policy["fidelity"]
        assert "def act" in agent.policy(format="python")
        compact = agent.evaluate(env, episodes=2, seed=1, policy="compact")
        assert compact["policy"] == "compact"
        assert agent.export()["format"] == "clausal-agent"
        pruned = agent.prune(8, env=env)
        try:
            assert pruned.info["derived_from"] == agent.id
            assert pruned.info["pruning"]["clauses"] <= 8
            assert pruned.info["env"] == agent.info["env"]
            assert len(pruned.evaluate(env, episodes=2, seed=1)["returns"]) == 2
        finally:
            pruned.delete()
    finally:
        agent.delete()


def raw_env_socket(
    server: Server, agent_id: str, token: str | None = None
) -> ClientConnection:
    headers = {"Authorization": f"Bearer {token}"} if token else None
    return connect(
        server.url.replace("http", "ws", 1) + f"/v1/agents/{agent_id}/env",
        additional_headers=headers,
        open_timeout=10,
    )


def next_frame(ws: ClientConnection, *types: str) -> dict[str, Any]:
    """The next frame of one of ``types``, skipping status frames."""
    while True:
        frame: dict[str, Any] = json.loads(ws.recv(timeout=30))
        if frame["type"] in types:
            return frame
        assert frame["type"] == "status", frame


def test_malformed_replies_are_refused_then_a_valid_one_accepted(
    server: Server, client: clausal.Client
) -> None:
    agent = remote_cartpole(client, seed=3)
    try:
        with raw_env_socket(server, agent.id) as ws:
            talk(ws, agent)
    finally:
        agent.delete()


def talk(ws: ClientConnection, agent: clausal.Agent) -> None:
    """Answers the first reset wrongly in five ways, then rightly."""
    hello = next_frame(ws, "hello")
    assert hello["agent"] == agent.id
    assert len(hello["spec"]["observations"]) == 4
    assert hello["timeout_ms"] > 0
    agent.train(steps=50)
    reset = next_frame(ws, "reset")
    assert reset["env"] == 0
    rid = reset["id"]

    def refused(frame: str) -> dict[str, Any]:
        ws.send(frame)
        error = next_frame(ws, "error", "step", "reset")
        assert error["type"] == "error", f"{frame} was accepted: {error}"
        assert isinstance(error["code"], str) and error["code"], error
        assert isinstance(error["message"], str), error
        return error

    base = {"type": "reset_result", "id": rid, "env": 0}
    assert (
        refused(json.dumps({**base, "observation": [0.0, 0.0, 0.0]}))["id"]
        == rid
    )
    refused(json.dumps({**base, "observation": ["NaN", 0.0, 0.0, 0.0]}))
    refused(json.dumps({**base, "observation": "NaN"}))
    refused("this is not JSON")
    refused(json.dumps({"type": "teleport", "id": rid, "env": 0}))

    env = gymnasium.make("CartPole-v1")
    observation, _ = env.reset(seed=reset["seed"])
    ws.send(json.dumps({**base, "observation": observation.tolist()}))
    step = next_frame(ws, "step", "error")
    assert step["type"] == "step", step
    assert step["id"] != rid and step["env"] == 0


def test_refusals_before_the_upgrade(client: clausal.Client) -> None:
    agent = remote_cartpole(client, seed=4)
    embedded = client.create_agent(preset="cartpole-tm")
    try:
        with agent.connect("CartPole-v1") as first:
            assert first.hello is not None and first.hello["agent"] == agent.id
            second = clausal.Client(client.url)
            with pytest.raises(clausal.ClausalError) as raised:
                second.agent(agent.id).connect("CartPole-v1")
            assert (raised.value.status, raised.value.code) == (
                409,
                "environment_connected",
            )
        # Once the first client has left, another may attach.
        deadline = time.monotonic() + 10
        while True:
            try:
                with agent.connect("CartPole-v1"):
                    break
            except clausal.ClausalError as e:
                assert e.code == "environment_connected"
                assert time.monotonic() < deadline
                time.sleep(0.1)

        with pytest.raises(clausal.ClausalError) as raised:
            embedded.connect("CartPole-v1")
        assert (raised.value.status, raised.value.code) == (409, "not_remote")
        with pytest.raises(clausal.ClausalError) as raised:
            clausal.Agent(client, {"id": "no-such-agent"}).connect(
                "CartPole-v1"
            )
        assert raised.value.status == 404
    finally:
        agent.delete()
        embedded.delete()


def test_tokens(token_server: Server) -> None:
    with pytest.raises(clausal.ClausalError) as raised:
        token_server.client().agents()
    assert (raised.value.status, raised.value.code) == (401, "unauthorized")
    with pytest.raises(clausal.ClausalError) as raised:
        token_server.client("wrong").agents()
    assert raised.value.status == 401
    assert (
        token_server.client().health()["status"] == "ok"
    )  # health needs none

    client = token_server.client("secret")
    agent = remote_cartpole(client, seed=5)
    try:
        assert agent.id in [a.id for a in client.agents()]
        for token in (None, "wrong"):
            with pytest.raises(clausal.ClausalError) as raised:
                clausal.Agent(
                    clausal.Client(client.url, token), {"id": agent.id}
                ).connect("CartPole-v1")
            assert raised.value.status == 401
        with agent.connect("CartPole-v1") as served:
            assert served.hello is not None
        with agent.events(timeout=5):
            pass
    finally:
        agent.delete()


def test_events_while_training(client: clausal.Client) -> None:
    agent = client.create_agent(preset="cartpole-tm", config={"seed": 6})
    try:
        seen: set[str] = set()
        with agent.events(timeout=60) as events:
            agent.train(steps=2000)
            for event in events:
                if event["type"] in ("status", "episode"):
                    assert event["agent"] == agent.id
                    seen.add(event["type"])
                if seen == {"status", "episode"}:
                    break
        assert seen == {"status", "episode"}
    finally:
        agent.delete()


def test_the_readme_example(server: Server) -> None:
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", readme, re.S)
    assert code is not None
    source = code.group(1)
    assert "http://127.0.0.1:8080" in source and "20_000" in source
    source = source.replace("http://127.0.0.1:8080", server.url)
    source = source.replace("20_000", "400").replace(
        "episodes=20", "episodes=2"
    )
    exec(compile(source, "README.md", "exec"), {"__name__": "readme"})


def test_cli(server: Server, capfd: pytest.CaptureFixture[str]) -> None:
    from clausal.cli import main

    code = main(
        [
            "train",
            "--url",
            server.url,
            "--gym-id",
            "CartPole-v1",
            "--preset",
            "cartpole-tm",
            "--config",
            json.dumps(cartpole_config(7)),
            "--steps",
            "300",
            "--eval-episodes",
            "2",
            "--no-progress",
        ]
    )
    out = capfd.readouterr().out
    assert code == 0, out
    summary = json.loads(out)
    assert summary["agent"]["status"] == "finished"
    assert summary["evaluation"]["episodes"] == 2
    assert len(summary["evaluation"]["returns"]) == 2
    httpx.delete(f"{server.url}/v1/agents/{summary['agent']['id']}")


def test_cli_without_a_preset_derives_auto_tm(
    server: Server, capfd: pytest.CaptureFixture[str]
) -> None:
    """Gymnasium's CartPole declares two features unbounded: auto-tm fits
    its thresholds on warm-up observations the client steps."""
    from clausal.cli import main

    code = main(["train", "--url", server.url, "--gym-id", "CartPole-v1",
                 "--seed", "3", "--steps", "300", "--eval-episodes", "2",
                 "--no-progress"])
    out = capfd.readouterr().out
    assert code == 0, out
    summary = json.loads(out)
    agent = summary["agent"]
    assert agent["status"] == "finished" and agent["preset"] == "auto-tm"
    approximator = agent["config"]["approximator"]
    assert approximator["kind"] == "iw_rtm"
    assert approximator["encoder"]["kind"] == "quantile_thermometer"
    assert agent["progress"]["steps"] == 300
    httpx.delete(f"{server.url}/v1/agents/{agent['id']}")
