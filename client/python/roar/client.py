"""roar.Client: the blocking client of the ROAR server (deadlines, retries, tokens, TLS)."""
from __future__ import annotations

import time
from typing import Any, Iterator, Optional

import grpc

from roar import _convert as conv
from roar import _ops
from roar import types as t
from roar._api import Api, Learn, Sites, Tokens
from roar._errors import RoarError, from_rpc_error
from roar._grpc_health import health_pb2_grpc
from roar._settings import Settings, resolve
from roar.v1 import (affordance_pb2, affordance_pb2_grpc, knowledge_pb2_grpc, learner_pb2_grpc,
                     sites_pb2_grpc, tokens_pb2_grpc)

_STUBS = {
    "health": health_pb2_grpc.HealthStub,
    "affordances": affordance_pb2_grpc.AffordanceServiceStub,
    "knowledge": knowledge_pb2_grpc.KnowledgeServiceStub,
    "learner": learner_pb2_grpc.LearnerServiceStub,
    "sites": sites_pb2_grpc.SiteServiceStub,
    "tokens": tokens_pb2_grpc.TokenServiceStub,
}


def make_stubs(channel: Any) -> dict:
    """One stub per service on ``channel`` (a grpc or grpc.aio channel)."""
    return {name: cls(channel) for name, cls in _STUBS.items()}


def watch_request(from_revision: Optional[int], server_instance: str
                  ) -> affordance_pb2.WatchAffordancesRequest:
    return affordance_pb2.WatchAffordancesRequest(from_revision=from_revision or 0,
                                                  server_instance=server_instance)


class Watch(Iterator[t.Change]):
    """The stream of changes from ``Client.watch``: iterate it; ``close()`` (or leaving its
    ``with`` block) ends it. The first change is a HELLO with the current revision."""

    def __init__(self, call: Any, address: str):
        self._call = call
        self._address = address
        self._closed = False

    def __iter__(self) -> "Watch":
        return self

    def __next__(self) -> t.Change:
        try:
            return conv.change(next(self._call))
        except grpc.RpcError as e:
            if self._closed and e.code() == grpc.StatusCode.CANCELLED:
                raise StopIteration from None
            raise from_rpc_error(e, "WatchAffordances", self._address) from None

    def close(self) -> None:
        """Ends the stream (from any thread); iteration then stops."""
        self._closed = True
        self._call.cancel()

    def __enter__(self) -> "Watch":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class Client(Api):
    """A connection to one ROAR server; thread-safe. Use it as a context manager, or
    ``close()`` it.

    ``address`` is HOST:PORT (default ``$ROAR_SERVER``, else 127.0.0.1:50051); ``token``
    the bearer token sent with every call (default ``$ROAR_TOKEN``); ``tls_ca`` /
    ``tls_cert`` / ``tls_key`` are PEM files (any of them turns TLS on; ``tls=True`` alone
    uses the system's roots). ``timeout`` is the deadline of each attempt in seconds.
    Calls that fail UNAVAILABLE are tried up to ``max_attempts`` times, the pause doubling
    from ``initial_backoff`` up to ``max_backoff`` seconds, as the C++ client does; every
    call but ``tokens.create`` is idempotent (writes carry a request id).
    """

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
            self._channel = grpc.secure_channel(s.address, s.credentials, options=s.options)
        else:
            self._channel = grpc.insecure_channel(s.address, options=s.options)
        self._stubs = make_stubs(self._channel)
        self.learn = Learn(self)
        self.sites = Sites(self)
        self.tokens = Tokens(self)

    @property
    def address(self) -> str:
        """The server's address."""
        return self.settings.address

    def close(self) -> None:
        """Closes the channel (open watches end)."""
        self._channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def _invoke(self, call: _ops.Call) -> Any:
        s = self.settings
        method = getattr(self._stubs[call.service], call.method)
        attempts = s.max_attempts if call.retry else 1
        backoff = s.initial_backoff
        for attempt in range(1, attempts + 1):
            try:
                return method(call.request, timeout=max(s.timeout, call.timeout or 0),
                              metadata=s.metadata)
            except grpc.RpcError as e:
                if e.code() != grpc.StatusCode.UNAVAILABLE or attempt >= attempts:
                    raise from_rpc_error(e, call.method, s.address) from None
            time.sleep(backoff)
            backoff = min(backoff * 2, s.max_backoff)
        raise AssertionError("unreachable")

    def _drive(self, op: _ops.Op) -> Any:
        try:
            step = next(op)
            while True:
                if isinstance(step, _ops.Sleep):
                    time.sleep(step.seconds)
                    step = op.send(None)
                    continue
                try:
                    value = self._invoke(step)
                except RoarError as e:
                    step = op.throw(e)
                    continue
                step = op.send(value)
        except StopIteration as stop:
            return stop.value

    def watch(self, from_revision: Optional[int] = None, *, server_instance: str = "") -> Watch:
        """Follows changes (facts, models, predicates, features) live, from now on or after
        ``from_revision`` of ``server_instance`` (OutOfRange if the server no longer keeps
        it). The stream has no deadline; close it to end it."""
        call = self._stubs["affordances"].WatchAffordances(
            watch_request(from_revision, server_instance), metadata=self.settings.metadata)
        return Watch(call, self.settings.address)
