"""Scoped keys through the Python client, on a server with a master token:
an admin makes a key, the key's client does what it grants and gets
ClausalError for the rest, and revoking it shuts it out."""

from __future__ import annotations

import pytest

import clausal
from conftest import TOKEN, Server
from spec_check import SpecCheckingTransport


def key_client(server: Server, key: str) -> clausal.Client:
    return clausal.Client(server.url, key=key,
                          transport=SpecCheckingTransport())


def test_a_key_does_what_it_grants_and_nothing_more(
        token_server: Server) -> None:
    admin = token_server.client(TOKEN)
    made = admin.create_key("py-reader", ["agents.read"], ["py-team-*"],
                            description="reads", requests_per_minute=600)
    assert made["token"].startswith(made["id"] + ".")
    assert made["status"] == "active"
    assert made["requests_per_minute"] == 600
    mine = admin.create_agent(preset="cartpole-tm", name="py-team-one")
    admin.create_agent(preset="cartpole-tm", name="py-other")
    with key_client(token_server, made["token"]) as reader:
        assert [a.id for a in reader.agents()] == [mine.id]
        assert reader.agent(mine.id).info["name"] == "py-team-one"
        with pytest.raises(clausal.ClausalError) as refused:
            reader.create_agent(preset="cartpole-tm", name="py-team-two")
        assert (refused.value.status, refused.value.code) == (403, "forbidden")
    listed = {k["id"]: k for k in admin.keys()}
    assert "token" not in listed[made["id"]]
    renamed = admin.update_key(made["id"], name="py-reader-2")
    assert renamed["name"] == "py-reader-2"
    entries = admin.audit(key=made["id"])
    assert [(e["route"], e["outcome"]) for e in entries] == [
        ("/v1/agents", "refused")]
    admin.revoke_key(made["id"])
    assert admin.key(made["id"])["status"] == "revoked"
    with key_client(token_server, made["token"]) as reader:
        with pytest.raises(clausal.ClausalError) as gone:
            reader.agents()
        assert (gone.value.status, gone.value.code) == (401, "unauthorized")


def test_a_token_and_a_key_together_are_refused() -> None:
    with pytest.raises(ValueError):
        clausal.Client("http://127.0.0.1:1", "a", key="b")
