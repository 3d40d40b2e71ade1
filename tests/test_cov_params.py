"""The stage's parameter set: each range check with its message (a number, finite, positive,
non-negative, an efficiency, breakaway above Coulomb), files that cannot be read (missing, not
JSON, not an object, incomplete), values given in other units, the derived screw quantities by
hand, and a round trip through JSON."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from stages.errors import StageParameterError
from stages.params import CALIBRATED, ParamInfo, StageParams, load_params


@pytest.mark.parametrize("name, value, message", [
    ("R", "abc", r"stage parameter 'R': value 'abc' is not a number \[Ohm\]"),
    ("R", math.inf, r"stage parameter 'R': value inf is not finite"),
    ("R", 0.0, r"stage parameter 'R' must be > 0 \[Ohm\], got 0.0"),
    ("b_pos", -1.0, r"stage parameter 'b_pos' must be >= 0 \[N\*s/m\], got -1.0"),
    ("xi", 1.2, r"stage parameter 'xi' is an efficiency and must be in \(0, 1\], got 1.2"),
    ("xi", 0.0, r"stage parameter 'xi' is an efficiency and must be in \(0, 1\], got 0.0"),
    ("xi_back", 1.5, r"stage parameter 'xi_back' is an efficiency and must be <= 1, got 1.5"),
    ("Fs_neg", 0.0, r"stage parameters Fs_neg = 0.0 N is below Fc_neg = .* N; the breakaway "
                    r"force must be >= the Coulomb force"),
])
def test_range_checks_name_the_parameter_and_unit(name: str, value: object,
                                                  message: str) -> None:
    with pytest.raises(StageParameterError, match=message):
        CALIBRATED.with_values({name: value})                 # type: ignore[dict-item]


def test_unknown_names_get_a_suggestion() -> None:
    with pytest.raises(StageParameterError, match=r"unknown stage parameter\(s\) 'Rr' \(did you "
                                                  r"mean 'R'\?\); 'zzz'; known: L, R, "):
        CALIBRATED.with_values({"Rr": 1.0, "zzz": 2.0})
    with pytest.raises(StageParameterError, match=r"stage parameter info for unknown name 'Q'"):
        StageParams(**{**{n: getattr(CALIBRATED, n) for n in CALIBRATED.info},
                       "info": {"Q": ParamInfo("1", "")}})


def test_derived_screw_quantities_by_hand() -> None:
    p = CALIBRATED
    assert p.screw_ratio == pytest.approx(p.r_s * math.tan(p.lam), rel=1e-15)
    assert p.lead == pytest.approx(2 * math.pi * p.screw_ratio, rel=1e-15)
    assert p.self_locking is (p.xi_back <= 0)
    assert p.with_values({"xi_back": -0.2}).self_locking is True
    assert p.with_values({"xi_back": 0.3}).self_locking is False


def test_provenance_and_json_round_trip(tmp_path: Path) -> None:
    q = CALIBRATED.with_values({"R": 0.5}, name="bench", fitted_to="test log 3")
    assert q.name == "bench" and q.info["R"].fitted_to == "test log 3"
    assert q.info["L"] == CALIBRATED.info["L"]
    f = tmp_path / "p.json"
    q.to_json(f)
    back = StageParams.from_json(f)
    assert back.R == 0.5 and back.info["R"].fitted_to == "test log 3"
    assert load_params(f) == back and load_params() == CALIBRATED


def test_values_in_other_units_are_converted(tmp_path: Path) -> None:
    d = CALIBRATED.to_dict()
    d["parameters"]["R"] = {"value": 470, "unit": "mOhm"}
    d["parameters"]["L"] = {"value": "0.556 mH"}
    p = StageParams.from_dict(d)
    assert p.R == pytest.approx(0.47, rel=1e-15) and p.L == pytest.approx(0.556e-3, rel=1e-15)


@pytest.mark.parametrize("text, message", [
    (None, r"cannot read stage parameters from .*missing.json: \[Errno 2\] No such file"),
    ("{not json", r"cannot read stage parameters from .*p.json: Expecting property name"),
    ("[1, 2]", r"p.json: expected an object with a 'parameters' mapping"),
    ('{"parameters": {"R": {"value": 1.0}}}', r"p.json: missing parameter\(s\) \['L', 'Kb', "),
    ('{"parameters": {"R": 1.0}}', r"p.json: missing parameter\(s\)"),
])
def test_files_that_cannot_be_read(tmp_path: Path, text: str | None, message: str) -> None:
    f = tmp_path / ("missing.json" if text is None else "p.json")
    if text is not None:
        f.write_text(text)
    with pytest.raises(StageParameterError, match=message):
        StageParams.from_json(f)


def test_an_entry_without_a_value(tmp_path: Path) -> None:
    d = CALIBRATED.to_dict()
    d["parameters"]["R"] = {"unit": "Ohm"}
    f = tmp_path / "p.json"
    f.write_text(json.dumps(d))
    with pytest.raises(StageParameterError, match=r"p.json: parameter 'R' needs a 'value'"):
        StageParams.from_json(f)
    d["parameters"]["R"] = 0.4
    f.write_text(json.dumps(d))
    with pytest.raises(StageParameterError, match=r"p.json: parameter 'R' needs a 'value'"):
        StageParams.from_json(f)
