"""Every client operation written once, as a generator that yields the calls it needs
(and the pauses between polls) and returns the result: the blocking client
(roar.Client) and the asyncio one (roar.aio.Client) each drive them."""
from __future__ import annotations

import csv
import dataclasses
import getpass
import io
import math
import re
import secrets
import socket
from typing import Any, Dict, Generator, Iterable, List, Mapping, Optional, Sequence, Union

from roar import _convert as conv
from roar import types as t
from roar._errors import DeadlineExceeded, InvalidArgument, NotFound, RoarError
from roar._grpc_health import health_pb2
from roar.v1 import affordance_pb2, common_pb2, knowledge_pb2, learner_pb2, sites_pb2, tokens_pb2

# Observations per Observe request of import_csv (the CLI's default --batch).
IMPORT_BATCH = 500


@dataclasses.dataclass
class Call:
    """One unary call: service (stub) name, method name, request; retried on UNAVAILABLE
    unless ``retry`` is False."""
    service: str
    method: str
    request: Any
    retry: bool = True
    # Seconds for each attempt when the call needs more than the client's timeout.
    timeout: Optional[float] = None


@dataclasses.dataclass
class Sleep:
    """A pause between two polls."""
    seconds: float


Op = Generator[Union[Call, Sleep], Any, Any]


def new_request_id() -> str:
    """A new random request id (32 hex digits, as the C++ client's NewRequestId)."""
    return secrets.token_hex(16)


def health(service: str) -> Op:
    resp = yield Call("health", "Check", health_pb2.HealthCheckRequest(service=service))
    return health_pb2.HealthCheckResponse.ServingStatus.Name(resp.status)


def affordances(obj: str, min_score: Optional[float], min_confidence: float,
                known_only: bool) -> Op:
    req = affordance_pb2.GetAffordancesRequest(object=obj, min_confidence=min_confidence,
                                               include_inferred=not known_only)
    if min_score is not None:
        req.min_score = min_score
    return conv.affordances((yield Call("affordances", "GetAffordances", req)))


def _names(value: Union[str, Iterable[str], None], what: str) -> List[str]:
    if value is None:
        return []
    if isinstance(value, str):
        return [n for n in value.split(",") if n]
    names = list(value)
    for n in names:
        if not isinstance(n, str):
            raise InvalidArgument(f"{what}: expected names (str), got {type(n).__name__}")
    return names


def objects(with_: Union[str, Iterable[str]], among: Union[str, Iterable[str], None],
            min_score: Optional[float], min_confidence: float, known_only: bool,
            limit: int, min_inferred_score: Optional[float] = None) -> Op:
    predicates = _names(with_, "with_")
    if not predicates:
        raise InvalidArgument("objects: with_ needs at least one predicate")
    req = affordance_pb2.FindObjectsRequest(predicates=predicates, among=_names(among, "among"),
                                            min_confidence=min_confidence,
                                            include_inferred=not known_only, limit=limit)
    if min_score is not None:
        req.min_score = min_score
    if min_inferred_score is not None:
        req.min_inferred_score = min_inferred_score
    return conv.objects((yield Call("affordances", "FindObjects", req)))


def substitutes(obj: str, scene: Union[str, Iterable[str]], require: Union[str, Iterable[str], None],
                min_score: Optional[float], min_confidence: float, known_only: bool,
                limit: int, min_inferred_score: Optional[float] = None, category: str = "",
                categories: Optional[Mapping[str, str]] = None) -> Op:
    req = affordance_pb2.FindSubstitutesRequest(
        missing_object=obj, required_predicates=_names(require, "require"),
        scene_objects=_names(scene, "scene"), min_confidence=min_confidence,
        include_inferred=not known_only, limit=limit, missing_category=category)
    for name, cat in (categories or {}).items():
        req.scene_categories[name] = cat
    if min_score is not None:
        req.min_score = min_score
    if min_inferred_score is not None:
        req.min_inferred_score = min_inferred_score
    return conv.substitutes((yield Call("affordances", "FindSubstitutes", req)))


