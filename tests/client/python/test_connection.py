"""Connections: a wrong address, a dead server, deadlines, and retries across a server
restart that store an observation once."""
from __future__ import annotations

import socket
import threading
import time

import grpc
import pytest

import roar
from conftest import time_scale, wait_for


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("address", ["nohost", "127.0.0.1:99999", "host:port", ""])
def test_a_malformed_address_is_an_invalid_argument(address, monkeypatch):
    monkeypatch.setenv("ROAR_SERVER", "also:wrong")
    with pytest.raises(roar.InvalidArgument) as e:
        roar.Client(address)
    assert "address" in e.value.message


def test_the_address_and_token_come_from_the_environment(monkeypatch):
    monkeypatch.setenv("ROAR_SERVER", "127.0.0.1:4321")
    monkeypatch.setenv("ROAR_TOKEN", "roar_secret")
    with roar.Client() as c:
        assert c.address == "127.0.0.1:4321"
        assert c.settings.metadata == (("authorization", "Bearer roar_secret"),)
    monkeypatch.delenv("ROAR_SERVER")
    monkeypatch.delenv("ROAR_TOKEN")
    with roar.Client() as c:
        assert c.address == "127.0.0.1:50051" and c.settings.metadata is None


def test_a_dead_server_is_unavailable_naming_the_server_after_the_retries():
    address = f"127.0.0.1:{_free_port()}"
    with roar.Client(address, timeout=2, max_attempts=3, initial_backoff=0.01) as c:
        with pytest.raises(roar.Unavailable) as e:
            c.affordances("knife")
    assert e.value.code == grpc.StatusCode.UNAVAILABLE
    assert e.value.message.startswith(f"GetAffordances: server {address}: ")
    assert isinstance(e.value, ConnectionError)

    async def aio():
        async with roar.aio.Client(address, max_attempts=2, initial_backoff=0.01) as c:
            await c.health()
    import asyncio
    with pytest.raises(roar.Unavailable):
        asyncio.run(aio())


def test_a_server_that_does_not_answer_in_time_exceeds_the_deadline():
    # A listening socket that never speaks HTTP/2: the call waits until its deadline.
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)
        address = "127.0.0.1:%d" % silent.getsockname()[1]
        with roar.Client(address, timeout=0.3, max_attempts=1) as c:
            with pytest.raises((roar.DeadlineExceeded, roar.Unavailable)) as e:
                c.health()
    assert e.value.message.startswith(f"Check: server {address}")


def test_observe_is_retried_across_a_server_restart_and_stored_once(servers):
    port = _free_port()
    srv = servers.new("--learners", "off")
    srv.stop()
    srv.port = port
    srv.start()
    obs = roar.Observation("tongs", "grip", "with", 1.0)
    # Retries for about 200 s (x ROAR_TEST_TIME_SCALE): a restart of the server and its
    # embedded PostgreSQL may take a while on a busy machine.
    with roar.Client(srv.address, max_attempts=400, initial_backoff=0.05,
                     max_backoff=0.5 * time_scale()) as client:
        first = client.observe(obs)
        # The same request id after a restart is a replay (the ids are stored in the database).
        srv.stop()
        srv.start()
        again = client.observe(obs, request_id=first.request_id)
        assert again.replayed and again.keys == first.keys

        # A call made while the server is down succeeds once it is back, through the retries.
        srv.stop()
        restarted = threading.Event()

        def restart():
            time.sleep(0.5)  # let the call fail at least once
            srv.start()
            restarted.set()

        thread = threading.Thread(target=restart)
        thread.start()
        try:
            during = client.observe(obs)
        finally:
            thread.join()
        assert restarted.is_set()
        assert not during.replayed and len(during.keys) == 1
        assert wait_for(lambda: client.score("tongs", "grip", "with").evidence is not None
                        and client.score("tongs", "grip", "with").evidence.observation_count >= 1)
        # Two requests made two rows; the replay after the first restart made none.
        keys = {first.keys[0], during.keys[0]}
        assert len(keys) == 2


def test_without_retries_a_restarting_server_is_unavailable(servers):
    srv = servers.new("--learners", "off")
    with roar.Client(srv.address, max_attempts=1) as client:
        assert client.health() == "SERVING"
        srv.stop()
        with pytest.raises(roar.Unavailable):
            client.observe(("tongs", "grip", "with", 1.0))
