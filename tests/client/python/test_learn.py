"""Training and models, and site administration, through roar.Client against a real server."""
from __future__ import annotations

import pytest

import roar
from conftest import SALAD, wait_for


@pytest.fixture(scope="module")
def learning(servers):
    return servers.new("--learners", "ha", "--retrain-after-observations", "0",
                       "--retrain-after", "0")


def test_training_promotes_models_that_can_be_activated_and_rolled_back(learning):
    with roar.Client(learning.address) as c:
        assert c.import_csv(str(SALAD / "roar-table2.csv")).stored == 16
        assert c.learn.models() == []
        # Table II alone is too little evidence to judge a model.
        skipped = c.learn.train("ha", wait=True, wait_timeout=120)
        assert skipped.state is roar.JobState.SKIPPED and skipped.done
        assert "not enough evidence" in skipped.error
        assert skipped.trigger == "request"
        c.import_csv(str(SALAD / "knowledge.csv"))
        c.import_csv(str(SALAD / "kitchen.csv"))
        job = c.learn.train("ha", wait=True, wait_timeout=300)
        assert job.state is roar.JobState.SUCCEEDED, job.error
        assert job.model_version == 1 and job.progress == 1.0
        assert job.log and job.finished_at >= job.created_at
        # The same request id starts one job.
        second = c.learn.train("ha", {"dims": 16}, request_id="py-train-2")
        assert c.learn.train("ha", {"dims": 16}, request_id="py-train-2").id == second.id
        assert second.parameters == {"dims": "16"}
        assert wait_for(lambda: c.learn.job(second.id).done, timeout=300)
        assert c.learn.job(second.id).state is roar.JobState.SUCCEEDED
        assert [j.id for j in c.learn.jobs()][:1] == [second.id]
        models = c.learn.models()
        assert [m.version for m in models] == [2, 1]
        assert models[0].active and models[0].status == "promoted"
        assert "held_out_auc" in models[0].metrics and models[0].reliability
        assert models[0].training_size > 0 and models[0].prediction_count > 0

        assert c.learn.activate(1).version == 1
        assert [m.version for m in c.learn.models() if m.active] == [1]
        rolled = c.learn.rollback()
        assert rolled.version == 2 and rolled.active
        assert "retired" in {m.status for m in c.learn.models()}
        # The active model's predictions are served (once the read model has followed).
        def served_versions():
            return {a.model_version for o in ("apple", "pear", "kiwi", "banana")
                    for a in c.affordances(o).affordances
                    if a.provenance is roar.Provenance.INFERRED}
        assert wait_for(lambda: served_versions() == {2}), served_versions()

        with pytest.raises(roar.NotFound):
            c.learn.activate(99)
        with pytest.raises(roar.NotFound):
            c.learn.job("77")
        with pytest.raises(roar.InvalidArgument):
            c.learn.train("nope")
        with pytest.raises(roar.RoarError) as e:
            c.learn.cancel(second.id)
        assert e.value.code.name in ("FAILED_PRECONDITION", "NOT_FOUND")


def test_sites_of_a_server_without_peers(learning):
    with roar.Client(learning.address) as c:
        sites = c.sites.list()
        assert sites.site and sites.sites == []
        assert sites.warnings == [] and sites.conflicts == []
        with pytest.raises(roar.NotFound):
            c.sites.remove("nowhere")
        with pytest.raises(roar.NotFound):
            c.sites.resume("nowhere")
        with pytest.raises(roar.RoarError) as e:
            c.sites.add("peer", "not a connection string")
        assert e.value.code.name in ("INVALID_ARGUMENT", "UNAVAILABLE", "FAILED_PRECONDITION")
        assert e.value.message
