"""Drives a containerized Clausal server over its REST API for tests/docker/run.sh.

  drive.py start URL                  create an agent, start a long training request, wait for 15
                                      episodes; prints the agent's id
  drive.py check-restart URL ID       after a restart on the same volume: the agent, its episodes and
                                      its checkpoint are there; resume continues exactly as an
                                      uninterrupted agent of the same configuration trains
Requests carry CLAUSAL_TOKEN as a bearer token when it is set.
"""

from __future__ import annotations

import json
import os
import sys
import time
import urllib.request
from typing import Any

AGENT: dict[str, Any] = {
    "name": "docker-test",
    "preset": "cartpole-tm",
    "config": {
        "seed": 7,
        "approximator": {
            "tm": {"clauses": 40, "T": 80},
            "value": {"clauses": 40, "T": 80},
        },
        "training": {"learning_starts": 100},
    },
}
WAIT_S = 120.0


def call(url: str, method: str = "GET", body: Any = None) -> Any:
    """One JSON request; raises on any status but 2xx."""
    data = None if body is None else json.dumps(body).encode()
    headers = {"content-type": "application/json"}
    if token := os.environ.get("CLAUSAL_TOKEN"):
        headers["authorization"] = f"Bearer {token}"
    request = urllib.request.Request(url, data=data, method=method, headers=headers)
    with urllib.request.urlopen(request, timeout=60) as response:
        return json.loads(response.read() or b"null")


def wait_for(url: str, agent: str, done: Any, what: str) -> dict[str, Any]:
    """Polls the agent until `done(agent)` holds (bounded by WAIT_S)."""
    deadline = time.monotonic() + WAIT_S
    while True:
        state: dict[str, Any] = call(f"{url}/v1/agents/{agent}")
        if done(state):
            return state
        if time.monotonic() > deadline:
            raise SystemExit(f"timed out waiting for {what}: {json.dumps(state)[:400]}")
        time.sleep(0.1)


def episodes(url: str, agent: str) -> list[tuple[int, float, int]]:
    """The agent's episodes as (episode, return, total steps), wall-clock fields left out."""
    items = call(f"{url}/v1/agents/{agent}/episodes?limit=1000")["items"]
    return [(e["episode"], e["return"], e["total_steps"]) for e in items]


def start(url: str) -> None:
    created = call(f"{url}/v1/agents", "POST", AGENT)
    agent = created["id"]
    call(f"{url}/v1/agents/{agent}/train", "POST", {"episodes": 1_000_000})
    wait_for(url, agent, lambda a: a["progress"]["episodes"] >= 15, "15 episodes")
    print(agent)


def check_restart(url: str, agent: str) -> None:
    state = call(f"{url}/v1/agents/{agent}")
    assert state["status"] == "paused", state
    assert "restart" in (state["reason"] or ""), state
    stopped_at = state["progress"]["episodes"]
    kept = episodes(url, agent)
    assert len(kept) == stopped_at >= 15, (len(kept), stopped_at)
    checkpoint = call(f"{url}/v1/agents/{agent}/export")["checkpoint"]
    assert checkpoint["episodes"] == stopped_at, (checkpoint["episodes"], stopped_at)
    # A shutdown parks the trainer at a step boundary, so the checkpoint may hold a part episode.
    assert checkpoint["steps"] >= kept[-1][2], (checkpoint["steps"], kept[-1])
    print(f"docker: after the restart the agent is paused at episode {stopped_at}, "
          f"its {len(kept)} episodes and its checkpoint ({checkpoint['steps']} steps) kept")

    call(f"{url}/v1/agents/{agent}/resume", "POST", {})
    wait_for(url, agent, lambda a: a["progress"]["episodes"] >= stopped_at + 10,
             "10 episodes after the resume")
    call(f"{url}/v1/agents/{agent}/stop", "POST", {})
    wait_for(url, agent, lambda a: a["status"] == "stopped", "the stop")
    resumed = episodes(url, agent)
    assert resumed[:stopped_at] == kept, "the resume rewrote history"

    twin = call(f"{url}/v1/agents", "POST", AGENT)["id"]
    call(f"{url}/v1/agents/{twin}/train", "POST", {"episodes": len(resumed)})
    wait_for(url, twin, lambda a: a["status"] == "finished", "the uninterrupted twin")
    assert episodes(url, twin) == resumed, (episodes(url, twin), resumed)
    print(f"docker: resumed training matches an uninterrupted run over {len(resumed)} episodes")


def main(argv: list[str]) -> None:
    if len(argv) == 3 and argv[1] == "start":
        start(argv[2])
    elif len(argv) == 4 and argv[1] == "check-restart":
        check_restart(argv[2], argv[3])
    else:
        raise SystemExit(__doc__)


if __name__ == "__main__":
    main(sys.argv)
