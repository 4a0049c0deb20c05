"""How a client connects: address, token, TLS files, deadline and retry policy, resolved
once (with ROAR_SERVER / ROAR_TOKEN) and shared by roar.Client and roar.aio.Client."""
from __future__ import annotations

import dataclasses
import os
import re
from typing import List, Optional, Tuple

import grpc

from roar._errors import InvalidArgument

DEFAULT_ADDRESS = "127.0.0.1:50051"
_HOST_PORT = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[^:\s/]+):(\d{1,5})$")


@dataclasses.dataclass
class Settings:
    address: str
    token: Optional[str]
    timeout: float
    max_attempts: int
    initial_backoff: float
    max_backoff: float
    credentials: Optional[grpc.ChannelCredentials]
    options: List[Tuple[str, object]]

    @property
    def metadata(self) -> Optional[Tuple[Tuple[str, str], ...]]:
        return (("authorization", f"Bearer {self.token}"),) if self.token else None


def _read(what: str, path: Optional[str]) -> Optional[bytes]:
    if path is None:
        return None
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as e:
        raise InvalidArgument(f"{what}: cannot read '{path}': {e.strerror}") from None


def resolve(address: Optional[str], token: Optional[str], tls_ca: Optional[str],
            tls_cert: Optional[str], tls_key: Optional[str], timeout: float, tls: Optional[bool],
            tls_server_name: Optional[str], max_attempts: int, initial_backoff: float,
            max_backoff: float) -> Settings:
    """Checks the arguments and reads the TLS files; InvalidArgument names what is wrong."""
    address = address or os.environ.get("ROAR_SERVER") or DEFAULT_ADDRESS
    if not (address.startswith(("unix:", "dns:", "ipv4:", "ipv6:"))
            or (_HOST_PORT.match(address) and int(_HOST_PORT.match(address).group(2)) < 65536)):
        raise InvalidArgument(f"address: expected HOST:PORT (port 0-65535), got '{address}'")
    if token is None:
        token = os.environ.get("ROAR_TOKEN") or None
    if token is not None:
        token = token.strip()
        if not token or any(c.isspace() for c in token):
            raise InvalidArgument("token: empty or holds white space")
    if not (isinstance(timeout, (int, float)) and timeout > 0):
        raise InvalidArgument(f"timeout: expected seconds > 0, got {timeout!r}")
    if max_attempts < 1:
        raise InvalidArgument("max_attempts: at least 1")
    if (tls_cert is None) != (tls_key is None):
        raise InvalidArgument("tls_cert and tls_key go together")
    options: List[Tuple[str, object]] = [
        ("grpc.enable_retries", 0),  # retries are the client's own (UNAVAILABLE, idempotent)
        ("grpc.max_receive_message_length", 64 << 20),
        # Reconnect soon after a server restart instead of gRPC's default of up to 2 min.
        ("grpc.initial_reconnect_backoff_ms", 100),
        ("grpc.min_reconnect_backoff_ms", 100),
        ("grpc.max_reconnect_backoff_ms", 2000),
    ]
    credentials = None
    if tls or tls_ca or tls_cert:
        credentials = grpc.ssl_channel_credentials(
            root_certificates=_read("tls_ca", tls_ca), private_key=_read("tls_key", tls_key),
            certificate_chain=_read("tls_cert", tls_cert))
        if tls_server_name:
            options.append(("grpc.ssl_target_name_override", tls_server_name))
    return Settings(address=address, token=token, timeout=float(timeout),
                    max_attempts=max_attempts, initial_backoff=initial_backoff,
                    max_backoff=max_backoff, credentials=credentials, options=options)
