"""Python client for a Clausal server.

Train interpretable Tsetlin-machine agents on the server's embedded
environments, or on your own Gymnasium environment, which this process
serves to the server over a WebSocket::

    import gymnasium, clausal

    client = clausal.Client("http://127.0.0.1:8080")
    env = gymnasium.make("CartPole-v1")
    agent = client.create_agent(preset="cartpole-tm", env=env)
    summary = agent.train(env, steps=20_000)
    print(agent.evaluate(env, episodes=100)["mean_return"])

Every answer is a typed dict (:mod:`clausal.types`); everything that fails
raises :class:`ClausalError`.
"""

from . import types
from .agent import Agent
from .client import Client
from .envserver import EnvServer
from .errors import ClausalError
from .events import EventStream
from .spec import remote_spec
from .types import (
    ActResponse,
    AgentInfo,
    ClauseReport,
    CompactDecision,
    CompactPolicy,
    Decision,
    Episode,
    Evaluation,
    EvaluationResult,
    Event,
    ExportFile,
    Progress,
    PruneReport,
    Rollout,
    StatusEvent,
)

__all__ = [
    "ActResponse",
    "Agent",
    "AgentInfo",
    "ClausalError",
    "ClauseReport",
    "Client",
    "CompactDecision",
    "CompactPolicy",
    "Decision",
    "EnvServer",
    "Episode",
    "Evaluation",
    "EvaluationResult",
    "Event",
    "EventStream",
    "ExportFile",
    "Progress",
    "PruneReport",
    "Rollout",
    "StatusEvent",
    "remote_spec",
    "types",
]

__version__ = "0.1.0"
