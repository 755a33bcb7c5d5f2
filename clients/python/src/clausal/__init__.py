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
"""

from .agent import Agent
from .client import Client
from .envserver import EnvServer
from .errors import ClausalError
from .events import EventStream
from .spec import remote_spec

__all__ = [
    "Agent",
    "ClausalError",
    "Client",
    "EnvServer",
    "EventStream",
    "remote_spec",
]

__version__ = "0.1.0"
