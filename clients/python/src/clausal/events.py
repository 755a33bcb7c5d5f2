"""Iterating over the server's event streams."""

from __future__ import annotations

import json
from collections.abc import Iterator
from types import TracebackType
from typing import TYPE_CHECKING, cast

from websockets.exceptions import ConnectionClosed

from ._ws import open_socket

if TYPE_CHECKING:
    from .client import Client
    from .types import Event


class EventStream(Iterator["Event"]):
    """The JSON events of a WebSocket stream, until it closes.

    Each is a :data:`clausal.types.Event`: a dict whose ``type`` tells which
    (``episode``, ``evaluation``, ``status``, ...). The connection opens
    when the stream is made (so no event after that is missed; one that
    cannot be made raises :class:`ClausalError`) and closes when iteration
    ends, on :meth:`close`, or on leaving a ``with`` block. With a
    ``timeout``, waiting longer than that for one event raises
    :class:`TimeoutError`.
    """

    def __init__(self, client: Client, path: str,
                 timeout: float | None = None) -> None:
        self.timeout = timeout
        self._conn = open_socket(client, path)

    def __iter__(self) -> EventStream:
        return self

    def __next__(self) -> Event:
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
                return cast("Event", event)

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
