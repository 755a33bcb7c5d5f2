"""``python -m clausal train``: train an agent on a Gymnasium env run here.

Creates an agent (or attaches to one), trains it with the Gymnasium
environment stepped in this process, evaluates it and prints a JSON
summary on stdout. A job that does not finish, or any other error, is
printed on stderr with exit code 1.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from typing import Any

from .client import Client
from .errors import ClausalError


def parser() -> argparse.ArgumentParser:
    """The command line."""
    top = argparse.ArgumentParser(
        prog="python -m clausal",
        description="Client of a Clausal server.")
    commands = top.add_subparsers(dest="command", required=True)
    train = commands.add_parser(
        "train",
        help="train an agent on a Gymnasium environment stepped here",
        description=(
            "Creates a remote agent (or attaches to --agent), trains it with "
            "the Gymnasium environment --gym-id stepped in this process, "
            "evaluates it and prints a JSON summary."))
    train.add_argument(
        "--url",
        default=os.environ.get("CLAUSAL_URL", "http://127.0.0.1:8080"),
        help="the server (default $CLAUSAL_URL or http://127.0.0.1:8080)")
    train.add_argument(
        "--token", default=os.environ.get("CLAUSAL_TOKEN"),
        help="bearer token (default $CLAUSAL_TOKEN)")
    train.add_argument("--gym-id", required=True,
                       help="a registered Gymnasium id, e.g. CartPole-v1")
    which = train.add_mutually_exclusive_group()
    which.add_argument("--agent", help="train this existing agent")
    which.add_argument(
        "--preset",
        help="create the agent from this preset (default auto-tm, derived "
             "from the environment's spaces)")
    train.add_argument(
        "--config", type=_json_object,
        help="config of the new agent, as JSON (merged into --preset)")
    train.add_argument("--name", help="name of the new agent")
    train.add_argument(
        "--seed", type=int,
        help="seed of the new agent (config 'seed'); with --agent, the seed "
             "of the final evaluation")
    train.add_argument(
        "--eval-seed", type=int,
        help="seed of the final evaluation (default the agent's eval seed)")
    budget = train.add_mutually_exclusive_group(required=True)
    budget.add_argument("--steps", type=_positive, help="steps to train")
    budget.add_argument("--episodes", type=_positive, help="episodes to train")
    train.add_argument("--eval-every", type=int,
                       help="evaluate every this many episodes while training")
    train.add_argument(
        "--eval-episodes", type=int, default=100,
        help="episodes of the final evaluation (default 100; 0 skips it)")
    bar = train.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true",
                     default=None, help="always draw a progress bar")
    bar.add_argument("--no-progress", dest="progress", action="store_false",
                     help="never draw a progress bar")
    return top


def _json_object(text: str) -> dict[str, Any]:
    try:
        value = json.loads(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"not JSON: {e}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("must be a JSON object")
    return value


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return value


def train(args: argparse.Namespace) -> int:
    """Runs ``train``; returns the exit code."""
    import gymnasium

    new_only = args.config is not None or args.name is not None
    if args.agent is not None and new_only:
        print("error: --config and --name are for a new agent, not --agent",
              file=sys.stderr)
        return 2
    env = gymnasium.make(args.gym_id)
    eval_seed = args.eval_seed
    try:
        with Client(args.url, args.token) as client:
            if args.agent is not None:
                agent = client.agent(args.agent)
                if eval_seed is None:
                    eval_seed = args.seed
            else:
                config = dict(args.config or {})
                if args.seed is not None:
                    config["seed"] = args.seed
                agent = client.create_agent(
                    preset=args.preset, config=config, env=env, name=args.name)
            print(f"training agent {agent.id}", file=sys.stderr)
            summary = agent.train(
                env, steps=args.steps, episodes=args.episodes,
                eval_every=args.eval_every, progress=args.progress)
            evaluation = None
            if args.eval_episodes > 0:
                evaluation = agent.evaluate(
                    env, episodes=args.eval_episodes, seed=eval_seed)
    except ClausalError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    finally:
        env.close()
    print(json.dumps({"agent": summary, "evaluation": evaluation}, indent=2))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m clausal``."""
    args = parser().parse_args(argv)
    try:
        if args.command == "train":
            return train(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return 2  # pragma: no cover - argparse requires a command
