"""Errors of the ROAR client: one exception class per gRPC status code."""
from __future__ import annotations

from typing import Dict, Optional, Type

import grpc


class RoarError(Exception):
    """A call that failed: the gRPC status code and the server's message.

    ``code`` is a :class:`grpc.StatusCode`, ``message`` the server's (or the
    client's) explanation, ``method`` the call that failed (``""`` when the
    error happened before any call, e.g. a file that cannot be read).
    """

    code: grpc.StatusCode = grpc.StatusCode.UNKNOWN

    def __init__(self, message: str, code: Optional[grpc.StatusCode] = None, method: str = ""):
        super().__init__(message)
        self.message = message
        if code is not None:
            self.code = code
        self.method = method

    def __str__(self) -> str:
        return f"{self.code.name}: {self.message}"


class Cancelled(RoarError):
    """The call was cancelled (e.g. a watch that was closed)."""
    code = grpc.StatusCode.CANCELLED


class Unknown(RoarError):
    """The server failed in a way it did not classify."""
    code = grpc.StatusCode.UNKNOWN


class InvalidArgument(RoarError, ValueError):
    """The request (or a file given to the client) is malformed."""
    code = grpc.StatusCode.INVALID_ARGUMENT


class DeadlineExceeded(RoarError, TimeoutError):
    """The call did not finish within the client's timeout."""
    code = grpc.StatusCode.DEADLINE_EXCEEDED


class NotFound(RoarError, LookupError):
    """The object, job, model, site or token does not exist."""
    code = grpc.StatusCode.NOT_FOUND


class AlreadyExists(RoarError):
    """Something of that name exists already."""
    code = grpc.StatusCode.ALREADY_EXISTS


class PermissionDenied(RoarError):
    """The token is valid but its role does not allow the call."""
    code = grpc.StatusCode.PERMISSION_DENIED


class ResourceExhausted(RoarError):
    """A limit was hit (batch size, message size, server load)."""
    code = grpc.StatusCode.RESOURCE_EXHAUSTED


class FailedPrecondition(RoarError):
    """The call is not possible in the current state (e.g. nothing to roll back to)."""
    code = grpc.StatusCode.FAILED_PRECONDITION


class Aborted(RoarError):
    """A conflict (serialization failure); the call may be retried."""
    code = grpc.StatusCode.ABORTED


class OutOfRange(RoarError):
    """E.g. a watch resumed from a revision the server no longer keeps."""
    code = grpc.StatusCode.OUT_OF_RANGE


class Unimplemented(RoarError):
    """The server does not offer the call."""
    code = grpc.StatusCode.UNIMPLEMENTED


class Internal(RoarError):
    """A bug or broken invariant in the server."""
    code = grpc.StatusCode.INTERNAL


class Unavailable(RoarError, ConnectionError):
    """The server cannot be reached (wrong address, down, restarting, TLS refused)."""
    code = grpc.StatusCode.UNAVAILABLE


class DataLoss(RoarError):
    """Unrecoverable data loss."""
    code = grpc.StatusCode.DATA_LOSS


class Unauthenticated(RoarError, PermissionError):
    """No token, or a token the server does not know (wrong, revoked)."""
    code = grpc.StatusCode.UNAUTHENTICATED


_BY_CODE: Dict[grpc.StatusCode, Type[RoarError]] = {
    cls.code: cls
    for cls in (Cancelled, Unknown, InvalidArgument, DeadlineExceeded, NotFound, AlreadyExists,
                PermissionDenied, ResourceExhausted, FailedPrecondition, Aborted, OutOfRange,
                Unimplemented, Internal, Unavailable, DataLoss, Unauthenticated)
}


def error_for(code: grpc.StatusCode, message: str, method: str = "") -> RoarError:
    """The exception of the class that matches ``code``."""
    return _BY_CODE.get(code, Unknown)(message, code, method)


def from_rpc_error(error: grpc.RpcError, method: str, address: str) -> RoarError:
    """Turns a failed gRPC call into a RoarError; connection failures name the server
    (as the C++ client does: ``Observe: server 127.0.0.1:1: ...``)."""
    code = error.code() if hasattr(error, "code") else grpc.StatusCode.UNKNOWN
    details = (error.details() if hasattr(error, "details") else None) or str(error)
    if code in (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED):
        details = f"{method}: server {address}: {details}"
    return error_for(code, details, method)
