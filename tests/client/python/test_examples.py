"""The examples of client/python/examples run against a real server, so that they cannot rot:
the paper's substitution query, recording execution outcomes, following changes live, and
training and promoting a model."""
from __future__ import annotations

import os
import select
import subprocess
import sys

import roar
from conftest import SALAD, SOURCE_DIR, time_scale, wait_for

EXAMPLES = SOURCE_DIR / "client" / "python" / "examples"


def run(server, name, *args, timeout=120):
    env = dict(os.environ, ROAR_SERVER=server.address)
    return subprocess.run([sys.executable, str(EXAMPLES / name), *args], env=env,
                          capture_output=True, text=True, timeout=timeout * time_scale())


def test_substitution_finds_the_knife_for_the_missing_spoon(server):
    r = run(server, "substitution.py")
    assert r.returncode == 0, r.stderr
    assert "spoon is missing; it must hold stirWith" in r.stdout
    assert "substitute knife" in r.stdout
    assert "rejected   board" in r.stdout
    assert "unknown to ROAR: hand" in r.stdout
    assert "plan: use the knife instead of the spoon" in r.stdout
    none = run(server, "substitution.py", "--missing", "knife", "--scene", "spoon,bowl")
    assert none.returncode == 3
    assert "no substitute" in none.stdout


def test_record_outcomes_stores_each_execution_once(server):
    r = run(server, "record_outcomes.py", "--object", "spoon", "--action", "scoop",
            "--role", "with", "--times", "2")
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("(retry replayed: True)") == 2
    assert "before: scoop 0.00, confidence 0.00 (unknown)" in r.stdout
    with roar.Client(server.address) as c:
        assert wait_for(lambda: c.score("spoon", "scoop", "with").evidence is not None)
        # Two executions, each sent twice: two observations.
        assert c.score("spoon", "scoop", "with").evidence.sources == {"execution": 2}


def test_follow_changes_prints_new_evidence_as_it_arrives(server):
    env = dict(os.environ, ROAR_SERVER=server.address)
    follower = subprocess.Popen([sys.executable, str(EXAMPLES / "follow_changes.py"), "--count",
                                 "1"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
    try:
        # Bounded: an example that never prints fails here, not at CTest's timeout.
        readable, _, _ = select.select([follower.stdout], [], [], 60 * time_scale())
        assert readable, "follow_changes.py printed nothing"
        hello = follower.stdout.readline()
        assert "watching from revision" in hello, follower.stderr.read()
        with roar.Client(server.address) as c:
            c.observe(roar.Observation("mortar", "grind", "in", 1.0))
        out, err = follower.communicate(timeout=60 * time_scale())
    finally:
        follower.kill()
    assert follower.returncode == 0, err
    assert "facts mortar: grind/in" in out


def test_train_and_promote_makes_a_model_active(server):
    with roar.Client(server.address) as c:
        c.import_csv(str(SALAD / "kitchen.csv"))
    r = run(server, "train_and_promote.py", "--learner", "ha", timeout=600)
    assert r.returncode == 0, r.stderr
    assert "succeeded: model 1" in r.stdout, r.stdout
    assert "model 1 ha promoted (active)" in r.stdout, r.stdout
    assert "is active" in r.stdout.splitlines()[-1], r.stdout


def test_examples_say_what_is_wrong_with_a_dead_server():
    env = dict(os.environ, ROAR_SERVER="127.0.0.1:1")
    r = subprocess.run([sys.executable, str(EXAMPLES / "substitution.py")], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1
    assert "UNAVAILABLE: FindSubstitutes: server 127.0.0.1:1" in r.stderr
