"""Bearer tokens and TLS through roar.Client against real servers: what each role may do,
token administration, revocation, and TLS with and without client certificates (made
with the openssl program)."""
from __future__ import annotations

import subprocess
from pathlib import Path

import grpc
import pytest

import roar
from conftest import wait_for

# A refused TLS handshake: UNAVAILABLE, or DEADLINE_EXCEEDED when a busy machine makes the
# handshake outlast the call's deadline.
REFUSED = (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED)

OBS = roar.Observation("knife", "cut", "with", 1.0)


@pytest.fixture(scope="module")
def auth_server(servers):
    token_file = servers.base / "admin.token"
    srv = servers.new("--learners", "off", "--auth", "writes", "--admin-token-file",
                      str(token_file))
    srv.admin = token_file.read_text().splitlines()[0]
    return srv


def test_each_role_may_do_what_it_allows_and_no_more(auth_server):
    address = auth_server.address
    with roar.Client(address, token=auth_server.admin) as admin:
        writer = admin.tokens.create("robot-1", roar.TokenRole.WRITER)
        reader = admin.tokens.create("dashboard", "reader")
        assert writer.secret and writer.token.role is roar.TokenRole.WRITER
        assert writer.token.name == "robot-1" and writer.token.revoked_at is None
        with pytest.raises(roar.AlreadyExists):
            admin.tokens.create("robot-1", "reader")
        with pytest.raises(roar.InvalidArgument):
            admin.tokens.create("has space", "reader")
        with pytest.raises(roar.InvalidArgument):
            admin.tokens.create("robot-9", "superuser")
        names = {t.name for t in admin.tokens.list()}
        assert {"robot-1", "dashboard"} <= names

    with roar.Client(address) as anonymous:
        with pytest.raises(roar.Unauthenticated):
            anonymous.observe(OBS)
        # Reads are open with --auth writes.
        assert anonymous.health() == "SERVING"
        with pytest.raises(roar.NotFound):
            anonymous.affordances("knife")
    with roar.Client(address, token="roar_not-a-token") as wrong:
        with pytest.raises(roar.Unauthenticated) as e:
            wrong.entities("objects")
        assert e.value.code == grpc.StatusCode.UNAUTHENTICATED
    with roar.Client(address, token=reader.secret) as as_reader:
        with pytest.raises(roar.PermissionDenied) as e:
            as_reader.observe(OBS)
        assert "token 'dashboard' has role reader" in e.value.message
        with pytest.raises(roar.PermissionDenied):
            as_reader.tokens.list()
    with roar.Client(address, token=writer.secret) as as_writer:
        assert len(as_writer.observe(OBS).keys) == 1
        with pytest.raises(roar.PermissionDenied):
            as_writer.tokens.create("escalate", "admin")
        with pytest.raises(roar.PermissionDenied):
            as_writer.learn.train()


def test_a_revoked_token_stops_working(auth_server, monkeypatch):
    with roar.Client(auth_server.address, token=auth_server.admin) as admin:
        robot = admin.tokens.create("robot-2", "writer")
        # The token from $ROAR_TOKEN, as the CLI reads it.
        monkeypatch.setenv("ROAR_TOKEN", robot.secret)
        with roar.Client(auth_server.address) as as_robot:
            assert as_robot.observe(OBS).keys
            assert admin.tokens.revoke("robot-2") is True
            with pytest.raises(roar.NotFound):
                admin.tokens.revoke("robot-2")

            def refused() -> bool:
                try:
                    as_robot.observe(OBS)
                    return False
                except roar.Unauthenticated:
                    return True

            assert wait_for(refused)
        revoked = next(t for t in admin.tokens.list() if t.name == "robot-2")
        assert revoked.revoked_at is not None


