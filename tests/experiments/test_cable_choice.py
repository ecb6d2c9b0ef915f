"""``reproduce --cable``: the cable reaches the simulation and every stage's cache key."""

from __future__ import annotations

import json

import pytest

from cablefx.config import CableSpec
from cablefx.experiments import _stages
from cablefx.experiments import pipeline as pl
from cablefx.experiments.budget import ReproduceBudget, get_budget

OTHER = CableSpec(mass=1.2, bend_stiffness=0.6, twist_stiffness=0.3)


def _hashes(budget: ReproduceBudget, root) -> dict[str, str]:
    stages = _stages.default_stages(budget)
    pipe = pl.Pipeline(stages, root, budget, stream=None)
    return {s.name: pipe.input_hash(s) for s in stages}


def test_the_cable_changes_the_simulate_config_and_every_hash(tmp_path):
    quick = get_budget("quick")
    chosen = quick.replace(cable=OTHER)
    assert _stages.sim_config(chosen).cable == OTHER
    assert _stages.sim_config(quick).cable == CableSpec()
    plain, other = _hashes(quick, tmp_path), _hashes(chosen, tmp_path)
    assert plain["simulate"] != other["simulate"]
    # the default cable, given explicitly, is the same data set as no --cable at all
    assert _hashes(quick.replace(cable=CableSpec()), tmp_path)["simulate"] == plain["simulate"]


def test_a_cached_simulation_of_another_cable_is_not_reused(tmp_path):
    quick = get_budget("quick")
    folder = tmp_path / "simulate"
    folder.mkdir()
    record = {"status": "done", "hash": _hashes(quick, tmp_path)["simulate"], "outputs": {}}
    (folder / "stage.json").write_text(json.dumps(record))
    for budget, reused in ((quick, True), (quick.replace(cable=OTHER), False)):
        stages = _stages.default_stages(budget)
        pipe = pl.Pipeline(stages, tmp_path, budget, stream=None)
        assert pipe.reusable(stages[0]) is reused


def test_budget_json_round_trips_the_cable(tmp_path):
    b = get_budget("quick").replace(cable=OTHER)
    back = ReproduceBudget.from_dict(json.loads(json.dumps(b.to_dict())))
    assert back.cable == OTHER and back == b
    assert any(name == "cable" and "1.2 kg" in value for name, value in b.rows())
    with pytest.raises(Exception, match="budget cable must be a CableSpec"):
        get_budget("quick").replace(cable="thick")


def test_reproduce_hands_the_cable_to_the_budget(tmp_path, monkeypatch):
    seen = {}

    def fake_stages(budget, finish=()):
        seen["budget"] = budget
        return []

    monkeypatch.setattr(_stages, "default_stages", fake_stages)
    pl.reproduce(tmp_path / "results", preset="quick", cable=OTHER, stream=None)
    assert seen["budget"].cable == OTHER
    saved = json.loads((tmp_path / "results" / "budget.json").read_text())
    assert CableSpec.from_dict(saved["cable"]) == OTHER
