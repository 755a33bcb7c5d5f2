"""The agents the contract test needs on its server (tests/contract/schemathesis.sh).

``agents.py BASE before``: waits for the server, then makes agents of every kind for schemathesis to
find (each approximator, a remote environment), the embedded ones trained a few episodes so that every
per-agent metric has a value.

``agents.py BASE after``: makes sure one agent is finished for the metrics check. Schemathesis learns
agent ids from the answers it gets (Location, lists) and may have retrained or deleted those made
before, so one more is trained to the end if none is finished (room made first, in case the fuzzing
filled the server).
"""

from __future__ import annotations

import json
import sys
import time
import urllib.request
from typing import Any

SMALL = {"clauses": 40, "T": 80}
TRAINED = [
    {"preset": "cartpole-tm"},
    {"preset": "cartpole-dqn"},
    {"preset": "cartpole-thesis-rtm-er", "config": {"approximator": {"tm": SMALL}}},
    {"preset": "auto-tm", "config": {"env": "Acrobot-v1", "approximator": {"tm": SMALL}}},
    {"preset": "auto-tm", "config": {"approximator": {
        "kind": "multi_output",
        "encoder": {"kind": "thermometer", "bins": 8, "ranges": "default", "warmup_steps": None},
        "tm": SMALL}}},
]
REMOTE = {"preset": "auto-tm", "config": {"env": "Drift-v0", "remote": {
    "observations": [{"name": "x", "low": -1.0, "high": 1.0}, {"name": "v"}],
    "actions": ["left", "right"], "max_episode_steps": 200}}}


def call(base: str, path: str, body: Any = None, method: str | None = None) -> Any:
    """One request; its JSON answer (None when empty)."""
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(base + path, data=data, method=method,
                                     headers={"content-type": "application/json"})
    text = urllib.request.urlopen(request, timeout=30).read()
    return json.loads(text) if text else None


def wait_finished(base: str, agents: list[str]) -> None:
    """Waits (bounded) until every agent of `agents` is finished."""
    deadline = time.monotonic() + 300
    while any(call(base, f"/v1/agents/{a}")["status"] != "finished" for a in agents):
        if time.monotonic() > deadline:
            sys.exit("the agents did not finish their few episodes")
        time.sleep(0.1)


def before(base: str) -> None:
    """The agents schemathesis finds."""
    for _ in range(200):
        try:
            urllib.request.urlopen(base + "/v1/health", timeout=1)
            break
        except OSError:
            time.sleep(0.05)
    else:
        sys.exit("server did not start")
    trained = [call(base, "/v1/agents", a)["id"] for a in TRAINED]
    call(base, "/v1/agents", REMOTE)
    for agent in trained:
        call(base, f"/v1/agents/{agent}/train", {"episodes": 3, "eval_every": 3, "eval_episodes": 2})
    wait_finished(base, trained)


def after(base: str) -> None:
    """One finished agent for the metrics check."""
    if call(base, "/v1/agents?status=finished")["items"]:
        return
    for other in call(base, "/v1/agents?limit=1")["items"]:
        call(base, f"/v1/agents/{other['id']}", method="DELETE")
    agent = call(base, "/v1/agents", {"preset": "cartpole-dqn"})["id"]
    call(base, f"/v1/agents/{agent}/train", {"episodes": 2})
    wait_finished(base, [agent])


if __name__ == "__main__":
    {"before": before, "after": after}[sys.argv[2]](sys.argv[1])
