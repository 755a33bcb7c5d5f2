"""The one exception the client raises for what failed or was refused."""

from __future__ import annotations

import json
from typing import Any

import httpx
from websockets.exceptions import InvalidHandshake, InvalidURI


class ClausalError(Exception):
    """A request the server refused, a job that did not finish, or a server
    that could not be reached.

    ``status`` is the HTTP status (0 when the error did not come with one:
    a job that ended otherwise than ``finished``, a lost environment
    connection, a transport failure), ``code`` a machine-readable code and
    ``message`` its explanation. ``reason_code`` is the server's reason for
    where it put the agent (``environment_lost``, ``training_panicked``,
    ...) when a job ended otherwise than ``finished``, else ``None``.

    The server's codes are ``not_found``, ``invalid_state``, ... (its error
    body; a body that is not the server's error shape gives ``http_error``
    and its text as the message) and, for a reply the server refused on the
    environment connection, ``invalid_observation``, ``timeout``, ....
    The client's own are ``job_paused``, ``job_stopped``, ``job_failed``
    (the job's end), ``no_environment`` (a remote agent with no client to
    step its environment), ``environment_disconnected``, and for transport
    failures ``invalid_url``, ``unreachable``, ``timeout``,
    ``handshake_failed`` and ``transport_error``, whose ``__cause__`` is the
    original exception.
    """

    status: int
    code: str
    message: str
    reason_code: str | None

    def __init__(self, status: int, code: str, message: str,
                 reason_code: str | None = None) -> None:
        super().__init__(status, code, message)
        self.status = status
        self.code = code
        self.message = message
        self.reason_code = reason_code

    def __str__(self) -> str:
        code = self.code
        if self.reason_code is not None:
            code = f"{code} ({self.reason_code})"
        if self.status:
            return f"{self.status} {code}: {self.message}"
        return f"{code}: {self.message}"

    @classmethod
    def from_body(cls, status: int, body: bytes | str,
                  reason: str = "") -> ClausalError:
        """The error of a response with this status and body.

        The server's errors read ``{"error": {"code", "message"}}``; any
        other body (a proxy's HTML page, an empty body) still gives an
        error, with the code ``http_error`` and the body's text (or the
        reason phrase when the body is empty) as its message.
        """
        text = (body.decode("utf-8", errors="replace")
                if isinstance(body, bytes) else body)
        parsed: Any
        try:
            parsed = json.loads(text)
        except ValueError:
            parsed = None
        if isinstance(parsed, dict):
            error = parsed.get("error")
            if isinstance(error, dict):
                code = error.get("code")
                message = error.get("message")
                if isinstance(code, str) and isinstance(message, str):
                    return cls(status, code, message)
        message = text.strip() or reason or f"HTTP {status}"
        return cls(status, "http_error", message)

    @classmethod
    def from_transport(cls, error: Exception, target: str) -> ClausalError:
        """The error of an exchange with ``target`` (a URL, or a method and
        a URL) that failed below HTTP with ``error``.

        The code is ``timeout`` for a timeout, ``invalid_url`` for a URL
        that cannot be used, ``unreachable`` for a connection that could
        not be made (refused, unknown host), ``handshake_failed`` for a
        WebSocket handshake that was not a server's answer, and
        ``transport_error`` for anything else. Raise it ``from error``.
        """
        code: str
        if isinstance(error, (httpx.TimeoutException, TimeoutError)):
            code, what = "timeout", f"{target} timed out"
        elif isinstance(error, (httpx.InvalidURL, httpx.UnsupportedProtocol,
                                InvalidURI)):
            code, what = "invalid_url", f"cannot use the URL of {target}"
        elif isinstance(error, (httpx.ConnectError, OSError)):
            code, what = "unreachable", f"cannot reach {target}"
        elif isinstance(error, InvalidHandshake):
            code, what = ("handshake_failed",
                          f"the WebSocket handshake with {target} failed")
        else:
            code, what = "transport_error", f"{target} failed"
        detail = str(error) or type(error).__name__
        return cls(0, code, f"{what}: {detail}")
