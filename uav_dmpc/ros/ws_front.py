"""The live view's public WebSocket port, for every Foxglove-protocol client.

foxglove-sdk's server accepts only the subprotocol ``foxglove.sdk.v1`` (the current Foxglove
app's). Lichtblick, older Foxglove Studio builds and their client library ``@foxglove/ws-protocol``
offer ``foxglove.websocket.v1``: the same messages under the older name. ``ProtocolFront`` listens
on the public host and port, answers each client in the subprotocol it offered, opens one
connection to the SDK server on a private loopback port for it, and relays every frame both ways
unchanged (text as text, binary as binary).

Limits: a frame may be up to ``MAX_FRAME`` bytes either way (a larger one closes that client,
1009); each client costs one upstream connection, and ``MAX_CLIENTS`` are served at once (more
are refused with HTTP 503); a client that vanishes, mid-frame or not, closes only its own pair.
A slow client never holds up the run: its relay task waits on its socket alone, the SDK buffers
``message_backlog_size`` messages for it and then drops the oldest, and the nodes that log to
the SDK never wait on any client.
"""
from __future__ import annotations

import asyncio
import contextlib
import threading
from collections.abc import Sequence
from http import HTTPStatus
from typing import Any

from websockets.typing import Subprotocol

from ..core.errors import InputError

SUBPROTOCOLS = ('foxglove.sdk.v1', 'foxglove.websocket.v1')   # the SDK's name, and the older one of the same protocol
UPSTREAM = 'foxglove.sdk.v1'
MAX_FRAME = 64 * 2 ** 20     # bytes: far above any message of a run (a 100-UAV marker array is ~1 MB)
MAX_CLIENTS = 32             # viewers at once: each is a pair of sockets and two tasks here
START_TIMEOUT = 10.0         # s to bind the public port


def offered(header: str | None) -> list[str]:
    """The subprotocols a Sec-WebSocket-Protocol header offers, in the client's order."""
    return [p.strip() for p in (header or '').split(',') if p.strip()]


def choose(offers: Sequence[str]) -> Subprotocol | None:
    """The subprotocol to answer a client offering ``offers`` in: its first that this front speaks."""
    return next((Subprotocol(p) for p in offers if p in SUBPROTOCOLS), None)


class ProtocolFront:
    """A WebSocket server on (host, port) relaying every client to the SDK server at 127.0.0.1:upstream_port."""

    def __init__(self, host: str, port: int, upstream_port: int) -> None:
        self.upstream = f'ws://127.0.0.1:{int(upstream_port)}'
        self.clients = 0              # connected now
        self.served = 0               # connected so far
        self._loop = asyncio.new_event_loop()
        self._stopped = asyncio.Event()
        self._bound: asyncio.Future[int] = self._loop.create_future()
        self._thread = threading.Thread(target=self._run, args=(host, port), name='foxglove-front', daemon=True)
        self._thread.start()
        try:
            self.port = asyncio.run_coroutine_threadsafe(self._wait_bound(), self._loop).result(START_TIMEOUT)
        except OSError as exc:
            self.close()
            raise InputError(f'cannot serve Foxglove on {host}:{port} ({exc.strerror or exc})') from None

    async def _wait_bound(self) -> int:
        return await self._bound

    def _run(self, host: str, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.run_until_complete(self._serve(host, port))

    async def _serve(self, host: str, port: int) -> None:
        from websockets.asyncio.server import serve
        try:
            server = await serve(self._relay, host, port, select_subprotocol=lambda _, offers: choose(offers),
                                 process_request=self._admit, max_size=MAX_FRAME, compression=None)
        except OSError as exc:
            self._bound.set_exception(exc)
            return
        self._bound.set_result(int(next(iter(server.sockets)).getsockname()[1]))
        async with server:
            await self._stopped.wait()

    def _admit(self, connection: Any, request: Any) -> Any:
        """Refuse, as the SDK does (HTTP 400), a client offering neither subprotocol; 503 past MAX_CLIENTS."""
        if choose(offered(request.headers.get('Sec-WebSocket-Protocol'))) is None:
            return connection.respond(HTTPStatus.BAD_REQUEST, f'offer a subprotocol of {", ".join(SUBPROTOCOLS)}\n')
        if self.clients >= MAX_CLIENTS:
            return connection.respond(HTTPStatus.SERVICE_UNAVAILABLE, f'{MAX_CLIENTS} viewers are connected\n')
        return None

    async def _relay(self, client: Any) -> None:
        from websockets.asyncio.client import connect
        from websockets.exceptions import WebSocketException
        self.clients += 1
        self.served += 1
        try:
            async with connect(self.upstream, subprotocols=[Subprotocol(UPSTREAM)], max_size=MAX_FRAME,
                               compression=None, open_timeout=START_TIMEOUT) as server:
                pumps = [asyncio.ensure_future(self._pump(client, server)),
                         asyncio.ensure_future(self._pump(server, client))]
                _, pending = await asyncio.wait(pumps, return_when=asyncio.FIRST_COMPLETED)
                for task in pending:       # one side closed: close the other
                    task.cancel()
                    with contextlib.suppress(asyncio.CancelledError, WebSocketException, OSError):
                        await task
        except (WebSocketException, OSError, asyncio.TimeoutError):
            pass                           # the client vanished, or the SDK server stopped: this pair only
        finally:
            self.clients -= 1

    @staticmethod
    async def _pump(source: Any, sink: Any) -> None:
        from websockets.exceptions import ConnectionClosed
        with contextlib.suppress(ConnectionClosed):
            async for frame in source:
                await sink.send(frame)

    def close(self) -> None:
        if self._loop.is_running():
            self._loop.call_soon_threadsafe(self._stopped.set)
        self._thread.join(timeout=START_TIMEOUT)
