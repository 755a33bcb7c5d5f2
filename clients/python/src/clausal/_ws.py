"""Opening WebSockets to the server, with its refusals as ClausalError."""

from __future__ import annotations

from typing import TYPE_CHECKING

from websockets.exceptions import InvalidHandshake, InvalidStatus, InvalidURI
from websockets.sync.client import ClientConnection, connect

from .errors import ClausalError

if TYPE_CHECKING:
    from .client import Client


def open_socket(client: Client, path: str,
                open_timeout: float | None = 10.0) -> ClientConnection:
    """A WebSocket to ``path`` on the client's server.

    The token goes in the handshake's ``Authorization`` header. A refused
    handshake (401, 404, 409, ...) raises :class:`ClausalError` built from
    the server's error body, and so does a connection that cannot be made
    (see :meth:`ClausalError.from_transport`).
    """
    url = client.ws_url(path)
    try:
        connection = connect(
            url,
            additional_headers=client.auth_headers(),
            open_timeout=open_timeout,
            compression=None,
        )
    except InvalidStatus as e:
        response = e.response
        raise ClausalError.from_body(
            response.status_code, bytes(response.body or b""),
            response.reason_phrase
        ) from None
    except (OSError, InvalidHandshake, InvalidURI) as e:
        raise ClausalError.from_transport(e, url) from e
    # The connection is closed by its owner (EventStream, EnvServer), not by a
    # with block; entering it says so (websockets 17 warns otherwise).
    connection.__enter__()
    return connection