def scores(cells: Iterable[Any], known_only: bool) -> Op:
    req = affordance_pb2.ScoreRelationsRequest(include_inferred=not known_only)
    for c in cells:
        obj, action, role = (c.object, c.action, c.role) if isinstance(c, t.Cell) else c
        req.cells.add(object=obj, action=action, role=role)
    resp = yield Call("affordances", "ScoreRelations", req)
    return [conv.cell_score(s) for s in resp.scores]


def score(obj: str, action: str, role: str, known_only: bool) -> Op:
    return (yield from scores([(obj, action, role)], known_only))[0]


def _observation(value: Any) -> t.Observation:
    if isinstance(value, t.Observation):
        return value
    if isinstance(value, Mapping):
        return t.Observation(**value)
    if isinstance(value, (tuple, list)) and 4 <= len(value) <= 5:
        return t.Observation(*value)
    raise InvalidArgument("observe: expected roar.Observation, a dict of its fields or an "
                          f"(object, action, role, score[, weight]) tuple, got {value!r}")


def observe(observations: Any, source: Any, author: str, request_id: Optional[str]) -> Op:
    if isinstance(observations, (t.Observation, Mapping)) or (
            isinstance(observations, tuple) and observations and isinstance(observations[0], str)):
        items = [observations]
    elif isinstance(observations, Iterable) and not isinstance(observations, (str, bytes)):
        items = list(observations)
    else:
        raise InvalidArgument(f"observe: expected observations, got {observations!r}")
    if not items:
        raise InvalidArgument("observe: no observations")
    req = knowledge_pb2.ObserveRequest(request_id=request_id or new_request_id())
    try:
        for value in items:
            obs = _observation(value)
            if not obs.author and author:
                obs = dataclasses.replace(obs, author=author)
            req.observations.append(conv.observation(obs, source))
    except (ValueError, TypeError) as e:
        if isinstance(e, RoarError):
            raise
        raise InvalidArgument(f"observe: {e}") from None
    resp = yield Call("knowledge", "Observe", req)
    return conv.observe_result(req.request_id, resp)


