"""The hand-written client against the contract: every HTTP exchange it makes in the live tests is
checked against ``openapi.yaml`` with openapi-core (the request's path, parameters and body, and the
response's status, headers and body), so a client that sends what the spec does not allow, or a
server that answers what the spec does not say, fails the test that made the call."""

from __future__ import annotations

from pathlib import Path
from urllib.parse import parse_qs, urlsplit

import httpx
from openapi_core import Config, OpenAPI
from openapi_core.datatypes import RequestParameters
from werkzeug.datastructures import Headers, ImmutableMultiDict

SPEC = Path(__file__).resolve().parents[3] / "openapi.yaml"

#: The spec's server: every test server is matched as this one (their ports differ).
SPEC_SERVER = "http://127.0.0.1:8080"


class SpecRequest:
    """An httpx request as openapi-core reads one."""

    def __init__(self, request: httpx.Request) -> None:
        url = urlsplit(str(request.url))
        self.host_url = SPEC_SERVER
        self.path = url.path
        self.method = request.method.lower()
        self.body: bytes | None = request.content or None
        self.content_type = request.headers.get("content-type", "")
        self.parameters = RequestParameters(
            query=ImmutableMultiDict(parse_qs(url.query)),
            header=Headers(dict(request.headers)),
            cookie=ImmutableMultiDict(),
        )


class SpecResponse:
    """An httpx response as openapi-core reads one."""

    def __init__(self, response: httpx.Response) -> None:
        self.status_code = response.status_code
        self.headers = Headers(dict(response.headers))
        self.content_type = response.headers.get("content-type", "")
        self.data: bytes | None = response.content


def as_text(data: bytes | str, **parameters: str) -> str:
    """A text body (in its declared charset, UTF-8 by default)."""
    if isinstance(data, bytes):
        return data.decode(parameters.get("charset", "utf-8"))
    return data


def explain(error: BaseException) -> str:
    """openapi-core's error with what it wraps, down to the schema errors."""
    parts: list[str] = []
    current: BaseException | None = error
    while current is not None:
        parts.append(repr(current))
        for schema_error in getattr(current, "schema_errors", ()):
            path = "/".join(str(p) for p in schema_error.absolute_path)
            parts.append(f"at {path or '(root)'}: {schema_error.message}")
        current = current.__cause__
    return "; ".join(parts)


class SpecCheckingTransport(httpx.BaseTransport):
    """Sends with httpx's own transport, then checks the exchange against the contract (an
    ``AssertionError`` naming the route and what differs when it does not hold)."""

    _spec: OpenAPI | None = None

    def __init__(self) -> None:
        self._inner = httpx.HTTPTransport()
        self.checked = 0

    @classmethod
    def spec(cls) -> OpenAPI:
        """The contract, read once per session."""
        if cls._spec is None:
            # The spec's text media types (policy source code, SVG maps) are strings.
            text = {media: as_text for media in ("text/x-c", "text/x-python", "text/x-rust", "image/svg+xml")}
            config = Config(extra_media_type_deserializers=text)
            cls._spec = OpenAPI.from_path(SPEC, config=config)
        return cls._spec

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        request.read()
        response = self._inner.handle_request(request)
        response.read()
        spec_request = SpecRequest(request)
        spec = self.spec()
        route = f"{request.method} {spec_request.path}"
        try:
            spec.validate_request(spec_request)
        except Exception as e:  # openapi-core raises one of many error types
            raise AssertionError(f"{route}: the request breaks openapi.yaml: {explain(e)}") from e
        try:
            spec.validate_response(spec_request, SpecResponse(response))
        except Exception as e:
            raise AssertionError(
                f"{route}: the {response.status_code} answer breaks openapi.yaml: {explain(e)}"
            ) from e
        self.checked += 1
        return response

    def close(self) -> None:
        self._inner.close()
