"""The methods of roar.Client and roar.aio.Client, written once: each builds an operation
of roar._ops and hands it to the client's driver (blocking, or a coroutine in roar.aio)."""
from __future__ import annotations

from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Union

from roar import _ops
from roar import types as t

Names = Union[str, Iterable[str]]


class Api:
    """Every call of the ROAR server. In roar.aio each method returns an awaitable of the
    same result."""

    def _drive(self, op: _ops.Op) -> Any:  # pragma: no cover - each client has its own
        raise NotImplementedError

    def health(self, service: str = "") -> str:
        """The server's health ("SERVING", "NOT_SERVING", "SERVICE_UNKNOWN"), of the whole
        server ("") or of one service such as "roar.v1.KnowledgeService"."""
        return self._drive(_ops.health(service))

    # ---------------------------------------------------------------- queries

    def affordances(self, obj: str, *, min_score: Optional[float] = None,
                    min_confidence: float = 0.0, known_only: bool = False) -> t.Affordances:
        """Every affordance of ``obj``: known facts first, then (unless ``known_only``) the
        active model's predictions. ``min_score`` None: every fact and the predictions with
        probability >= 0.5; a ``min_score`` below 0.5 lists the candidates too. NotFound if
        ROAR has never heard of it."""
        return self._drive(_ops.affordances(obj, min_score, min_confidence, known_only))

    def objects(self, with_: Names, *, among: Optional[Names] = None,
                min_score: Optional[float] = None, min_confidence: float = 0.0,
                known_only: bool = False, limit: int = 0,
                min_inferred_score: Optional[float] = None) -> t.Objects:
        """Objects holding every predicate in ``with_`` (e.g. ["cutWith", "stirWith"]),
        optionally only ``among`` some objects, best first. ``min_inferred_score`` (None:
        ``min_score``) is what an inferred predicate needs; below 0.5 it admits candidates."""
        return self._drive(_ops.objects(with_, among, min_score, min_confidence, known_only,
                                        limit, min_inferred_score))

    def substitutes(self, obj: str, *, scene: Names, require: Optional[Names] = None,
                    min_score: Optional[float] = None, min_confidence: float = 0.0,
                    known_only: bool = False, limit: int = 0,
                    min_inferred_score: Optional[float] = None,
                    category: str = "",
                    categories: Optional[Mapping[str, str]] = None) -> t.Substitutes:
        """Scene objects that can replace the missing ``obj`` (paper, Alg. 1), ranked: they
        hold every predicate in ``require`` (None: every predicate ``obj`` holds; for an
        ``obj`` ROAR has never observed, those the lexicon infers, by its name or
        ``category``, named in ``required_inferred_from``).
        ``min_inferred_score`` (None: ``min_score``) is what an inferred predicate needs;
        below 0.5 it admits candidates, ranked after every likelier substitute.
        ``categories`` gives scene objects ROAR has never observed a category for the lexicon."""
        return self._drive(_ops.substitutes(obj, scene, require, min_score, min_confidence,
                                            known_only, limit, min_inferred_score, category,
                                            categories))

    def score(self, obj: str, action: str, role: str, *, known_only: bool = False) -> t.CellScore:
        """Score, confidence and provenance of one cell (UNKNOWN provenance is no error)."""
        return self._drive(_ops.score(obj, action, role, known_only))

    def scores(self, cells: Iterable[Union[t.Cell, Sequence[str]]], *,
               known_only: bool = False) -> List[t.CellScore]:
        """Scores of many cells (roar.Cell or (object, action, role)), in order."""
        return self._drive(_ops.scores(cells, known_only))

    # ---------------------------------------------------------------- knowledge

    def observe(self, observations: Any, *, source: Union[t.Source, str] = t.Source.MANUAL,
                author: str = "", request_id: Optional[str] = None) -> t.ObserveResult:
        """Records evidence: one roar.Observation (or dict, or (object, action, role, score)
        tuple) or a list of them, stored in one transaction. The request carries an id
        (new unless given) and is retried on UNAVAILABLE with it, so a retry after a lost
        reply or a server restart stores nothing twice (``replayed`` tells)."""
        return self._drive(_ops.observe(observations, source, author, request_id))

    def import_csv(self, path: str, *, source: str = "import", author: Optional[str] = None,
                   batch: int = _ops.IMPORT_BATCH) -> t.ImportResult:
        """Imports a knowledge CSV (header: object, action, preposition or role, score, and
        optionally predicate, weight, source) as `roar import` does: the whole file is
        checked first (InvalidArgument names file:line), and importing it again, with this
        client or the CLI, stores nothing new."""
        return self._drive(_ops.import_csv(path, source, author, batch))

    def features(self, objects: Names) -> t.Features:
        """The feature vectors of objects (unknown ones listed, not an error)."""
        return self._drive(_ops.features(_ops._names(objects, "objects")))

    def set_features(self, obj: str, features: Mapping[str, float], *,
                     replace: bool = False) -> Dict[str, float]:
        """Sets named numeric features of ``obj``; returns its features afterwards."""
        return self._drive(_ops.set_features(obj, features, replace))

    def predicates(self) -> List[t.Predicate]:
        """Every predicate definition, by name (all pages)."""
        return self._drive(_ops.predicates())

    def define_predicate(self, name: str, action: str, role: str) -> t.PredicateDefinition:
        """Defines (or renames) the planning predicate of (action, role); needs an admin
        token when the server checks tokens."""
        return self._drive(_ops.define_predicate(name, action, role))

    def entities(self, kind: str = "objects", *, prefix: str = "") -> List[str]:
        """Names of "objects", "actions" or "roles", optionally starting with ``prefix``."""
        return self._drive(_ops.entities(kind, prefix))


