"""The typed answers (clausal.types) against openapi.yaml, and what a type
checker makes of them (no server).

Every TypedDict must have its schema's keys, the same required ones and,
key by key, the schema's type (an enumeration as the same Literal, a
nullable field as ``... | None``, a reference as the referenced schema's
TypedDict), so that neither can change without the other. The methods
that return them must return the route's schema. And mypy must refuse a
misspelt key.
"""

from __future__ import annotations

import re
import subprocess
import sys
import types
from pathlib import Path
from typing import Any, Literal, Union

import pytest
import yaml

# typing_extensions' versions read its NotRequired and TypedDict, which
# clausal.types uses on Python 3.10.
from typing_extensions import (
    get_args,
    get_origin,
    get_type_hints,
    is_typeddict,
)

import clausal
import clausal.types as answers

SPEC: dict[str, Any] = yaml.safe_load(
    (Path(__file__).resolve().parents[3] / "openapi.yaml").read_text())
SCHEMAS: dict[str, Any] = SPEC["components"]["schemas"]

#: TypedDicts named otherwise than their schema.
RENAMED = {"AgentInfo": "Agent"}

#: Schemas the client leaves plain dictionaries.
UNTYPED = {"AgentConfig"}

#: The TypedDicts of clausal.types, by their schema's name.
TYPED: dict[str, Any] = {
    RENAMED.get(name, name): value
    for name, value in vars(answers).items()
    if is_typeddict(value) and not name.startswith("_")
}

#: The enumerations and unions of clausal.types, by their schema's name.
ALIASES: dict[str, Any] = {
    name: value
    for name, value in vars(answers).items()
    if get_origin(value) in (Literal, Union)
}

#: A type, as both sides are compared: a tuple of a kind and its details.
Shape = tuple[Any, ...]


def union(shapes: list[Shape]) -> Shape:
    """The union of shapes, nested unions flattened."""
    members: set[Shape] = set()
    for shape in shapes:
        members |= shape[1] if shape[0] == "union" else {shape}
    return next(iter(members)) if len(members) == 1 else (
        "union", frozenset(members))


PRIMITIVES = {"string": ("str",), "integer": ("int",), "number": ("float",),
              "boolean": ("bool",), "null": ("null",), "object": ("object",)}


def schema_shape(schema: dict[str, Any]) -> Shape:
    """The shape of an openapi.yaml schema (a property's, or a whole one)."""
    if "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[-1]
        target = SCHEMAS[name]
        primitive = target.get("type") in PRIMITIVES and "properties" not in target
        if "enum" in target or "oneOf" in target or primitive:
            return schema_shape(target)  # an alias or a constrained value
        if name in UNTYPED:
            return ("object",)
        assert name in TYPED, f"no TypedDict for the schema {name}"
        return ("ref", name)
    if "oneOf" in schema:
        return union([schema_shape(s) for s in schema["oneOf"]])
    kinds = schema.get("type")
    kinds = kinds if isinstance(kinds, list) else [kinds]
    if "enum" in schema:
        values = [v for v in schema["enum"] if v is not None]
        nullable = None in schema["enum"] or "null" in kinds
        literal: Shape = ("literal", frozenset(values))
        return union([literal, ("null",)]) if nullable else literal
    shapes: list[Shape] = []
    for kind in kinds:
        if kind == "array":
            shapes.append(("list", schema_shape(schema["items"])))
        elif kind is None:
            shapes.append(("any",))
        else:
            shapes.append(PRIMITIVES[kind])
    return union(shapes)


def annotation_shape(annotation: Any) -> Shape:
    """The shape of a TypedDict field's (or an alias's) annotation."""
    simple = {str: ("str",), int: ("int",), float: ("float",),
              bool: ("bool",), type(None): ("null",), Any: ("any",)}
    if annotation in simple:
        return simple[annotation]
    if is_typeddict(annotation):
        return ("ref", RENAMED.get(annotation.__name__, annotation.__name__))
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Literal:
        return ("literal", frozenset(args))
    if origin in (Union, types.UnionType):
        return union([annotation_shape(a) for a in args])
    if origin is list:
        return ("list", annotation_shape(args[0]))
    if origin is dict and args == (str, Any):
        return ("object",)
    raise AssertionError(f"an annotation the test cannot read: {annotation}")