def _fnv1a(data: bytes) -> int:
    h = 1469598103934665603
    for byte in data:
        h = ((h ^ byte) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def default_author() -> str:
    """user@host, as the roar CLI writes it."""
    try:
        user = getpass.getuser() or "user"
    except Exception:  # no user name in the environment or passwd
        user = "user"
    return f"{user}@{socket.gethostname() or 'localhost'}"


_COLUMNS = ("object", "action", "preposition", "predicate", "score", "weight", "source")


def _parse_unit(text: str) -> Optional[float]:
    try:
        v = float(text)
    except ValueError:
        return None
    return v if math.isfinite(v) and 0 <= v <= 1 and text.strip() == text else None


def read_knowledge_csv(path: str, source: str, author: str) -> "tuple[bytes, list, list]":
    """Parses a knowledge CSV as `roar import` does; the whole file before anything is sent.
    Returns (contents, observations, their line numbers)."""
    default = t.Source(source) if source in {s.value for s in t.Source} else None
    if default is None:
        raise InvalidArgument(f"import_csv: source '{source}' is unknown")
    try:
        with open(path, "rb") as f:
            contents = f.read()
    except OSError as e:
        raise NotFound(f"cannot read '{path}': {e.strerror}") from None
    try:
        text = contents.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InvalidArgument(f"{path}: not UTF-8 text (byte {e.start})") from None
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    rows: List[tuple] = []
    try:
        for fields in reader:
            if fields == [] or fields == [""]:
                continue
            rows.append((reader.line_num, fields))
    except csv.Error as e:
        raise InvalidArgument(f"{path}:{reader.line_num}: {e}") from None
    if not rows:
        raise InvalidArgument(f"{path}: empty file")
    header_line, header = rows[0]
    col: Dict[str, int] = {}
    for i, name in enumerate(header):
        key = name.lower()
        key = "preposition" if key == "role" else key
        if key not in _COLUMNS:
            raise InvalidArgument(
                f"{path}:{header_line}: unknown column '{name}' (expected object, action, "
                "preposition or role, score, predicate, weight, source)")
        col[key] = i
    for required in ("object", "action", "preposition", "score"):
        if required not in col:
            raise InvalidArgument(f"{path}:{header_line}: missing column '{required}'")
    observations: List[t.Observation] = []
    lines: List[int] = []
    for line, fields in rows[1:]:
        if len(fields) != len(header):
            raise InvalidArgument(
                f"{path}:{line}: {len(fields)} fields, the header has {len(header)}")

        def get(name: str) -> str:
            return fields[col[name]] if name in col else ""

        for name in ("object", "action", "preposition"):
            if not get(name):
                raise InvalidArgument(f"{path}:{line}: empty {name}")
        value = _parse_unit(get("score"))
        if value is None:
            raise InvalidArgument(f"{path}:{line}: score '{get('score')}' is not a number in [0, 1]")
        weight: Optional[float] = None
        if get("weight"):
            try:
                weight = float(get("weight"))
            except ValueError:
                weight = -1.0
            if not (math.isfinite(weight) and weight > 0):
                raise InvalidArgument(
                    f"{path}:{line}: weight '{get('weight')}' is not a number > 0")
        src = default
        if get("source"):
            try:
                src = t.Source(get("source"))
            except ValueError:
                raise InvalidArgument(
                    f"{path}:{line}: source '{get('source')}' is unknown") from None
        observations.append(t.Observation(get("object"), get("action"), get("preposition"),
                                          value, weight, src, author, get("predicate")))
        lines.append(line)
    return contents, observations, lines


_REJECTED = re.compile(r"observations\[(\d+)\]")


def import_csv(path: str, source: str, author: Optional[str], batch: int) -> Op:
    if batch < 1:
        raise InvalidArgument("import_csv: batch must be at least 1")
    contents, observations, lines = read_knowledge_csv(path, source, author or default_author())
    # The request ids of `roar import`: importing a file again, with either, stores nothing.
    digest = _fnv1a(contents + b"\n" + source.encode())
    stored = replayed = 0
    for b, begin in enumerate(range(0, len(observations), batch)):
        chunk = observations[begin:begin + batch]
        req = knowledge_pb2.ObserveRequest(request_id=f"import-{digest:016x}-{b}")
        req.observations.extend(conv.observation(o, source) for o in chunk)
        try:
            resp = yield Call("knowledge", "Observe", req)
        except RoarError as e:
            m = _REJECTED.search(e.message)
            if m and begin + int(m.group(1)) < len(lines):
                e.message = f"{path}:{lines[begin + int(m.group(1))]}: {e.message}"
                e.args = (e.message,)
            raise
        if resp.replayed:
            replayed += len(chunk)
        else:
            stored += len(chunk)
    return t.ImportResult(file=path, observations=len(observations), stored=stored,
                          already_stored=replayed)


def set_features(obj: str, features: Mapping[str, float], replace: bool) -> Op:
    req = knowledge_pb2.SetFeaturesRequest(object=obj, replace=replace)
    for k, v in features.items():
        req.features[k] = float(v)
    return dict((yield Call("knowledge", "SetFeatures", req)).features)


def features(objs: Sequence[str]) -> Op:
    req = knowledge_pb2.GetFeaturesRequest(objects=list(objs))
    return conv.features((yield Call("knowledge", "GetFeatures", req)))


def define_predicate(name: str, action: str, role: str) -> Op:
    req = knowledge_pb2.DefinePredicateRequest(
        predicate=common_pb2.Predicate(name=name, action=action, role=role))
    resp = yield Call("knowledge", "DefinePredicate", req)
    return t.PredicateDefinition(conv.predicate(resp.predicate), resp.created)


def predicates() -> Op:
    result: List[t.Predicate] = []
    req = knowledge_pb2.ListPredicatesRequest()
    while True:
        resp = yield Call("knowledge", "ListPredicates", req)
        result.extend(conv.predicate(p) for p in resp.predicates)
        if not resp.next_page_token:
            return result
        req.page_token = resp.next_page_token


_KINDS = {"objects": knowledge_pb2.ENTITY_KIND_OBJECT, "actions": knowledge_pb2.ENTITY_KIND_ACTION,
          "roles": knowledge_pb2.ENTITY_KIND_ROLE}


def entities(kind: str, prefix: str) -> Op:
    if kind not in _KINDS:
        raise InvalidArgument(f"entities: kind '{kind}' is not one of objects, actions, roles")
    names: List[str] = []
    req = knowledge_pb2.ListEntitiesRequest(kind=_KINDS[kind], prefix=prefix)
    while True:
        resp = yield Call("knowledge", "ListEntities", req)
        names.extend(resp.names)
        if not resp.next_page_token:
            return names
        req.page_token = resp.next_page_token


def get_job(job_id: str) -> Op:
    return conv.job((yield Call("learner", "GetJob", learner_pb2.GetJobRequest(job_id=job_id))))


def train(learner: str, parameters: Optional[Mapping[str, Any]], request_id: Optional[str],
          wait: bool, wait_timeout: Optional[float], poll: float) -> Op:
    req = learner_pb2.StartTrainingRequest(learner=learner,
                                           request_id=request_id or new_request_id())
    for k, v in (parameters or {}).items():
        req.parameters[k] = str(v)
    job_id = (yield Call("learner", "StartTraining", req)).job_id
    job = yield from get_job(job_id)
    waited = 0.0
    while wait and not job.done:
        if wait_timeout is not None and waited >= wait_timeout:
            raise DeadlineExceeded(f"train: job {job_id} still {job.state.value} after "
                                   f"{wait_timeout:g} s", method="GetJob")
        yield Sleep(poll)
        waited += poll
        job = yield from get_job(job_id)
    return job


def jobs(limit: int) -> Op:
    resp = yield Call("learner", "ListJobs", learner_pb2.ListJobsRequest(limit=limit))
    return [conv.job(j) for j in resp.jobs]


def cancel_job(job_id: str) -> Op:
    return conv.job((yield Call("learner", "CancelJob",
                                learner_pb2.CancelJobRequest(job_id=job_id))))


def models(limit: int) -> Op:
    resp = yield Call("learner", "ListModels", learner_pb2.ListModelsRequest(limit=limit))
    return [conv.model(m) for m in resp.models]


def activate(version: int) -> Op:
    return conv.model((yield Call("learner", "ActivateModel",
                                  learner_pb2.ActivateModelRequest(version=version))))


def rollback() -> Op:
    return conv.model((yield Call("learner", "RollbackModel", learner_pb2.RollbackModelRequest())))


# Site administration waits on the peer (a replication slot waits for the peer's open
# transactions): 60 s, as the C++ client and the CLI give it.
ADMIN_TIMEOUT = 60.0


def add_site(name: str, dsn: str) -> Op:
    return conv.site((yield Call("sites", "AddSite", sites_pb2.AddSiteRequest(name=name, dsn=dsn),
                                 timeout=ADMIN_TIMEOUT)))


def remove_site(name: str) -> Op:
    resp = yield Call("sites", "RemoveSite", sites_pb2.RemoveSiteRequest(name=name),
                      timeout=ADMIN_TIMEOUT)
    return t.SiteRemoval(resp.slot_dropped, resp.slot)


def list_sites() -> Op:
    return conv.sites((yield Call("sites", "ListSites", sites_pb2.ListSitesRequest())))


def resume_site(name: str) -> Op:
    return conv.site((yield Call("sites", "ResumeSite", sites_pb2.ResumeSiteRequest(name=name),
                                 timeout=ADMIN_TIMEOUT)))


def create_token(name: str, role: Any) -> Op:
    try:
        wire_role = conv.role_to_wire(role)
    except ValueError as e:
        raise InvalidArgument(f"tokens.create: {e}") from None
    # Not retried: a lost reply would leave a token whose secret nobody has.
    resp = yield Call("tokens", "CreateToken",
                      tokens_pb2.CreateTokenRequest(role=wire_role, name=name), retry=False)
    return t.CreatedToken(conv.token(resp.token), resp.secret)


def revoke_token(name: str) -> Op:
    return (yield Call("tokens", "RevokeToken", tokens_pb2.RevokeTokenRequest(name=name))).revoked


def list_tokens() -> Op:
    resp = yield Call("tokens", "ListTokens", tokens_pb2.ListTokensRequest())
    return [conv.token(x) for x in resp.tokens]
