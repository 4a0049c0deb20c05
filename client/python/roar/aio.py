"""roar.aio.Client: the asyncio client of the ROAR server on grpc.aio. It has every method of
roar.Client, each a coroutine with the same arguments and result."""
from __future__ import annotations

import asyncio
from typing import Any, AsyncIterator, Optional

import grpc
import grpc.aio

from roar import _convert as conv
from roar import _ops
from roar import types as t
from roar._api import Api, Learn, Sites, Tokens
from roar._errors import RoarError, from_rpc_error
from roar._settings import Settings, resolve
from roar.client import make_stubs, watch_request


class Watch(AsyncIterator[t.Change]):
    """The stream of changes from ``Client.watch``: ``async for`` over it; ``close()``
    (or leaving its ``async with`` block) ends it."""

    def __init__(self, call: Any, address: str):
        self._call = call
        self._address = address
        self._closed = False

    def __aiter__(self) -> "Watch":
        return self

    async def __anext__(self) -> t.Change:
        try:
            msg = await self._call.read()
        except asyncio.CancelledError:
            if self._closed:
                raise StopAsyncIteration from None
            raise
        except grpc.RpcError as e:
            if self._closed and e.code() == grpc.StatusCode.CANCELLED:
                raise StopAsyncIteration from None
            raise from_rpc_error(e, "WatchAffordances", self._address) from None
        if msg is grpc.aio.EOF:
            raise StopAsyncIteration
        return conv.change(msg)

    def close(self) -> None:
        """Ends the stream; iteration then stops."""
        self._closed = True
        self._call.cancel()

    async def __aenter__(self) -> "Watch":
        return self

    async def __aexit__(self, *exc: Any) -> None:
        self.close()


class Client(Api):
    """Like roar.Client (same arguments), on asyncio: ``async with roar.aio.Client() as c:
    await c.affordances("knife")``."""

    def __init__(self, address: Optional[str] = None, token: Optional[str] = None,
                 tls_ca: Optional[str] = None, tls_cert: Optional[str] = None,
                 tls_key: Optional[str] = None, timeout: float = 5.0, *,
                 tls: Optional[bool] = None, tls_server_name: Optional[str] = None,
                 max_attempts: int = 4, initial_backoff: float = 0.05, max_backoff: float = 5.0):
        self.settings: Settings = resolve(address, token, tls_ca, tls_cert, tls_key, timeout,
                                          tls, tls_server_name, max_attempts, initial_backoff,
                                          max_backoff)
        s = self.settings
        if s.credentials is not None:
            self._channel = grpc.aio.secure_channel(s.address, s.credentials, options=s.options)
        else:
            self._channel = grpc.aio.insecure_channel(s.address, options=s.options)
        self._stubs = make_stubs(self._channel)
        self.learn = Learn(self)
        self.sites = Sites(self)
        self.tokens = Tokens(self)

    @property
    def address(self) -> str:
        """The server's address."""
        return self.settings.address

    async def close(self) -> None:
        """Closes the channel."""
        await self._channel.close()

    async def __aenter__(self) -> "Client":
        return self

    async def __aexit__(self, *exc: Any) -> None:
        await self.close()

    async def _invoke(self, call: _ops.Call) -> Any:
        s = self.settings
        method = getattr(self._stubs[call.service], call.method)
        attempts = s.max_attempts if call.retry else 1
        backoff = s.initial_backoff
        for attempt in range(1, attempts + 1):
            try:
                return await method(call.request, timeout=max(s.timeout, call.timeout or 0),
                                    metadata=s.metadata)
            except grpc.RpcError as e:
                if e.code() != grpc.StatusCode.UNAVAILABLE or attempt >= attempts:
                    raise from_rpc_error(e, call.method, s.address) from None
            await asyncio.sleep(backoff)
            backoff = min(backoff * 2, s.max_backoff)
        raise AssertionError("unreachable")

    async def _run(self, op: _ops.Op) -> Any:
        try:
            step = next(op)
            while True:
                if isinstance(step, _ops.Sleep):
                    await asyncio.sleep(step.seconds)
                    step = op.send(None)
                    continue
                try:
                    value = await self._invoke(step)
                except RoarError as e:
                    step = op.throw(e)
                    continue
                step = op.send(value)
        except StopIteration as stop:
            return stop.value

    def _drive(self, op: _ops.Op) -> Any:
        # A coroutine: the argument checks of an operation run when it is awaited.
        return self._run(op)

    def watch(self, from_revision: Optional[int] = None, *, server_instance: str = "") -> Watch:
        """Follows changes live (see roar.Client.watch); ``async for change in watch``."""
        call = self._stubs["affordances"].WatchAffordances(
            watch_request(from_revision, server_instance), metadata=self.settings.metadata)
        return Watch(call, self.settings.address)