class Learn:
    """Training jobs and models: ``client.learn``."""

    def __init__(self, api: Api):
        self._api = api

    def train(self, learner: str = "ha", parameters: Optional[Mapping[str, Any]] = None, *,
              request_id: Optional[str] = None, wait: bool = False,
              wait_timeout: Optional[float] = None, poll: float = 0.2) -> t.Job:
        """Starts a training job ("ha" or "mmr"); with ``wait`` polls until it has ended
        (DeadlineExceeded after ``wait_timeout`` seconds). Retries start one job."""
        return self._api._drive(_ops.train(learner, parameters, request_id, wait, wait_timeout,
                                           poll))

    def job(self, job_id: str) -> t.Job:
        """One job's state, progress and log; NotFound for an unknown id."""
        return self._api._drive(_ops.get_job(job_id))

    def jobs(self, limit: int = 0) -> List[t.Job]:
        """Recent jobs, newest first (limit 0: the server's default, 50)."""
        return self._api._drive(_ops.jobs(limit))

    def cancel(self, job_id: str) -> t.Job:
        """Cancels a queued or running job; the active model stays."""
        return self._api._drive(_ops.cancel_job(job_id))

    def models(self, limit: int = 0) -> List[t.Model]:
        """Every model, newest first; the served one has ``active``."""
        return self._api._drive(_ops.models(limit))

    def activate(self, version: int) -> t.Model:
        """Makes model ``version`` the one whose predictions are served."""
        return self._api._drive(_ops.activate(version))

    def rollback(self) -> t.Model:
        """Re-activates the model that was active before the current one."""
        return self._api._drive(_ops.rollback())


class Sites:
    """This site's peers (PostgreSQL logical replication): ``client.sites``."""

    def __init__(self, api: Api):
        self._api = api

    def add(self, name: str, dsn: str) -> t.Site:
        """Subscribes to peer site ``name`` at ``dsn`` (as its roar_replication role)."""
        return self._api._drive(_ops.add_site(name, dsn))

    def remove(self, name: str) -> t.SiteRemoval:
        """Unsubscribes from a peer (what was received stays)."""
        return self._api._drive(_ops.remove_site(name))

    def list(self) -> t.Sites:
        """This site's name, every peer with the state of its subscription, warnings (sites
        held but not subscribed to) and predicate conflicts."""
        return self._api._drive(_ops.list_sites())

    def resume(self, name: str) -> t.Site:
        """Restarts a subscription that stopped on a row it could not apply (or was disabled
        by hand), once the cause is fixed."""
        return self._api._drive(_ops.resume_site(name))


class Tokens:
    """Bearer tokens of this site (needs an admin token): ``client.tokens``."""

    def __init__(self, api: Api):
        self._api = api

    def create(self, name: str, role: Union[t.TokenRole, str] = t.TokenRole.READER
               ) -> t.CreatedToken:
        """Creates a token; its secret is in the result, once. Never retried."""
        return self._api._drive(_ops.create_token(name, role))

    def revoke(self, name: str) -> bool:
        """Revokes the live token ``name`` (it stops working within a second); NotFound if
        there is none."""
        return self._api._drive(_ops.revoke_token(name))

    def list(self) -> List[t.Token]:
        """Every token, live and revoked, without secrets."""
        return self._api._drive(_ops.list_tokens())
