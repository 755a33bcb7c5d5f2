"""The one exception the client raises for what a Clausal server refused."""

from __future__ import annotations

import json
from typing import Any


class ClausalError(Exception):
    """A request the server answered with an error.

    ``status`` is the HTTP status (0 when the error did not come with one,
    such as a lost environment connection), ``code`` the server's
    machine-readable code (``not_found``, ``invalid_state``, ...) and
    ``message`` its explanation. A body that is not the server's error
    shape gives the code ``http_error`` and its text as the message.
    """

    status: int
    code: str
    message: str

    def __init__(self, status: int, code: str, message: str) -> None:
        super().__init__(status, code, message)
        self.status = status
        self.code = code
        self.message = message

    def __str__(self) -> str:
        if self.status:
            return f"{self.status} {self.code}: {self.message}"
        return f"{self.code}: {self.message}"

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
