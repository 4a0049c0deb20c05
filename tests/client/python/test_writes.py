"""Writes through roar.Client against a real server: observations with idempotent request
ids, CSV import (shared with the roar CLI), bad files that store nothing, and watching
the changes live."""
from __future__ import annotations

import asyncio
import os
import subprocess
import threading

import pytest

import roar
from conftest import SALAD, binary, wait_for, time_scale


def _has_substitute(client, missing, scene, obj, require):
    subs = client.substitutes(missing, scene=scene, require=require)
    return obj in [m.object for m in subs.substitutes]


def _count(client, obj):
    try:
        return len(client.affordances(obj).affordances)
    except roar.NotFound:
        return 0


def test_an_observation_makes_a_new_substitution_possible(client):
    assert not _has_substitute(client, "knife", ["trowel"], "trowel", ["cutWith"])
    result = client.observe(roar.Observation("trowel", "cut", "with", 0.9),
                            source=roar.Source.EXECUTION)
    assert isinstance(result, roar.ObserveResult)
    assert len(result.keys) == 1 and result.keys[0].id > 0 and result.keys[0].site
    assert not result.replayed
    assert result.committed_at is not None
    assert wait_for(lambda: _has_substitute(client, "knife", ["trowel"], "trowel", ["cutWith"]))
    cell = client.score("trowel", "cut", "with")
    assert cell.provenance is roar.Provenance.KNOWN
    assert cell.evidence.sources == {"execution": 1}


def test_a_batch_is_stored_in_order_in_any_of_the_accepted_shapes(client):
    result = client.observe([
        roar.Observation("eggbeater", "stir", "with", 1.0, weight=2.0, author="robot-7"),
        {"object": "eggbeater", "action": "beat", "role": "with", "score": 0.8},
        ("eggbeater", "drop", "null", 1.0),
    ], source="manual")
    assert len(result.keys) == 3
    assert [k.id for k in result.keys] == sorted(k.id for k in result.keys)
    assert wait_for(lambda: _count(client, "eggbeater") == 3)
    stir = client.score("eggbeater", "stir", "with")
    assert stir.evidence.total_weight == 2.0


def test_a_retried_request_id_is_stored_once(client):
    request_id = roar.new_request_id()
    assert len(request_id) == 32
    obs = roar.Observation("grater", "grate", "with", 1.0)
    first = client.observe(obs, request_id=request_id)
    again = client.observe(obs, request_id=request_id)
    assert not first.replayed and again.replayed
    assert again.keys == first.keys
    assert again.request_id == request_id
    assert wait_for(lambda: client.score("grater", "grate", "with").evidence is not None)
    assert client.score("grater", "grate", "with").evidence.observation_count == 1
    # Without a request id every call is new.
    assert client.observe(obs).request_id != client.observe(obs).request_id


def test_bad_observations_are_invalid_arguments_and_store_nothing(client):
    with pytest.raises(roar.InvalidArgument) as e:
        client.observe(roar.Observation("wok", "fry", "in", 1.5))
    assert "score" in e.value.message
    with pytest.raises(roar.InvalidArgument):
        client.observe(roar.Observation("wok", "fry", "in", 1.0), source="rumour")
    with pytest.raises(roar.InvalidArgument):
        client.observe([])
    with pytest.raises(roar.InvalidArgument):
        client.observe(42)
    with pytest.raises(roar.NotFound):  # known only: the lexicon would infer a wok
        client.affordances("wok", known_only=True)


