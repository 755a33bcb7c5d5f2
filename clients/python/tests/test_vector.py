"""Remote vector environments against a live server (protocol 3): a
Gymnasium ``VectorEnv`` served on the training slot, its autoreset modes, a
vector that fails mid-episode, and vectors that do not fit the agent.

That a remote vector trains exactly as the embedded ``training.envs`` does
is in test_exactness.py.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium
import pytest

import clausal
from conftest import cartpole_config
from test_remote import FailsMidEpisode, wait_for

pytestmark = pytest.mark.live

WIDTH = 4


def vector_agent(client: clausal.Client, seed: int) -> clausal.Agent:
    """A remote cartpole-tm agent on a vector of WIDTH CartPoles."""
    return client.create_agent(
        preset="cartpole-tm",
        config=cartpole_config(seed),
        env=gymnasium.make_vec("CartPole-v1", num_envs=WIDTH),
    )


def test_a_next_step_vector_trains_twice(client: clausal.Client) -> None:
    """``make_vec``'s default for CartPole is CartPoleVectorEnv, which
    resets an ended sub-environment in the next step (NEXT_STEP) and cannot
    reset one alone: the client says so at the handshake, and the server
    spends that step on no transition and no episode."""
    agent = vector_agent(client, seed=21)
    try:
        assert agent.info["config"]["training"]["envs"] == WIDTH
        venv = gymnasium.make_vec("CartPole-v1", num_envs=WIDTH)
        assert type(venv).__name__ == "CartPoleVectorEnv"
        first = agent.train(venv, steps=1200, progress=False)
        assert first["status"] == "finished", first
        assert first["progress"]["steps"] == 1200
        second = agent.train(venv, steps=800, progress=False)
        assert second["status"] == "finished", second
        assert second["progress"]["steps"] == 2000
        episodes = agent.episodes()
        assert len(episodes) == second["progress"]["episodes"] > WIDTH
        assert {e["sub_env"] for e in episodes} == set(range(WIDTH))
        # CartPole falls after 8 steps at the fastest; an episode that took
        # the autoreset step for one of its own would show a reward of 0.
        assert all(e["steps"] >= 8 and e["return"] == e["steps"]
                   for e in episodes)
        # Each sub-environment's episodes fit in the steps it took.
        for sub in range(WIDTH):
            mine = sum(e["steps"] for e in episodes if e["sub_env"] == sub)
            assert mine <= 2000 // WIDTH
    finally:
        agent.delete()


def test_a_vector_that_fails_mid_episode_then_resume(
    client: clausal.Client,
) -> None:
    """A sub-environment raises: the connection closes, the agent pauses,
    the episodes under way are not recorded and those finished are kept;
    resume with a fresh vector does the rest of the job."""
    agent = vector_agent(client, seed=22)
    flaky: list[FailsMidEpisode] = []

    def failing() -> gymnasium.Env[Any, Any]:
        env = FailsMidEpisode(gymnasium.make("CartPole-v1"), after=120)
        flaky.append(env)
        return env

    def healthy() -> gymnasium.Env[Any, Any]:
        return gymnasium.make("CartPole-v1")

    try:
        venv = gymnasium.vector.SyncVectorEnv(
            [healthy, failing, healthy, healthy])
        with pytest.raises(RuntimeError, match="simulator crashed"):
            agent.train(venv, steps=2000, progress=False)
        paused = wait_for(agent, "paused")
        assert paused["reason_code"] == "environment_lost", paused
        kept = agent.episodes()
        assert len(kept) == paused["progress"]["episodes"] >= 1
        assert flaky[0].finished_episodes == sum(
            1 for e in kept if e["sub_env"] == 1)

        summary = agent.resume(
            gymnasium.make_vec("CartPole-v1", num_envs=WIDTH,
                               vectorization_mode="sync"),
            progress=False)
        assert summary["status"] == "finished", summary
        assert summary["progress"]["steps"] == 2000
        episodes = agent.episodes()
        assert episodes[: len(kept)] == kept
        assert len(episodes) == summary["progress"]["episodes"] > len(kept)
    finally:
        agent.delete()


def disconnected(agent: clausal.Agent) -> None:
    """Waits until the server has let the refused client go (it closes
    the socket; the server detaches it a moment later)."""
    deadline = time.monotonic() + 30
    while agent.refresh()["remote"]["connected"]:
        assert time.monotonic() < deadline, "the client stays attached"
        time.sleep(0.05)


def test_what_does_not_fit_the_agent_is_refused(
    client: clausal.Client,
) -> None:
    agent = vector_agent(client, seed=23)
    single = client.create_agent(
        preset="cartpole-tm", config=cartpole_config(23), env="CartPole-v1")
    try:
        with pytest.raises(clausal.ClausalError) as narrow:
            agent.train(gymnasium.make_vec("CartPole-v1", num_envs=2),
                        steps=100, progress=False)
        assert narrow.value.code == "vector_mismatch"
        assert f"{WIDTH}" in narrow.value.message
        disconnected(agent)
        with pytest.raises(clausal.ClausalError) as one:
            agent.train("CartPole-v1", steps=100, progress=False)
        assert one.value.code == "vector_mismatch"
        assert "make_vec" in one.value.message
        with pytest.raises(clausal.ClausalError) as wide:
            single.train(gymnasium.make_vec("CartPole-v1", num_envs=2),
                         steps=100, progress=False)
        assert wide.value.code == "vector_mismatch"
        # Nothing ran: both agents are as they were.
        for untouched in (agent, single):
            info = untouched.refresh()
            assert info["status"] == "created", info
            assert info["progress"]["steps"] == 0
    finally:
        agent.delete()
        single.delete()


@pytest.mark.parametrize("mode", ["vector_entry_point", "sync"])
def test_a_vector_of_one_serves_an_agent_of_one(
    client: clausal.Client, mode: str
) -> None:
    """training.envs 1 takes single calls; a vector of one answers them
    as its one environment, with the episode's last observation when it
    ends whatever the vector's autoreset did."""
    venv = gymnasium.make_vec("CartPole-v1", num_envs=1,
                              vectorization_mode=mode)
    agent = client.create_agent(
        preset="cartpole-tm", config=cartpole_config(24), env=venv)
    try:
        assert agent.info["config"]["training"]["envs"] == 1
        info = agent.train(venv, steps=600, progress=False)
        assert info["status"] == "finished", info
        assert info["progress"]["steps"] == 600
        episodes = agent.episodes()
        assert len(episodes) == info["progress"]["episodes"] >= 3
        assert all(e["steps"] >= 8 for e in episodes)
    finally:
        agent.delete()
