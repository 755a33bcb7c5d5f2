"""Round trips through a client generated from openapi.yaml (openapi-python-client).

Against a live server (its base URL is the first argument), with the generated package importable:

* every preset, read through the generated models and written back (`from_dict` then `to_dict`), is
  the JSON the server sent, and an agent created from that written-back configuration has it as its
  resolved configuration;
* an export file of a trained agent survives the same trip field for field, and the written-back
  file imports into an agent whose own export has the same checkpoint.

A field the contract does not name (with `additionalProperties: false`) is dropped by the generated
models, so any such field fails the comparison: the contract types the configuration in full.
"""

from __future__ import annotations

import json
import sys
import time
from datetime import datetime
from typing import Any

import httpx
from clausal_api.api.agents import create_agent, get_agent
from clausal_api.api.system import list_presets
from clausal_api.api.training import train_agent
from clausal_api.api.transfer import export_agent, import_agent
from clausal_api.client import Client
from clausal_api.models import (
    Agent,
    AgentConfig,
    CreateAgent,
    ErrorResponse,
    ExportFile,
    PresetName,
    TrainEpisodes,
)


def instant(value: Any) -> datetime | None:
    """The time a JSON string names, if it is an RFC 3339 date-time."""
    if not isinstance(value, str) or "T" not in value:
        return None
    try:
        return datetime.fromisoformat(value.replace("Z", "+00:00"))
    except ValueError:
        return None


def differences(sent: Any, back: Any, path: str = "") -> list[str]:
    """Where two JSON values differ, as paths (empty when they are equal; a date-time written back
    in another RFC 3339 spelling of the same instant is equal)."""
    if isinstance(sent, dict) and isinstance(back, dict):
        found: list[str] = []
        for key in sorted(set(sent) | set(back)):
            if key not in back:
                found.append(f"{path}.{key} lost")
            elif key not in sent:
                found.append(f"{path}.{key} added")
            else:
                found += differences(sent[key], back[key], f"{path}.{key}")
        return found
    if isinstance(sent, list) and isinstance(back, list):
        if len(sent) != len(back):
            return [f"{path} has {len(back)} items, not {len(sent)}"]
        return [d for i, (a, b) in enumerate(zip(sent, back)) for d in differences(a, b, f"{path}[{i}]")]
    if instant(sent) is not None and instant(sent) == instant(back):
        return []
    if sent != back or isinstance(sent, bool) != isinstance(back, bool):
        return [f"{path}: {sent!r} became {back!r}"]
    return []


def expect_same(what: str, sent: Any, back: Any) -> None:
    """Fails with every difference between what the server sent and what came back."""
    found = differences(sent, back)
    if found:
        sys.exit(f"{what} did not survive the generated client:\n  " + "\n  ".join(found[:20]))


def presets_round_trip(client: Client) -> int:
    """Every preset through the models and back, and into an agent; the number checked."""
    response = list_presets.sync_detailed(client=client, limit=1000)
    page = response.parsed
    assert page is not None and not isinstance(page, ErrorResponse), response.content
    sent = json.loads(response.content)["items"]
    assert len(page.items) == len(sent), "the generated client lost presets"
    for model, original in zip(page.items, sent):
        expect_same(f"preset {original['name']}", original, model.to_dict())
        config = AgentConfig.from_dict(model.config.to_dict())
        created = create_agent.sync_detailed(client=client, body=CreateAgent(config=config))
        assert created.status_code == 201, (original["name"], created.content)
        agent = created.parsed
        assert isinstance(agent, Agent) and isinstance(agent.config, AgentConfig)
        expect_same(f"agent of preset {original['name']}", original["config"], agent.config.to_dict())
    return len(sent)


def wait_finished(client: Client, agent_id: str) -> None:
    """Waits (bounded) until a training request has finished."""
    deadline = time.monotonic() + 300
    while True:
        agent = get_agent.sync(agent_id, client=client)
        assert isinstance(agent, Agent), agent
        if agent.status == "finished":
            return
        assert time.monotonic() < deadline, f"agent {agent_id} did not finish: {agent.status}"
        time.sleep(0.1)


def export_round_trip(client: Client, raw: httpx.Client) -> None:
    """A trained agent's export through the models and back, then imported."""
    body = CreateAgent(preset=PresetName.CARTPOLE_TM, name="round-trip")
    created = create_agent.sync(client=client, body=body)
    assert isinstance(created, Agent), created
    trained = train_agent.sync_detailed(created.id, client=client, body=TrainEpisodes(episodes=3))
    assert trained.status_code == 202, trained.content
    wait_finished(client, created.id)
    response = export_agent.sync_detailed(created.id, client=client)
    model = response.parsed
    assert isinstance(model, ExportFile), response.content
    sent = json.loads(response.content)
    back = model.to_dict()
    expect_same("the export file", sent, back)
    imported = import_agent.sync_detailed(client=client, body=ExportFile.from_dict(back))
    assert imported.status_code == 201, imported.content
    assert isinstance(imported.parsed, Agent)
    again = raw.get(f"/v1/agents/{imported.parsed.id}/export").json()
    expect_same("the imported agent's checkpoint", sent["checkpoint"], again["checkpoint"])


def main() -> None:
    """Runs both round trips against the server at argv[1]."""
    base = sys.argv[1]
    client = Client(base_url=base, raise_on_unexpected_status=True, timeout=httpx.Timeout(120.0))
    with httpx.Client(base_url=base, timeout=120.0) as raw:
        checked = presets_round_trip(client)
        export_round_trip(client, raw)
    print(f"generated client: {checked} presets and an export file round-trip without losing a field")


if __name__ == "__main__":
    main()