def object_schema(schema: dict[str, Any]) -> tuple[dict[str, Any], set[str]]:
    """An object schema's properties and required keys, its allOf parts
    merged."""
    if "$ref" in schema:
        return object_schema(SCHEMAS[schema["$ref"].rsplit("/", 1)[-1]])
    properties = dict(schema.get("properties", {}))
    required = set(schema.get("required", []))
    for part in schema.get("allOf", []):
        more, also = object_schema(part)
        properties.update(more)
        required |= also
    return properties, required


def test_every_typed_dict_has_a_schema() -> None:
    assert set(TYPED) - set(SCHEMAS) == set()
    assert set(ALIASES) - set(SCHEMAS) == set()
    # The answers the README names are there.
    for name in ("Agent", "Progress", "RemoteConnection", "PolicySummary",
                 "EvaluationResult", "Decision", "ActionExplanation",
                 "Rollout", "RolloutFrame", "CompactPolicy", "PruneReport",
                 "Episode", "StatusEvent", "EpisodeEvent", "EvaluationEvent"):
        assert name in TYPED


@pytest.mark.parametrize("name", sorted(TYPED))
def test_typed_dict_matches_its_schema(name: str) -> None:
    typed = TYPED[name]
    properties, required = object_schema(SCHEMAS[name])
    hints = get_type_hints(typed)
    assert set(hints) == set(properties), "keys"
    assert set(typed.__required_keys__) == required, "required keys"
    for key, annotation in hints.items():
        assert annotation_shape(annotation) == schema_shape(
            properties[key]), f"the type of {key!r}"


@pytest.mark.parametrize("name", sorted(ALIASES))
def test_alias_matches_its_schema(name: str) -> None:
    assert annotation_shape(ALIASES[name]) == schema_shape(SCHEMAS[name])


def response_schema(path: str, method: str, status: str) -> dict[str, Any]:
    response = SPEC["paths"][path][method]["responses"][status]
    if "$ref" in response:
        response = SPEC["components"]["responses"][
            response["$ref"].rsplit("/", 1)[-1]]
    schema: dict[str, Any] = response["content"]["application/json"][
        "schema"]
    return schema


def page_items(path: str) -> dict[str, Any]:
    """The schema of a list route's items."""
    properties, _ = object_schema(response_schema(path, "get", "200"))
    return {"type": "array", "items": properties["items"]["items"]}


AGENT = "/v1/agents/{id}"

#: Each method that returns an answer, and the schema of its route's answer.
METHODS = [
    (clausal.Client.health, response_schema("/v1/health", "get", "200")),
    (clausal.Client.environments, page_items("/v1/environments")),
    (clausal.Client.presets, page_items("/v1/presets")),
    (clausal.Agent.refresh, response_schema(AGENT, "get", "200")),
    (clausal.Agent.wait, response_schema(AGENT, "get", "200")),
    (clausal.Agent.train, response_schema(AGENT + "/train", "post", "202")),
    (clausal.Agent.pause, response_schema(AGENT + "/pause", "post", "202")),
    (clausal.Agent.resume, response_schema(AGENT + "/resume", "post", "202")),
    (clausal.Agent.stop, response_schema(AGENT + "/stop", "post", "202")),
    (clausal.Agent.episodes, page_items(AGENT + "/episodes")),
    (clausal.Agent.evaluations, page_items(AGENT + "/evaluations")),
    (clausal.Agent.evaluate,
     response_schema(AGENT + "/evaluate", "post", "200")),
    (clausal.Agent.act, response_schema(AGENT + "/act", "post", "200")),
    (clausal.Agent.rollout, response_schema(AGENT + "/rollout", "get", "200")),
    (clausal.Agent.clauses, response_schema(AGENT + "/clauses", "get", "200")),
    (clausal.Agent.build_policy,
     response_schema(AGENT + "/policy", "post", "200")),
    (clausal.Agent.export, response_schema(AGENT + "/export", "get", "200")),
    (clausal.Agent.verify, response_schema(AGENT + "/verify", "post", "200")),
    (clausal.Client.create_key, response_schema("/v1/keys", "post", "201")),
    (clausal.Client.keys, page_items("/v1/keys")),
    (clausal.Client.key, response_schema("/v1/keys/{id}", "get", "200")),
    (clausal.Client.update_key,
     response_schema("/v1/keys/{id}", "patch", "200")),
    (clausal.Client.audit, page_items("/v1/audit")),
]


