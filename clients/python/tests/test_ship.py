"""Shipping a policy through the client: the exported Python decides as
``act`` does, and a verification's counterexample reproduces with ``act``."""

from __future__ import annotations

import importlib.util
import random
from pathlib import Path
from types import ModuleType

import clausal


def load(source: str, path: Path) -> ModuleType:
    """The exported module, imported from a file."""
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("exported", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_export_and_verify(client: clausal.Client, tmp_path: Path) -> None:
    agent = client.create_agent(preset="cartpole-tm", config={
        "approximator": {"tm": {"clauses": 40, "T": 80},
                         "value": {"clauses": 40, "T": 80}},
        "training": {"learning_starts": 100},
    })
    try:
        agent.train(steps=3000, progress=False)
        assert agent.wait()["status"] == "finished"
        module = load(agent.export_policy(format="python"),
                      tmp_path / "exported.py")
        rng = random.Random(3)
        for _ in range(300):
            obs = [rng.uniform(-2.4, 2.4), rng.uniform(-3, 3),
                   rng.uniform(-0.2, 0.2), rng.uniform(-3, 3)]
            decision = agent.act(obs, policy="full")
            assert module.act(obs) == decision["action"]
            assert module.q_values(obs) == decision["q_values"]
        assert "clausal_act" in agent.export_policy(format="c")

        region = {"pole_angle": (0.05, 0.2095),
                  "pole_angular_velocity": (0.5, None)}
        answer = agent.verify(region, q_margin_at_least=1e9)
        assert answer["holds"] is False
        assert answer["cells"] >= answer["cells_checked"] >= 1
        again = agent.act(answer["counterexample"], policy="full")
        assert again["action"] == answer["action"]
        assert again["q_values"] == answer["q_values"]
        held = agent.verify(region, q_margin_at_least=0.0)
        assert held["holds"] is True
        try:
            agent.verify(region, never=["jump"])
        except clausal.ClausalError as e:
            assert e.status == 422 and "jump" in e.message
        else:
            raise AssertionError("an unknown action is refused")
    finally:
        agent.delete()
