"""The HTTP client of a Clausal server."""

from __future__ import annotations

import copy
from collections.abc import Iterator, Mapping, Sequence
from types import TracebackType
from typing import TYPE_CHECKING, Any

import httpx

from .agent import Agent
from .errors import ClausalError
from .events import EventStream
from .spec import env_name, is_vector, remote_spec, resolve_env

if TYPE_CHECKING:
    import gymnasium
    from gymnasium.vector import VectorEnv

    from .spec import EnvLike
    from .types import (
        AuditEntry,
        CreatedKey,
        Environment,
        ExportFile,
        Health,
        Key,
        Preset,
    )

#: Items asked for per page when a list is followed to its end.
PAGE_SIZE = 1000


class Client:
    """A connection to the Clausal server at ``url``.

    ``url`` is the server's address, e.g. ``http://127.0.0.1:8080``; one
    that is not an ``http://`` or ``https://`` URL with a host (such as
    ``localhost:8080``) raises :class:`ClausalError` (code
    ``invalid_url``).

    With a ``token`` (the server's master token) or a ``key`` (a scoped
    key's token, see :meth:`create_key`), every request (and every
    WebSocket handshake) sends ``Authorization: Bearer <token>``; a key's
    refusals are :class:`ClausalError` too (``forbidden``, ``rate_limited``,
    ``key_limit_reached``, or ``unauthorized`` once it is revoked or
    expired). ``timeout`` bounds each HTTP request
    in seconds (evaluations and policy builds can take a while; the server
    has its own limit, 60 s by default). ``transport`` replaces httpx's
    (for tests). Every refusal raises :class:`ClausalError`, and so does a
    server that cannot be reached or does not answer in time.
    """

    def __init__(
        self,
        url: str,
        token: str | None = None,
        *,
        key: str | None = None,
        timeout: float | None = 120.0,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        if token and key:
            raise ValueError("give a token or a key, not both")
        self.url = _checked_url(url)
        self.token = token or key or None
        self._http = httpx.Client(
            base_url=self.url,
            headers=self.auth_headers(),
            timeout=timeout,
            transport=transport,
        )

    # -- plumbing ----------------------------------------------------------

    def auth_headers(self) -> dict[str, str]:
        """The headers that carry the token (none without one)."""
        if self.token is None:
            return {}
        return {"Authorization": f"Bearer {self.token}"}

    def ws_url(self, path: str, query: dict[str, str] | None = None) -> str:
        """The ``ws://`` (or ``wss://``) URL of a route, with ``query``."""
        base = httpx.URL(self.url)
        scheme = "wss" if base.scheme == "https" else "ws"
        url = base.copy_with(scheme=scheme, path=base.path.rstrip("/") + path)
        return str(url.copy_merge_params(query) if query else url)

    def request(
        self,
        method: str,
        path: str,
        *,
        json: Any = None,
        params: Mapping[str, Any] | None = None,
    ) -> Any:
        """Sends a request and returns its parsed JSON body.

        A text body (``GET …/policy?format=python``) is returned as a string,
        an empty one as ``None``. A response of status 400 or more raises
        :class:`ClausalError`, and so does a transport failure (an
        unreachable server, a timeout; see
        :meth:`ClausalError.from_transport`). Useful for routes without a
        method here.
        """
        query = {k: v for k, v in (params or {}).items() if v is not None}
        try:
            response = self._http.request(
                method, path, json=json, params=_query(query) or None)
        except (httpx.HTTPError, httpx.InvalidURL) as e:
            raise ClausalError.from_transport(
                e, f"{method} {self.url}{path}") from e
        if response.is_error:
            raise ClausalError.from_body(
                response.status_code, response.content, response.reason_phrase)
        if not response.content:
            return None
        if "json" in response.headers.get("content-type", ""):
            return response.json()
        return response.text

    def pages(self, path: str,
              params: Mapping[str, Any] | None = None) -> Iterator[Any]:
        """Every item of a list route, following ``next_cursor`` to the end."""
        query: dict[str, Any] = {"limit": PAGE_SIZE, **(params or {})}
        while True:
            page = self.request("GET", path, params=query)
            yield from page["items"]
            cursor = page.get("next_cursor")
            if cursor is None:
                return
            query["cursor"] = cursor

    def close(self) -> None:
        """Closes the HTTP connection pool."""
        self._http.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- the server --------------------------------------------------------

    def health(self) -> Health:
        """``GET /v1/health``: status, version and the number of agents."""
        body: Health = self.request("GET", "/v1/health")
        return body

    def environments(self) -> list[Environment]:
        """The embedded environments, each with its features and actions."""
        return list(self.pages("/v1/environments"))

    def presets(self) -> list[Preset]:
        """The named configurations, each with its whole config."""
        return list(self.pages("/v1/presets"))

    def events(self, timeout: float | None = None) -> EventStream:
        """Every agent's events (WebSocket ``/v1/stream``), as an iterator."""
        return EventStream(self, "/v1/stream", timeout)

    # -- agents ------------------------------------------------------------

    def agents(self, sweep: str | None = None) -> list[Agent]:
        """Every agent in creation order (only a sweep's, with ``sweep``).

        The listed agents' ``info`` has no ``config``; ``refresh()`` adds it.
        """
        return [Agent(self, info)
                for info in self.pages("/v1/agents", {"sweep": sweep})]

    def agent(self, agent_id: str) -> Agent:
        """The agent with this id (404 raises :class:`ClausalError`)."""
        return Agent(self, self.request("GET", f"/v1/agents/{agent_id}"))

    def create_agent(
        self,
        preset: str | None = None,
        config: Mapping[str, Any] | None = None,
        env: EnvLike | None = None,
        name: str | None = None,
        feature_names: Sequence[str] | None = None,
        action_names: Sequence[str] | None = None,
    ) -> Agent:
        """Creates an agent from a preset, a config, or a preset with a
        config merged into it (a JSON merge patch).

        With ``env`` (a ``gymnasium.Env``, a factory or a registered id) the
        agent is a remote one: the env's spaces are declared at
        ``config["remote"]`` (see :func:`clausal.remote_spec`, with
        ``feature_names`` and ``action_names``), and ``config["env"]``
        defaults to the env's spec id, or its class name. Fields already in
        ``config["remote"]`` (such as ``timeout_ms``) override the derived
        ones, and an ``env`` already in ``config`` is kept. With an ``env``
        and neither a preset nor a whole configuration (one that has an
        ``approximator``), the preset is ``auto-tm``, which the server derives
        from the declared spaces. With a ``gymnasium.vector.VectorEnv`` of K
        environments, its single-environment spaces are declared and
        ``training.envs`` defaults to K (the agent trains on that vector).
        """
        body: dict[str, Any] = {}
        if name is not None:
            body["name"] = name
        if preset is None and env is not None and not (
                config and "approximator" in config):
            preset = "auto-tm"
        if preset is not None:
            body["preset"] = preset
        merged: dict[str, Any] = copy.deepcopy(dict(config or {}))
        if is_vector(env):
            self._declare(merged, env, feature_names, action_names)
            training = merged.setdefault("training", {})
            if isinstance(training, dict):
                training.setdefault("envs", int(env.num_envs))
        elif env is not None:
            instance, _, owned = resolve_env(env)
            try:
                self._declare(merged, instance, feature_names, action_names)
            finally:
                if owned:
                    instance.close()
        elif feature_names is not None or action_names is not None:
            raise ValueError("feature_names and action_names need an env")
        if merged or preset is None:
            body["config"] = merged
        return Agent(self, self.request("POST", "/v1/agents", json=body))

    @staticmethod
    def _declare(
        config: dict[str, Any],
        env: gymnasium.Env[Any, Any] | VectorEnv[Any, Any, Any],
        feature_names: Sequence[str] | None,
        action_names: Sequence[str] | None,
    ) -> None:
        """Declares ``env`` at ``config["remote"]`` (fields already there
        win) and names it at ``config["env"]`` unless named already."""
        config.setdefault("env", env_name(env))
        declared = remote_spec(env, feature_names, action_names)
        extra = config.get("remote")
        config["remote"] = (
            {**declared, **extra} if isinstance(extra, Mapping) else declared)

    def import_agent(self, export: ExportFile | Mapping[str, Any]) -> Agent:
        """A new agent from an export file (see :meth:`Agent.export`)."""
        return Agent(self, self.request("POST", "/v1/agents/import",
                                        json=dict(export)))

    # -- keys and the audit trail (keys.admin) -------------------------------

    def create_key(
        self,
        name: str,
        actions: Sequence[str],
        agents: Sequence[str] = ("*",),
        *,
        description: str | None = None,
        expires_at: str | None = None,
        max_agents: int | None = None,
        max_training_jobs: int | None = None,
        requests_per_minute: int | None = None,
    ) -> CreatedKey:
        """Makes a scoped key; its ``token`` is in this answer only.

        ``actions`` are names such as ``agents.read`` or ``agents.*``,
        ``agents`` ids or names with ``*`` for any run of characters, and
        ``expires_at`` an RFC 3339 time in UTC (``2027-01-01T00:00:00Z``).
        """
        body: dict[str, Any] = {"name": name, "actions": list(actions),
                                "agents": list(agents)}
        optional = {"description": description, "expires_at": expires_at,
                    "max_agents": max_agents,
                    "max_training_jobs": max_training_jobs,
                    "requests_per_minute": requests_per_minute}
        body.update({k: v for k, v in optional.items() if v is not None})
        created: CreatedKey = self.request("POST", "/v1/keys", json=body)
        return created

    def keys(self) -> list[Key]:
        """Every key, revoked and expired ones too, in creation order."""
        return list(self.pages("/v1/keys"))

    def key(self, key_id: str) -> Key:
        """The key with this id (never its secret)."""
        found: Key = self.request("GET", f"/v1/keys/{key_id}")
        return found

    def update_key(self, key_id: str, name: str | None = None,
                   description: str | None = None) -> Key:
        """Renames a key or changes its description."""
        body = {k: v for k, v in (("name", name),
                                  ("description", description))
                if v is not None}
        updated: Key = self.request("PATCH", f"/v1/keys/{key_id}", json=body)
        return updated

    def revoke_key(self, key_id: str) -> None:
        """Revokes a key for good (its open streams close with 4403)."""
        self.request("DELETE", f"/v1/keys/{key_id}")

    def audit(
        self,
        key: str | None = None,
        resource: str | None = None,
        method: str | None = None,
        outcome: str | None = None,
        since: str | None = None,
        until: str | None = None,
    ) -> list[AuditEntry]:
        """The audit trail's entries, oldest first, as filtered."""
        params = {"key": key, "resource": resource, "method": method,
                  "outcome": outcome, "since": since, "until": until}
        return list(self.pages("/v1/audit", params))


def _checked_url(url: str) -> str:
    """``url`` without a trailing slash, once it is an HTTP(S) URL with a
    host; else raises :class:`ClausalError` (``invalid_url``)."""
    stripped = url.rstrip("/")
    try:
        parsed = httpx.URL(stripped)
    except httpx.InvalidURL as e:
        raise ClausalError(
            0, "invalid_url", f"{url!r} is not a URL: {e}") from e
    if parsed.scheme not in ("http", "https") or not parsed.host:
        raise ClausalError(
            0, "invalid_url",
            f"{url!r} is not an http:// or https:// URL with a host, "
            "such as http://127.0.0.1:8080")
    return stripped


def _query(params: Mapping[str, Any]) -> dict[str, str]:
    """Query values as the server reads them (booleans in lower case)."""
    out = {}
    for key, value in params.items():
        if isinstance(value, bool):
            out[key] = "true" if value else "false"
        else:
            out[key] = str(value)
    return out