class Pki:
    """A CA and certificates signed by it, valid for 127.0.0.1, made with openssl."""

    def __init__(self, dir: Path):
        self.dir = dir

    def path(self, name: str) -> str:
        return str(self.dir / name)

    def _run(self, *argv: str) -> None:
        r = subprocess.run(argv, capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr

    def ca(self, name: str) -> None:
        self._run("openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt",
                  "ec_paramgen_curve:prime256v1", "-nodes", "-keyout", self.path(name + ".key"),
                  "-out", self.path(name + ".pem"), "-days", "2", "-subj", "/CN=" + name)

    def leaf(self, name: str, ca: str) -> None:
        self._run("openssl", "req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1",
                  "-nodes", "-keyout", self.path(name + ".key"), "-out", self.path(name + ".csr"),
                  "-subj", "/CN=" + name)
        Path(self.path(name + ".ext")).write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
        self._run("openssl", "x509", "-req", "-in", self.path(name + ".csr"), "-CA",
                  self.path(ca + ".pem"), "-CAkey", self.path(ca + ".key"), "-CAcreateserial",
                  "-out", self.path(name + ".pem"), "-days", "2", "-extfile",
                  self.path(name + ".ext"))


@pytest.fixture(scope="module")
def pki(servers):
    p = Pki(servers.base)
    p.ca("ca")
    p.ca("other-ca")
    p.leaf("server", "ca")
    p.leaf("robot", "ca")
    p.leaf("stranger", "other-ca")
    return p


def _code(client: roar.Client):
    try:
        client.health()
        return grpc.StatusCode.OK
    except roar.RoarError as e:
        return e.code


def test_tls_clients_that_trust_the_servers_ca_connect_others_do_not(servers, pki):
    srv = servers.new("--learners", "off", "--tls-cert", pki.path("server.pem"), "--tls-key",
                      pki.path("server.key"), name="tls")
    try:
        with roar.Client(srv.address, tls_ca=pki.path("ca.pem"), max_attempts=1) as trusted:
            assert trusted.health() == "SERVING"
            assert len(trusted.observe(OBS).keys) == 1
        with roar.Client(srv.address, max_attempts=1, timeout=3) as plaintext:
            assert _code(plaintext) in REFUSED
        with roar.Client(srv.address, tls_ca=pki.path("other-ca.pem"), max_attempts=1,
                         timeout=3) as untrusting:
            assert _code(untrusting) in REFUSED
        # The name the certificate carries may be given for an address it does not name.
        with roar.Client(f"localhost:{srv.port}", tls_ca=pki.path("ca.pem"),
                         tls_server_name="localhost", max_attempts=1) as named:
            assert named.health() == "SERVING"
    finally:
        srv.stop()


def test_mutual_tls_needs_a_client_certificate_from_the_ca(servers, pki):
    srv = servers.new("--learners", "off", "--tls-cert", pki.path("server.pem"), "--tls-key",
                      pki.path("server.key"), "--tls-client-ca", pki.path("ca.pem"), name="mtls")
    try:
        kw = dict(tls_ca=pki.path("ca.pem"), max_attempts=1, timeout=3)
        with roar.Client(srv.address, **kw) as anonymous:
            assert _code(anonymous) in REFUSED
        with roar.Client(srv.address, tls_cert=pki.path("stranger.pem"),
                         tls_key=pki.path("stranger.key"), **kw) as stranger:
            assert _code(stranger) in REFUSED
        with roar.Client(srv.address, tls_cert=pki.path("robot.pem"),
                         tls_key=pki.path("robot.key"), **kw) as robot:
            assert robot.health() == "SERVING"
            assert robot.entities("objects") == []
    finally:
        srv.stop()


def test_tls_files_that_cannot_be_read_or_go_alone_are_named(pki, tmp_path):
    with pytest.raises(roar.InvalidArgument) as e:
        roar.Client("127.0.0.1:1", tls_ca=str(tmp_path / "none.pem"))
    assert "tls_ca: cannot read" in e.value.message and "none.pem" in e.value.message
    with pytest.raises(roar.InvalidArgument) as e:
        roar.Client("127.0.0.1:1", tls_cert=pki.path("robot.pem"))
    assert "tls_cert and tls_key go together" in e.value.message