@pytest.mark.parametrize("method, schema", METHODS,
                         ids=[m.__qualname__ for m, _ in METHODS])
def test_method_returns_its_routes_schema(
    method: Any, schema: dict[str, Any]
) -> None:
    # The modules import their types for the type checker only, so the
    # return annotation is read in clausal.types.
    annotation = eval(method.__annotations__["return"], vars(answers))
    assert annotation_shape(annotation) == schema_shape(schema)


#: A module whose marked lines are errors for mypy (the expected words after
#: ``# error:``).
MISTAKES = '''\
import clausal

def mistakes(agent: clausal.Agent, event: clausal.Event) -> None:
    agent.evaluate(episodes=3)["mean_retrun"]  # error: "mean_retrun"
    agent.info["progress"]["stepz"]  # error: "stepz"
    agent.act([0.0], policy="full")["scores"]  # error: "scores"
    agent.policy(format="python")["fidelity"]  # error: for "str"
    agent.policy()["rules"]  # error: "rules"
    agent.rollout()["frames"][0]["qvalues"]  # error: "qvalues"
    agent.episodes()[0]["retrun"]  # error: "retrun"
    agent.evaluate(policy="fastest")  # error: "Literal['fastest']"
    if event["type"] == "status":
        event["mean_return"]  # error: "mean_return"
'''

#: The same, spelt right: mypy --strict finds nothing.
RIGHT = '''\
import clausal

def right(agent: clausal.Agent, event: clausal.Event) -> list[object]:
    seen: list[object] = [
        agent.evaluate(episodes=3)["mean_return"] + 1.0,
        agent.info["progress"]["steps"] + 1,
        agent.act([0.0], policy="full")["q_values"][0] + 1.0,
        agent.act([0.0], policy="compact")["scores"],
        agent.act([0.0])["action_name"].upper(),
        agent.policy(format="python").splitlines(),
        agent.policy()["fidelity"] + 1.0,
        agent.rollout()["frames"][0]["q_values"],
        agent.episodes()[0]["return"] + 1.0,
        agent.evaluate(policy="compact")["returns"],
    ]
    remote = agent.info.get("remote")
    if remote is not None:
        seen.append(remote["connected"])
    if event["type"] == "status":
        seen.append(event["reason_code"])
    return seen
'''


def test_mypy_refuses_misspelt_keys(tmp_path: Path) -> None:
    (tmp_path / "mistakes.py").write_text(MISTAKES)
    (tmp_path / "right.py").write_text(RIGHT)
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--no-error-summary",
         "--show-error-codes", "--cache-dir", str(tmp_path / "cache"),
         "mistakes.py", "right.py"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600)
    errors: dict[tuple[str, int], list[str]] = {}
    for line in result.stdout.splitlines():
        found = re.match(r"(\w+)\.py:(\d+): error: (.*)", line)
        if found:
            key = (found.group(1), int(found.group(2)))
            errors.setdefault(key, []).append(found.group(3))
    assert not [k for k in errors if k[0] == "right"], result.stdout
    expected = {
        number: line.split("# error: ")[1]
        for number, line in enumerate(MISTAKES.splitlines(), 1)
        if "# error: " in line
    }
    assert {n for f, n in errors if f == "mistakes"} == set(expected), (
        result.stdout + result.stderr)
    for number, words in expected.items():
        assert any(words in e for e in errors["mistakes", number]), (
            number, errors["mistakes", number])
