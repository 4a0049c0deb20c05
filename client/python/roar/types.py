"""The results and inputs of the ROAR client as typed dataclasses."""
from __future__ import annotations

import dataclasses
import datetime as _dt
import enum
from typing import Any, Dict, List, Optional


def _plain(value: Any) -> Any:
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, _dt.datetime):
        return value.isoformat()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


class Record:
    """Base of every result: ``to_dict()`` gives plain JSON-ready values
    (enums as their names, times as ISO 8601 strings)."""

    def to_dict(self) -> Dict[str, Any]:
        """The record as a dict of plain values (fit for ``json.dumps``)."""
        return _plain(self)


class Source(str, enum.Enum):
    """Where an observation comes from."""
    MANUAL = "manual"
    DOMAIN = "domain"
    TEXT = "text"
    EXECUTION = "execution"
    IMPORT = "import"


class Provenance(str, enum.Enum):
    """How ROAR knows a score: from evidence, from the active model, or not at all."""
    KNOWN = "known"
    INFERRED = "inferred"
    UNKNOWN = "unknown"


class JobState(str, enum.Enum):
    """The life of a training job."""
    UNSPECIFIED = "unspecified"
    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"
    SKIPPED = "skipped"


class TokenRole(str, enum.Enum):
    """What a token may do; each role includes the ones before it."""
    READER = "reader"
    WRITER = "writer"
    ADMIN = "admin"


class ChangeKind(str, enum.Enum):
    """What a change of the watch stream reports."""
    HELLO = "hello"
    FACTS = "facts"
    MODEL = "model"
    PREDICATES = "predicates"
    FEATURES = "features"
    REMOVED = "removed"
    UNSPECIFIED = "unspecified"


@dataclasses.dataclass(frozen=True)
class Evidence(Record):
    """The evidence behind a known fact."""
    observation_count: int
    sources: Dict[str, int]
    total_weight: float
    last_observed: Optional[_dt.datetime]


@dataclasses.dataclass(frozen=True)
class Affordance(Record):
    """One affordance of an object: what it does in which role, how sure ROAR is."""
    action: str
    role: str
    predicate: str
    score: float
    confidence: float
    provenance: Provenance
    evidence: Optional[Evidence] = None
    model_version: int = 0


@dataclasses.dataclass(frozen=True)
class Affordances(Record):
    """Every affordance of one object (known facts first), at a snapshot revision."""
    object: str
    affordances: List[Affordance]
    revision: int


@dataclasses.dataclass(frozen=True)
class PredicateEvidence(Record):
    """A candidate's cell for one required predicate."""
    predicate: str
    action: str
    role: str
    score: float
    confidence: float
    provenance: Provenance
    evidence: Optional[Evidence] = None
    model_version: int = 0


@dataclasses.dataclass(frozen=True)
class ObjectMatch(Record):
    """An object that holds every required predicate; ``rank`` in [0, 1], higher first."""
    object: str
    rank: float
    evidence: List[PredicateEvidence]


@dataclasses.dataclass(frozen=True)
class Objects(Record):
    """Objects holding every asked-for predicate, best first."""
    matches: List[ObjectMatch]
    unknown_objects: List[str]
    revision: int


@dataclasses.dataclass(frozen=True)
class Rejection(Record):
    """A scene object that lacks some required predicates (named in ``missing``)."""
    object: str
    missing: List[str]


@dataclasses.dataclass(frozen=True)
class Substitutes(Record):
    """The answer to "which scene object can replace the missing one" (paper, Alg. 1)."""
    missing_object: str
    required_predicates: List[str]
    substitutes: List[ObjectMatch]
    unknown_scene_objects: List[str]
    rejected: List[Rejection]
    unmet_predicates: List[str]
    revision: int
    #: For a missing object ROAR has never observed: the known objects the lexicon
    #: inferred its required predicates from, nearest first.
    required_inferred_from: List[str] = dataclasses.field(default_factory=list)

    @property
    def best(self) -> Optional[str]:
        """The best substitute's name, or None when nothing qualifies."""
        return self.substitutes[0].object if self.substitutes else None


@dataclasses.dataclass(frozen=True)
class Cell(Record):
    """One (object, action, role) cell; the action's main role is ``"null"``."""
    object: str
    action: str
    role: str


@dataclasses.dataclass(frozen=True)
class CellScore(Record):
    """Score, confidence and provenance of one cell (UNKNOWN is not an error)."""
    cell: Cell
    predicate: str
    score: float
    confidence: float
    provenance: Provenance
    evidence: Optional[Evidence] = None
    model_version: int = 0


@dataclasses.dataclass(frozen=True)
class Observation(Record):
    """One piece of evidence to record: ``score`` in [0, 1], ``weight`` > 0 (None: 1),
    ``source`` None takes the ``source`` given to ``observe``."""
    object: str
    action: str
    role: str
    score: float
    weight: Optional[float] = None
    source: Optional[Source] = None
    author: str = ""
    predicate: str = ""


