"""Conversions between the wire messages (roar.v1) and the dataclasses of roar.types."""
from __future__ import annotations

import datetime as _dt
from typing import Any, Optional

from roar import types as t
from roar.v1 import common_pb2, knowledge_pb2, learner_pb2, sites_pb2, tokens_pb2
from roar.v1 import affordance_pb2

_SOURCE_TO_WIRE = {
    t.Source.MANUAL: common_pb2.SOURCE_MANUAL,
    t.Source.DOMAIN: common_pb2.SOURCE_DOMAIN,
    t.Source.TEXT: common_pb2.SOURCE_TEXT,
    t.Source.EXECUTION: common_pb2.SOURCE_EXECUTION,
    t.Source.IMPORT: common_pb2.SOURCE_IMPORT,
}
_SOURCE_FROM_WIRE = {v: k for k, v in _SOURCE_TO_WIRE.items()}
_PROVENANCE = {
    common_pb2.PROVENANCE_KNOWN: t.Provenance.KNOWN,
    common_pb2.PROVENANCE_INFERRED: t.Provenance.INFERRED,
}
_JOB_STATE = {
    learner_pb2.JOB_STATE_QUEUED: t.JobState.QUEUED,
    learner_pb2.JOB_STATE_RUNNING: t.JobState.RUNNING,
    learner_pb2.JOB_STATE_SUCCEEDED: t.JobState.SUCCEEDED,
    learner_pb2.JOB_STATE_FAILED: t.JobState.FAILED,
    learner_pb2.JOB_STATE_CANCELLED: t.JobState.CANCELLED,
    learner_pb2.JOB_STATE_SKIPPED: t.JobState.SKIPPED,
}
_ROLE_TO_WIRE = {
    t.TokenRole.READER: tokens_pb2.TOKEN_ROLE_READER,
    t.TokenRole.WRITER: tokens_pb2.TOKEN_ROLE_WRITER,
    t.TokenRole.ADMIN: tokens_pb2.TOKEN_ROLE_ADMIN,
}
_ROLE_FROM_WIRE = {v: k for k, v in _ROLE_TO_WIRE.items()}
_CHANGE_KIND = {
    affordance_pb2.CHANGE_KIND_HELLO: t.ChangeKind.HELLO,
    affordance_pb2.CHANGE_KIND_FACTS: t.ChangeKind.FACTS,
    affordance_pb2.CHANGE_KIND_MODEL: t.ChangeKind.MODEL,
    affordance_pb2.CHANGE_KIND_PREDICATES: t.ChangeKind.PREDICATES,
    affordance_pb2.CHANGE_KIND_FEATURES: t.ChangeKind.FEATURES,
    affordance_pb2.CHANGE_KIND_REMOVED: t.ChangeKind.REMOVED,
}


def source_to_wire(source: Any) -> int:
    """A Source (or its name, e.g. "execution") as the wire enum; ValueError if unknown."""
    try:
        return _SOURCE_TO_WIRE[t.Source(source)]
    except ValueError:
        names = ", ".join(s.value for s in t.Source)
        raise ValueError(f"source '{source}' is not one of {names}") from None


def role_to_wire(role: Any) -> int:
    """A TokenRole (or its name) as the wire enum; ValueError if unknown."""
    try:
        return _ROLE_TO_WIRE[t.TokenRole(role)]
    except ValueError:
        raise ValueError(f"role '{role}' is not one of reader, writer, admin") from None


def _time(ts: Any, present: bool = True) -> Optional[_dt.datetime]:
    if not present or (ts.seconds == 0 and ts.nanos == 0):
        return None
    return ts.ToDatetime(tzinfo=_dt.timezone.utc)


def _unix(seconds: int) -> Optional[_dt.datetime]:
    return _dt.datetime.fromtimestamp(seconds, _dt.timezone.utc) if seconds else None


def evidence(msg: common_pb2.EvidenceSummary, present: bool) -> Optional[t.Evidence]:
    if not present:
        return None
    return t.Evidence(
        observation_count=msg.observation_count,
        sources={_SOURCE_FROM_WIRE.get(s.source, t.Source.MANUAL).value: s.count
                 for s in msg.sources},
        total_weight=msg.total_weight,
        last_observed=_time(msg.last_observed, msg.HasField("last_observed")))


def provenance(value: int) -> t.Provenance:
    return _PROVENANCE.get(value, t.Provenance.UNKNOWN)


def affordance(msg: common_pb2.Affordance) -> t.Affordance:
    return t.Affordance(action=msg.action, role=msg.role, predicate=msg.predicate,
                        score=msg.score, confidence=msg.confidence,
                        provenance=provenance(msg.provenance),
                        evidence=evidence(msg.evidence, msg.HasField("evidence")),
                        model_version=msg.model_version)


def affordances(msg: affordance_pb2.GetAffordancesResponse) -> t.Affordances:
    return t.Affordances(object=msg.object, affordances=[affordance(a) for a in msg.affordances],
                         revision=msg.revision)


def _match(msg: affordance_pb2.ObjectMatch) -> t.ObjectMatch:
    return t.ObjectMatch(
        object=msg.object, rank=msg.rank,
        evidence=[t.PredicateEvidence(
            predicate=e.predicate, action=e.action, role=e.role, score=e.score,
            confidence=e.confidence, provenance=provenance(e.provenance),
            evidence=evidence(e.evidence, e.HasField("evidence")),
            model_version=e.model_version) for e in msg.evidence])