def test_import_csv_is_idempotent_and_shares_request_ids_with_the_cli(client, tmp_path):
    path = tmp_path / "pantry.csv"
    path.write_text("object,action,role,score,weight\n"
                    "amphora,pour,from,1,1\n"
                    "amphora,\"put in\",to,0.8,\n"
                    "cloche,cover,with,1,0.5\n")
    first = client.import_csv(str(path))
    assert (first.observations, first.stored, first.already_stored) == (3, 3, 0)
    again = client.import_csv(str(path))
    assert (again.stored, again.already_stored) == (0, 3)
    # The roar CLI computes the same request ids: its import stores nothing new either.
    cli = subprocess.run([binary("ROAR_CLI_BINARY"), "--server", client.address, "import",
                          str(path)], capture_output=True, text=True, timeout=60)
    assert cli.returncode == 0, cli.stderr
    assert "0 new, 3 already stored" in cli.stdout
    assert wait_for(lambda: _count(client, "amphora") == 2)
    # Batches: each its own request, all idempotent.
    small = client.import_csv(str(SALAD / "kitchen.csv"), batch=50)
    assert small.observations > 100 and small.stored + small.already_stored == small.observations


@pytest.mark.parametrize("text, expected", [
    ("object,action,preposition,predicate,score\nknife,cut,with,cutWith,1\n"
     "samovar,stir,with,stirWith,high\n", "bad.csv:3: score 'high' is not a number in [0, 1]"),
    ("object,verb,score\nsamovar,cut,1\n", "bad.csv:1: unknown column 'verb'"),
    ("object,action,score\nsamovar,cut,1\n", "bad.csv:1: missing column 'preposition'"),
    ("object,action,role,score\nsamovar,boil,in\n", "bad.csv:2: 3 fields, the header has 4"),
    ("object,action,role,score\nsamovar,boil,in,1\n\"samovar,boil\n", "bad.csv:"),
    ("object,action,role,score,weight\nsamovar,boil,in,1,-2\n", "bad.csv:2: weight '-2'"),
    ("", "bad.csv: empty file"),
])
def test_a_malformed_csv_names_file_and_line_and_stores_nothing(client, tmp_path, text, expected):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(roar.InvalidArgument) as e:
        client.import_csv(str(path))
    assert expected in e.value.message
    with pytest.raises(roar.NotFound):  # known only: the lexicon would infer a samovar
        client.affordances("samovar", known_only=True)


def test_a_missing_csv_is_not_found(client, tmp_path):
    with pytest.raises(roar.NotFound) as e:
        client.import_csv(str(tmp_path / "absent.csv"))
    assert "absent.csv" in e.value.message


def test_watch_follows_changes_live_and_resumes_from_a_revision(client):
    seen = []
    ready = threading.Event()
    with client.watch() as changes:
        def follow():
            for change in changes:
                seen.append(change)
                ready.set()
                if change.kind is roar.ChangeKind.FACTS and change.object == "sieve":
                    return
        reader = threading.Thread(target=follow)
        reader.start()
        assert ready.wait(30 * time_scale()), "the HELLO message"
        assert seen[0].kind is roar.ChangeKind.HELLO and seen[0].revision > 0
        client.observe(roar.Observation("sieve", "strain", "with", 1.0, predicate="strainWith"))
        reader.join(30 * time_scale())
        assert not reader.is_alive()
    facts = seen[-1]
    assert facts.object == "sieve"
    assert [a.predicate for a in facts.affordances] == ["strainWith"]
    # Resuming after the HELLO's revision replays the change.
    with client.watch(from_revision=seen[0].revision,
                      server_instance=seen[0].server_instance) as again:
        kinds = []
        for change in again:
            kinds.append((change.kind, change.object))
            if change.object == "sieve":
                break
    assert (roar.ChangeKind.FACTS, "sieve") in kinds
    # A revision of another server instance is out of range.
    with pytest.raises(roar.OutOfRange):
        with client.watch(from_revision=1, server_instance="not-this-one") as stale:
            for _ in stale:
                pass


def test_the_asyncio_client_observes_and_watches(server):
    async def main():
        async with roar.aio.Client(server.address) as c:
            async with c.watch() as changes:
                hello = await changes.__anext__()
                assert hello.kind is roar.ChangeKind.HELLO
                stored = await c.observe(("colander", "strain", "with", 1.0))
                assert len(stored.keys) == 1
                async for change in changes:
                    if change.object == "colander":
                        break
            assert (await c.score("colander", "strain", "with")).provenance is \
                roar.Provenance.KNOWN
    asyncio.run(asyncio.wait_for(main(), 60))