@dataclasses.dataclass(frozen=True)
class ObservationKey(Record):
    """Primary key of a stored observation: the site that made it and its id there."""
    site: str
    id: int


@dataclasses.dataclass(frozen=True)
class ObserveResult(Record):
    """What ``observe`` stored: one key per observation, in order. ``replayed`` is True
    when this request id had been stored before (nothing new was written)."""
    request_id: str
    keys: List[ObservationKey]
    replayed: bool
    committed_at: Optional[_dt.datetime]


@dataclasses.dataclass(frozen=True)
class ImportResult(Record):
    """What ``import_csv`` did: observations read, newly stored, already stored before."""
    file: str
    observations: int
    stored: int
    already_stored: int


@dataclasses.dataclass(frozen=True)
class Predicate(Record):
    """A planning predicate: the name a planning domain uses for (action, role)."""
    name: str
    action: str
    role: str


@dataclasses.dataclass(frozen=True)
class PredicateDefinition(Record):
    """A stored predicate definition; ``created`` if the (action, role) had none."""
    predicate: Predicate
    created: bool


@dataclasses.dataclass(frozen=True)
class Features(Record):
    """Feature vectors by object, and the asked-for objects ROAR has never heard of."""
    objects: Dict[str, Dict[str, float]]
    unknown_objects: List[str]


@dataclasses.dataclass(frozen=True)
class Change(Record):
    """One message of the watch stream. Resume with ``from_revision=revision``."""
    revision: int
    server_instance: str
    kind: ChangeKind
    object: str
    affordances: List[Affordance]
    model_version: int


@dataclasses.dataclass(frozen=True)
class Job(Record):
    """A training job."""
    id: str
    learner: str
    state: JobState
    progress: float
    log: List[str]
    created_at: Optional[_dt.datetime]
    started_at: Optional[_dt.datetime]
    finished_at: Optional[_dt.datetime]
    model_version: int
    error: str
    trigger: str
    parameters: Dict[str, str]

    @property
    def done(self) -> bool:
        """Whether the job has ended (succeeded, failed, cancelled or skipped)."""
        return self.state in (JobState.SUCCEEDED, JobState.FAILED, JobState.CANCELLED,
                              JobState.SKIPPED)


@dataclasses.dataclass(frozen=True)
class ReliabilityBin(Record):
    """One bin [lower, upper) of a reliability diagram."""
    lower: float
    upper: float
    mean_predicted: float
    observed_rate: float
    weight: float
    count: int


@dataclasses.dataclass(frozen=True)
class Model(Record):
    """A trained model; ``status`` is promoted, rejected, candidate or retired."""
    version: int
    learner: str
    parameters: Dict[str, str]
    training_size: int
    metrics: Dict[str, float]
    trained_at: Optional[_dt.datetime]
    active: bool
    status: str
    reason: str
    data_snapshot: str
    prediction_count: int
    predictions_pruned: bool
    reliability: List[ReliabilityBin]
    base_rate_reliability: List[ReliabilityBin]


@dataclasses.dataclass(frozen=True)
class Site(Record):
    """A peer site and how replication from it is doing."""
    name: str
    dsn: str
    state: str
    enabled: bool
    lag_bytes: int
    seconds_since_last_message: float
    apply_errors: int
    sync_errors: int
    last_error: str
    slot: str
    # State "stopped": the error of the row that could not be applied, and how to resume.
    stop_error: str = ""
    resume_command: str = ""
    resume_sql: str = ""


@dataclasses.dataclass(frozen=True)
class PredicateConflict(Record):
    """A peer's definition of a predicate this site did not take (it serves ``held``)."""
    held: str
    offered: str
    seen_at: str


@dataclasses.dataclass(frozen=True)
class Sites(Record):
    """This site's name, its peers, warnings and predicate conflicts."""
    site: str
    sites: List[Site]
    warnings: List[str] = dataclasses.field(default_factory=list)
    conflicts: List[PredicateConflict] = dataclasses.field(default_factory=list)


@dataclasses.dataclass(frozen=True)
class SiteRemoval(Record):
    """Whether the peer's replication slot was dropped (else drop ``slot`` there by hand)."""
    slot_dropped: bool
    slot: str


@dataclasses.dataclass(frozen=True)
class Token(Record):
    """A bearer token (never its secret); ``revoked_at`` None while live."""
    id: int
    name: str
    role: TokenRole
    created_at: Optional[_dt.datetime]
    revoked_at: Optional[_dt.datetime]


@dataclasses.dataclass(frozen=True)
class CreatedToken(Record):
    """A new token and its secret, shown this once."""
    token: Token
    secret: str