def objects(msg: affordance_pb2.FindObjectsResponse) -> t.Objects:
    return t.Objects(matches=[_match(m) for m in msg.matches],
                     unknown_objects=list(msg.unknown_objects), revision=msg.revision)


def substitutes(msg: affordance_pb2.FindSubstitutesResponse) -> t.Substitutes:
    required = list(msg.required_predicates)
    return t.Substitutes(
        missing_object=msg.missing_object, required_predicates=required,
        substitutes=[_match(m) for m in msg.substitutes],
        unknown_scene_objects=list(msg.unknown_scene_objects),
        rejected=[t.Rejection(object=r.object,
                              missing=[required[i] for i in r.missing if i < len(required)])
                  for r in msg.rejected],
        unmet_predicates=list(msg.unmet_predicates), revision=msg.revision,
        required_inferred_from=list(msg.required_inferred_from))


def cell_score(msg: common_pb2.CellScore) -> t.CellScore:
    return t.CellScore(
        cell=t.Cell(msg.cell.object, msg.cell.action, msg.cell.role), predicate=msg.predicate,
        score=msg.score, confidence=msg.confidence, provenance=provenance(msg.provenance),
        evidence=evidence(msg.evidence, msg.HasField("evidence")),
        model_version=msg.model_version)


def change(msg: affordance_pb2.AffordanceChange) -> t.Change:
    return t.Change(revision=msg.revision, server_instance=msg.server_instance,
                    kind=_CHANGE_KIND.get(msg.kind, t.ChangeKind.UNSPECIFIED), object=msg.object,
                    affordances=[affordance(a) for a in msg.affordances],
                    model_version=msg.model_version)


def observation(obs: t.Observation, default_source: Any) -> knowledge_pb2.Observation:
    msg = knowledge_pb2.Observation(
        object=obs.object, action=obs.action, role=obs.role, score=float(obs.score),
        source=source_to_wire(obs.source if obs.source is not None else default_source),
        author=obs.author, predicate=obs.predicate)
    if obs.weight is not None:
        msg.weight = float(obs.weight)
    return msg


def observe_result(request_id: str, msg: knowledge_pb2.ObserveResponse) -> t.ObserveResult:
    return t.ObserveResult(request_id=request_id,
                           keys=[t.ObservationKey(k.site, k.id) for k in msg.keys],
                           replayed=msg.replayed,
                           committed_at=_time(msg.committed_at, msg.HasField("committed_at")))


def predicate(msg: common_pb2.Predicate) -> t.Predicate:
    return t.Predicate(name=msg.name, action=msg.action, role=msg.role)


def features(msg: knowledge_pb2.GetFeaturesResponse) -> t.Features:
    return t.Features(objects={o.object: dict(o.features) for o in msg.objects},
                      unknown_objects=list(msg.unknown_objects))


def job(msg: learner_pb2.Job) -> t.Job:
    return t.Job(id=msg.id, learner=msg.learner,
                 state=_JOB_STATE.get(msg.state, t.JobState.UNSPECIFIED), progress=msg.progress,
                 log=list(msg.log), created_at=_time(msg.created_at, msg.HasField("created_at")),
                 started_at=_time(msg.started_at, msg.HasField("started_at")),
                 finished_at=_time(msg.finished_at, msg.HasField("finished_at")),
                 model_version=msg.model_version, error=msg.error, trigger=msg.trigger,
                 parameters=dict(msg.parameters))


def _bins(bins: Any) -> list:
    return [t.ReliabilityBin(lower=b.lower, upper=b.upper, mean_predicted=b.mean_predicted,
                             observed_rate=b.observed_rate, weight=b.weight, count=b.count)
            for b in bins]


def model(msg: learner_pb2.Model) -> t.Model:
    return t.Model(version=msg.version, learner=msg.learner, parameters=dict(msg.parameters),
                   training_size=msg.training_size, metrics=dict(msg.metrics),
                   trained_at=_time(msg.trained_at, msg.HasField("trained_at")),
                   active=msg.active, status=msg.status, reason=msg.reason,
                   data_snapshot=msg.data_snapshot, prediction_count=msg.prediction_count,
                   predictions_pruned=msg.predictions_pruned, reliability=_bins(msg.reliability),
                   base_rate_reliability=_bins(msg.base_rate_reliability))


def site(msg: sites_pb2.Site) -> t.Site:
    return t.Site(name=msg.name, dsn=msg.dsn, state=msg.state, enabled=msg.enabled,
                  lag_bytes=msg.lag_bytes,
                  seconds_since_last_message=msg.seconds_since_last_message,
                  apply_errors=msg.apply_errors, sync_errors=msg.sync_errors,
                  last_error=msg.last_error, slot=msg.slot, stop_error=msg.stop_error,
                  resume_command=msg.resume_command, resume_sql=msg.resume_sql)


def sites(msg: sites_pb2.ListSitesResponse) -> t.Sites:
    return t.Sites(site=msg.site, sites=[site(s) for s in msg.sites],
                   warnings=list(msg.warnings),
                   conflicts=[t.PredicateConflict(held=c.held, offered=c.offered,
                                                  seen_at=c.seen_at) for c in msg.conflicts])


def token(msg: tokens_pb2.Token) -> t.Token:
    return t.Token(id=msg.id, name=msg.name, role=_ROLE_FROM_WIRE.get(msg.role, t.TokenRole.READER),
                   created_at=_unix(msg.created_at), revoked_at=_unix(msg.revoked_at))
