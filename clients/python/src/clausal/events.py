"""Iterating over the server's event streams."""

from __future__ import annotations

import json
from collections.abc import Iterator
from types import TracebackType
from typing import TYPE_CHECKING, Any

from websockets.exceptions import ConnectionClosed

from ._ws import open_socket

if TYPE_CHECKING:
    from .client import Client


class EventStream(Iterator[dict[str, Any]]):
    """The JSON events of a WebSocket stream, as dicts, until it closes.

    The connection opens when the stream is made (so no event after that
    is missed) and closes when iteration ends, on :meth:`close`, or on
    leaving a ``with`` block. With a ``timeout``, waiting longer than that
    for one event raises :class:`TimeoutError`.
    """

    def __init__(self, client: Client, path: str,
                 timeout: float | None = None) -> None:
        self.timeout = timeout
        self._conn = open_socket(client, path)

    def __iter__(self) -> EventStream:
        return self

    def __next__(self) -> dict[str, Any]:
        while True:
            try:
                raw = self._conn.recv(timeout=self.timeout)
            except ConnectionClosed:
                raise StopIteration from None
            try:
                event = json.loads(raw)
            except ValueError:
                continue
            if isinstance(event, dict):
                return event

    def close(self) -> None:
        """Closes the connection."""
        self._conn.close()

    def __enter__(self) -> EventStream:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
