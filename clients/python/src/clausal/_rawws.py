"""A blocking WebSocket client that reads and writes on the caller's thread.

The environment connection is a strict ping-pong: the server sends one
request and waits for its answer. ``websockets.sync`` reads on a
background thread and hands each message over to the caller's thread, a
thread switch per message that cost about a quarter of the round trip on
loopback. This connection runs websockets' own Sans-I/O protocol
(handshake, framing, pings, closing) over a plain socket instead, so a
request is read, answered and sent by one thread.

Only :meth:`close` may be called from another thread while the owner
waits in :meth:`recv`.
"""

from __future__ import annotations

import socket
import ssl
import threading
from typing import TYPE_CHECKING

from websockets.client import ClientProtocol
from websockets.exceptions import InvalidHandshake, InvalidStatus, InvalidURI
from websockets.frames import Frame, Opcode
from websockets.http11 import Response
from websockets.protocol import State
from websockets.uri import parse_uri

from .errors import ClausalError

if TYPE_CHECKING:
    from .client import Client

#: Bytes read from the socket at a time.
_CHUNK = 65536


class BlockingSocket:
    """One WebSocket connection, driven by the thread that calls recv."""

    def __init__(self, sock: socket.socket, protocol: ClientProtocol) -> None:
        self._sock = sock
        self._protocol = protocol
        self._lock = threading.Lock()
        self._pending: list[str | bytes] = []
        self._parts: list[bytes] = []
        self._opcode: Opcode | None = None
        self._timeout: float | None = sock.gettimeout()

    @classmethod
    def open(cls, client: Client, path: str,
             timeout: float | None = 10.0,
             query: dict[str, str] | None = None) -> BlockingSocket:
        """Connects to ``path`` (with ``query``) on the client's server and
        shakes hands.

        The token goes in the handshake's ``Authorization`` header. A
        refused handshake (401, 404, 409, ...) raises
        :class:`ClausalError` built from the server's error body, and so
        does a connection that cannot be made or a server that does not
        answer within ``timeout`` (see :meth:`ClausalError.from_transport`).
        """
        url = client.ws_url(path, query)
        try:
            return cls._open(client, url, timeout)
        except (OSError, InvalidHandshake, InvalidURI) as e:
            raise ClausalError.from_transport(e, url) from e

    @classmethod
    def _open(cls, client: Client, url: str,
              timeout: float | None) -> BlockingSocket:
        uri = parse_uri(url)
        sock = socket.create_connection((uri.host, uri.port), timeout=timeout)
        try:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if uri.secure:
                context = ssl.create_default_context()
                sock = context.wrap_socket(sock, server_hostname=uri.host)
            protocol = ClientProtocol(uri)
            request = protocol.connect()
            for name, value in client.auth_headers().items():
                request.headers[name] = value
            protocol.send_request(request)
            connection = cls(sock, protocol)
            connection._flush()
            connection._handshake()
        except BaseException:
            sock.close()
            raise
        return connection

    def _handshake(self) -> None:
        while self._protocol.state is State.CONNECTING:
            data = self._sock.recv(_CHUNK)
            if not data:
                self._protocol.receive_eof()
            else:
                self._protocol.receive_data(data)
            for event in self._protocol.events_received():
                if isinstance(event, Response):
                    self._refused(event)
                elif isinstance(event, Frame):
                    self._take(event)
            if not data and self._protocol.state is State.CONNECTING:
                raise ClausalError(0, "environment_disconnected",
                                   "the server closed the connection during "
                                   "the WebSocket handshake")
        # An answer that is not HTTP gives no Response, only the failure
        # (which ``open`` wraps).
        failure = self._protocol.handshake_exc
        if failure is not None:
            raise failure

    def _refused(self, response: Response) -> None:
        """Raises what is wrong with the handshake's response, if anything:
        the server's refusal (a status other than 101), a bad header."""
        failure = self._protocol.handshake_exc
        if isinstance(failure, InvalidStatus):
            raise ClausalError.from_body(
                response.status_code, bytes(response.body or b""),
                response.reason_phrase) from None
        if failure is not None:
            raise failure

    def _flush(self) -> None:
        with self._lock:
            data = b"".join(self._protocol.data_to_send())
            if data:
                self._sock.sendall(data)

    def _take(self, frame: Frame) -> None:
        if frame.opcode in (Opcode.TEXT, Opcode.BINARY):
            self._opcode = frame.opcode
            self._parts = [bytes(frame.data)]
        elif frame.opcode is Opcode.CONT and self._opcode is not None:
            self._parts.append(bytes(frame.data))
        else:
            # Pings are answered by the protocol (sent on the next flush);
            # pongs and close frames need nothing here.
            return
        if frame.fin:
            data = b"".join(self._parts)
            self._pending.append(data.decode()
                                 if self._opcode is Opcode.TEXT else data)
            self._parts, self._opcode = [], None

    def recv(self, timeout: float | None = None) -> str | bytes:
        """The next message (text as ``str``).

        Waits at most ``timeout`` seconds (for ever with ``None``) and then
        raises ``TimeoutError``. Raises
        ``websockets.exceptions.ConnectionClosed`` once the connection has
        ended, as ``websockets.sync`` does.
        """
        while not self._pending:
            if timeout != self._timeout:
                self._sock.settimeout(timeout)
                self._timeout = timeout
            try:
                data = self._sock.recv(_CHUNK)
            except TimeoutError:
                raise
            except OSError:
                data = b""
            with self._lock:
                if data:
                    self._protocol.receive_data(data)
                else:
                    self._protocol.receive_eof()
                events = self._protocol.events_received()
            for event in events:
                if isinstance(event, Frame):
                    self._take(event)
            try:
                self._flush()
            except OSError:
                data = b""
            if not data and not self._pending:
                self._end()
        return self._pending.pop(0)

    def _end(self) -> None:
        with self._lock:
            failure = self._protocol.close_exc
        self._sock.close()
        raise failure

    def send(self, text: str) -> None:
        """Sends a text message.

        Once the connection is closing (:meth:`close` was called, from any
        thread, or the peer went away) the message cannot arrive and is
        dropped; the owner's next :meth:`recv` raises ``ConnectionClosed``.
        """
        with self._lock:
            if self._protocol.state is not State.OPEN:
                return
            self._protocol.send_text(text.encode())
            try:
                self._sock.sendall(b"".join(self._protocol.data_to_send()))
            except OSError:
                # The peer is gone: recv sees the end and says how.
                pass

    def close(self, code: int = 1000, reason: str = "") -> None:
        """Starts the closing handshake and stops the reader.

        Safe to call from any thread and more than once. The thread in
        :meth:`recv` sees the connection end and raises
        ``ConnectionClosed`` (with this close frame as ``sent``).
        """
        with self._lock:
            if self._protocol.state is State.OPEN:
                self._protocol.send_close(code, reason)
                try:
                    self._sock.sendall(
                        b"".join(self._protocol.data_to_send()))
                except OSError:
                    pass
            try:
                self._sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
