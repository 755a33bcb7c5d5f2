"""Fixtures: live Clausal servers (the binary at $CLAUSAL_BIN) on free ports.

The servers start on first use, once per session, so the tests that need
none run without a binary. Each server gets a data directory of its own and
is killed at the end of the session, whatever happened.
"""

from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest

import clausal
from spec_check import SpecCheckingTransport

REPO = Path(__file__).resolve().parents[3]
TOKEN = "secret"

#: Clausal's default thermometer ranges for CartPole (src/encode/ranges.rs). A
#: remote environment's default ranges are its declared bounds, and
#: CartPole's velocities are unbounded, so remote CartPole agents get these
#: explicitly; the exactness test gives them to the embedded agent as well.
CARTPOLE_RANGES = [[-2.4, 2.4], [-3.0, 3.0], [-0.2095, 0.2095], [-3.5, 3.5]]


def cartpole_config(seed: int) -> dict[str, Any]:
    """A merge patch over ``cartpole-tm``: the seed, explicit ranges, and an
    evaluation budget (so that remote and embedded agents are also seen to
    skip the same evaluations)."""
    return {
        "seed": seed,
        "approximator": {"encoder": {"ranges": {"explicit": CARTPOLE_RANGES}}},
        "selection": {"eval_share": 1.0},
    }


@dataclass
class Server:
    """A running ``clausal serve``."""

    url: str
    token: str | None
    process: subprocess.Popen[bytes]
    log: Path

    def client(self, token: str | None = None) -> clausal.Client:
        """A client whose every HTTP exchange is checked against openapi.yaml."""
        return clausal.Client(self.url, token, transport=SpecCheckingTransport())

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(10)


def binary() -> Path:
    """The server binary: $CLAUSAL_BIN, else the repo's release build."""
    given = os.environ.get("CLAUSAL_BIN")
    return Path(given) if given else REPO / "target" / "release" / "clausal"


def start_server(tmp: Path, token: str | None = None) -> Server:
    """Starts a server and waits (at most 60 s) until its health answers."""
    path = binary()
    if not path.is_file():
        pytest.fail(
            f"no server binary at {path}: build it (cargo build "
            "--release) or set CLAUSAL_BIN"
        )
    data = tmp / "data"
    data.mkdir()
    log = tmp / "server.log"
    command = [
        str(path),
        "serve",
        # Port 0: the server binds a free port itself and prints it, so no
        # port is chosen here and raced for.
        "--addr",
        "127.0.0.1:0",
        "--data-dir",
        str(data),
        "--workers",
        "2",
        # Remote policy builds step 200-odd episodes over the socket.
        "--request-timeout-s",
        "300",
    ]
    if token is not None:
        command += ["--token", token]
    env = {k: v for k, v in os.environ.items() if k != "CLAUSAL_TOKEN"}
    with open(log, "wb") as out:
        process = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=out, env=env
        )
    assert process.stdout is not None
    # The one line the server writes to stdout: "listening on http://…".
    line = process.stdout.readline().decode().strip()
    prefix = "listening on "
    if not line.startswith(prefix):
        process.kill()
        process.wait(10)
        pytest.fail(
            f"the server printed {line!r} instead of its address:\n"
            + log.read_text(errors="replace")
        )
    server = Server(line[len(prefix):], token, process, log)
    deadline = time.monotonic() + 60
    try:
        while True:
            if process.poll() is not None:
                pytest.fail(
                    f"the server exited with {process.returncode}:\n"
                    + log.read_text(errors="replace")
                )
            try:
                if (
                    httpx.get(f"{server.url}/v1/health", timeout=1).status_code
                    == 200
                ):
                    return server
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline:
                pytest.fail(
                    "the server did not answer within 60 s:\n"
                    + log.read_text(errors="replace")
                )
            time.sleep(0.1)
    except BaseException:
        server.stop()
        raise


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A server without a token."""
    running = start_server(tmp_path_factory.mktemp("server"))
    try:
        yield running
    finally:
        running.stop()


@pytest.fixture(scope="session")
def token_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A server started with ``--token secret``."""
    running = start_server(tmp_path_factory.mktemp("token-server"), TOKEN)
    try:
        yield running
    finally:
        running.stop()


@pytest.fixture
def client(server: Server) -> Iterator[clausal.Client]:
    """A client of the tokenless server."""
    with server.client() as c:
        yield c
