"""roar: the Python client of ROAR, the affordance database for robots.

    import roar
    with roar.Client("127.0.0.1:50051") as client:
        print(client.substitutes("spoon", scene=["knife", "bowl"]).best)

Results are dataclasses of roar.types (each with ``to_dict()``); errors are subclasses of
roar.RoarError carrying the gRPC status code and the server's message. roar.aio.Client is
the same client on asyncio.
"""
from roar._errors import (Aborted, AlreadyExists, Cancelled, DataLoss, DeadlineExceeded,
                          FailedPrecondition, Internal, InvalidArgument, NotFound, OutOfRange,
                          PermissionDenied, ResourceExhausted, RoarError, Unauthenticated,
                          Unavailable, Unimplemented, Unknown)
from roar._ops import new_request_id
from roar.client import Client, Watch
from roar.types import (Affordance, Affordances, Cell, CellScore, Change, ChangeKind,
                        CreatedToken, Evidence, Features, ImportResult, Job, JobState, Model,
                        ObjectMatch, Objects, Observation, ObservationKey, ObserveResult,
                        Predicate, PredicateConflict, PredicateDefinition, PredicateEvidence,
                        Provenance,
                        Rejection, ReliabilityBin, Site, SiteRemoval, Sites, Source,
                        Substitutes, Token, TokenRole)

__version__ = "0.1.0"

__all__ = [
    "Client", "Watch", "new_request_id",
    "RoarError", "Aborted", "AlreadyExists", "Cancelled", "DataLoss", "DeadlineExceeded",
    "FailedPrecondition", "Internal", "InvalidArgument", "NotFound", "OutOfRange",
    "PermissionDenied", "ResourceExhausted", "Unauthenticated", "Unavailable", "Unimplemented",
    "Unknown",
    "Affordance", "Affordances", "Cell", "CellScore", "Change", "ChangeKind", "CreatedToken",
    "Evidence", "Features", "ImportResult", "Job", "JobState", "Model", "ObjectMatch", "Objects",
    "Observation", "ObservationKey", "ObserveResult", "Predicate", "PredicateConflict",
    "PredicateDefinition",
    "PredicateEvidence", "Provenance", "Rejection", "ReliabilityBin", "Site", "SiteRemoval",
    "Sites", "Source", "Substitutes", "Token", "TokenRole",
]
from roar import aio  # noqa: E402  (roar.aio.Client after `import roar`)
