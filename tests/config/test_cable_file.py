"""Cable files: ``CableSpec.save`` / ``load`` round trip and name every bad field's range."""

from __future__ import annotations

import json

import pytest

from cablefx.config import CableSpec, ConfigError


def test_round_trip_including_an_inextensible_cable(tmp_path):
    for spec in (CableSpec(), CableSpec(mass=1.2, axial_stiffness=2e5, n_segments=20)):
        assert CableSpec.load(spec.save(tmp_path / "c.json")) == spec


@pytest.mark.parametrize(
    "field, value, needles",
    [
        ("bend_stiffness", 0.0, ["bend_stiffness EI (N·m²) must be in (0, 10000] N·m²"]),
        ("twist_stiffness", 1e5, ["twist_stiffness GJ", "(0, 10000]"]),
        ("axial_stiffness", -1.0, ["axial_stiffness EA (N) must be in (0, 1e+09] N"]),
        ("damping", 20.0, ["damping (s) must be in [0, 10] s"]),
        ("mass", "heavy", ["mass (kg) must be a number in (0, 1000] kg", "'heavy'"]),
        ("n_segments", 50.5, ["n_segments must be an integer in [2, 2000]"]),
        ("length", None, ["length (m) must be a number in (0, 100] m"]),
    ],
)
def test_a_bad_field_is_named_with_its_range(tmp_path, field, value, needles):
    path = tmp_path / "c.json"
    path.write_text(json.dumps({**CableSpec().to_dict(), field: value}))
    with pytest.raises(ConfigError) as info:
        CableSpec.load(path)
    for n in (str(path), *needles):
        assert n in str(info.value)


def test_missing_fields_are_named_never_defaulted(tmp_path):
    path = tmp_path / "c.json"
    d = CableSpec().to_dict()
    del d["twist_stiffness"], d["damping"]
    path.write_text(json.dumps(d))
    with pytest.raises(ConfigError, match=r"lacks the fields \['twist_stiffness', 'damping'\]"):
        CableSpec.load(path)
