"""The read calls of roar.Client and roar.aio.Client against a real server: affordances,
objects, substitutes, scores, predicates, entities, features, health; results as
dataclasses; errors as exceptions with the server's code and message."""
from __future__ import annotations

import asyncio
import json

import grpc
import pytest

import roar
from conftest import wait_for


def test_health_is_serving(client):
    assert client.health() == "SERVING"
    assert client.health("roar.v1.AffordanceService") == "SERVING"
    with pytest.raises(roar.NotFound) as e:
        client.health("no.such.Service")
    assert e.value.code == grpc.StatusCode.NOT_FOUND


def test_affordances_of_a_known_object_are_known_facts_with_evidence(client):
    banana = client.affordances("banana")
    assert isinstance(banana, roar.Affordances)
    assert banana.object == "banana"
    assert banana.revision > 0
    predicates = {a.predicate for a in banana.affordances}
    assert {"cutObj", "dropObj", "PPObj"} <= predicates
    cut = next(a for a in banana.affordances if a.predicate == "cutObj")
    assert (cut.action, cut.role, cut.score) == ("cut", "null", 1.0)
    assert cut.provenance is roar.Provenance.KNOWN
    assert 0 < cut.confidence <= 1
    assert cut.evidence is not None and cut.evidence.sources == {"import": 1}
    assert cut.evidence.last_observed is not None
    # to_dict() gives plain values that json can write.
    d = json.loads(json.dumps(banana.to_dict()))
    assert d["affordances"][0]["provenance"] == "known"
    assert d["object"] == "banana"
    # known_only and min_score filter.
    assert client.affordances("banana", known_only=True).affordances
    assert all(a.score >= 0.5 for a in client.affordances("banana", min_score=0.5).affordances)
    with pytest.raises(roar.InvalidArgument) as e:
        client.affordances("banana", min_score=1.01)
    assert "min_score" in e.value.message


def test_an_unknown_object_is_not_found_with_the_servers_message(client):
    with pytest.raises(roar.NotFound) as e:
        client.affordances("unicorn")
    assert e.value.code == grpc.StatusCode.NOT_FOUND
    assert "unicorn" in e.value.message
    assert e.value.method == "GetAffordances"
    assert isinstance(e.value, roar.RoarError) and isinstance(e.value, LookupError)


def test_objects_holding_every_predicate(client):
    found = client.objects(with_=["cutWith", "stirWith"])
    assert [m.object for m in found.matches] == ["knife"]
    assert [e.predicate for e in found.matches[0].evidence] == ["cutWith", "stirWith"]
    assert 0 < found.matches[0].rank <= 1
    among = client.objects(with_="cutWith", among=["cleaver", "spoon", "teapot"])
    assert [m.object for m in among.matches] == ["cleaver"]
    assert among.unknown_objects == ["teapot"]
    with pytest.raises(roar.InvalidArgument):
        client.objects(with_=[])


def test_substitutes_of_a_missing_spoon_the_papers_query(client):
    subs = client.substitutes("spoon", scene=["cucumber", "knife", "board", "bowl", "bottle",
                                              "table", "hand"])
    assert subs.required_predicates == ["stirWith"]
    assert subs.best == "knife"
    assert subs.unknown_scene_objects == ["hand"]
    rejected = {r.object: r.missing for r in subs.rejected}
    assert rejected["board"] == ["stirWith"]
    # A requirement nobody meets is explained, not an error.
    none = client.substitutes("knife", scene=["spoon"], require=["cutWith"])
    assert none.substitutes == [] and none.best is None
    assert none.unmet_predicates == ["cutWith"]
    # The scene may be given as a comma-separated string too.
    assert client.substitutes("spoon", scene="knife,bowl").best == "knife"
    with pytest.raises(roar.InvalidArgument) as e:
        client.substitutes("", scene=["knife"])
    assert e.value.message


def test_score_of_known_and_unknown_cells(client):
    s = client.score("knife", "stir", "with")
    assert (s.predicate, s.score, s.provenance) == ("stirWith", 1.0, roar.Provenance.KNOWN)
    assert s.cell == roar.Cell("knife", "stir", "with")
    unknown = client.score("bowl", "cut", "with")
    assert unknown.provenance is roar.Provenance.UNKNOWN and unknown.score == 0
    many = client.scores([roar.Cell("spoon", "stir", "with"), ("board", "cut", "on")])
    assert [c.predicate for c in many] == ["stirWith", "cutOn"]


def test_predicates_and_entities(client):
    preds = {p.name: p for p in client.predicates()}
    assert preds["dropFrom"] == roar.Predicate("dropFrom", "drop", "from")
    assert client.entities("objects", prefix="c") == ["carrot", "cleaver", "cucumber"]
    assert "pick place" in client.entities("actions")
    assert "with" in client.entities("roles")
    with pytest.raises(roar.InvalidArgument):
        client.entities("colours")


def test_define_predicate(client):
    defined = client.define_predicate("sliceWith", "slice", "with")
    assert defined.created
    assert defined.predicate == roar.Predicate("sliceWith", "slice", "with")
    assert not client.define_predicate("sliceWith", "slice", "with").created
    assert wait_for(lambda: "sliceWith" in {p.name for p in client.predicates()})


def test_features_set_and_read(client):
    after = client.set_features("durian", {"mass_kg": 1.5, "hardness": 0.2})
    assert after == {"mass_kg": 1.5, "hardness": 0.2}
    assert client.set_features("durian", {"mass_kg": 1.25}, replace=True) == {"mass_kg": 1.25}
    got = client.features(["durian", "dragonfruit"])
    assert got.objects == {"durian": {"mass_kg": 1.25}}
    assert got.unknown_objects == ["dragonfruit"]
    with pytest.raises(roar.InvalidArgument):
        client.set_features("durian", {"mass_kg": float("nan")})


def test_the_asyncio_client_answers_the_same(server):
    async def main():
        async with roar.aio.Client(server.address) as c:
            assert await c.health() == "SERVING"
            subs, banana = await asyncio.gather(
                c.substitutes("spoon", scene=["knife", "bowl"]), c.affordances("banana"))
            assert subs.best == "knife"
            assert banana.object == "banana"
            with pytest.raises(roar.NotFound):
                await c.affordances("unicorn")
            assert "dropFrom" in {p.name for p in await c.predicates()}
            assert (await c.learn.models()) == []
    asyncio.run(main())
