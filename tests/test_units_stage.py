"""The stage's parameter files and logs accept convertible units (issue 12).

References: the SI prefixes (1 mOhm = 1e-3 Ohm, 1 g*cm^2 = 1e-7 kg*m^2, 1 ms = 1e-3 s)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stages import CALIBRATED, StageParams
from stages.errors import StageParameterError
from stages.logs import LogFormatError, read_log


def test_parameter_file_values_in_convertible_units() -> None:
    data = CALIBRATED.to_dict()
    ps = data["parameters"]
    ps["R"] = {"value": CALIBRATED.R * 1e3, "unit": "mOhm"}
    ps["J"] = {"value": f"{CALIBRATED.J * 1e7!r} g*cm^2"}
    ps["L"] = {"value": f"{CALIBRATED.L * 1e3!r} mH"}
    ps["v_reg"] = {"value": CALIBRATED.v_reg * 1e3, "unit": "mm/s"}
    q = StageParams.from_dict(data)
    for n in ("R", "J", "L", "v_reg"):
        assert getattr(q, n) == pytest.approx(getattr(CALIBRATED, n), rel=1e-12), n
        assert q.info[n].unit == CALIBRATED.info[n].unit  # stored in the stage's SI unit


@pytest.mark.parametrize("entry, match", [
    ({"value": "470 mF"}, r"parameter 'R': got 470 \[millifarad\].*\[Ohm\]"),
    ({"value": 1.0, "unit": "kg"}, r"parameter 'R' \(its 'unit' entry\): \[kg\] cannot be "
                                   r"converted to \[Ohm\]"),
    ({"value": "os.system('x')"}, r"parameter 'R'.*not a unit expression"),
    ({"value": True}, r"parameter 'R': value must be a number"),
])
def test_parameter_file_bad_units_name_parameter_and_units(entry, match) -> None:  # type: ignore[no-untyped-def]
    data = CALIBRATED.to_dict()
    data["parameters"]["R"] = entry
    with pytest.raises(StageParameterError, match=match):
        StageParams.from_dict(data)


def test_log_columns_in_convertible_units(tmp_path: Path) -> None:
    si = tmp_path / "si.csv"
    si.write_text("time [s],voltage [V],counts [-],current [A]\n"
                  "0.0,24.0,0,0.0\n0.001,24.0,3,1.5\n0.002,23.5,9,1.25\n")
    scaled = tmp_path / "scaled.csv"
    scaled.write_text("time [ms],voltage [mV],counts [1],current [mA]\n"
                      "0,24000,0,0\n1,24000,3,1500\n2,23500,9,1250\n")
    a, b = read_log(si), read_log(scaled)
    for col in ("t", "voltage", "counts", "current"):
        assert np.allclose(getattr(a, col), getattr(b, col), rtol=1e-12, atol=0), col


def test_log_column_of_wrong_dimension(tmp_path: Path) -> None:
    p = tmp_path / "bad.csv"
    p.write_text("time [s],voltage [V],counts [-],current [mV]\n0,1,0,0\n0.001,1,1,0\n")
    with pytest.raises(LogFormatError, match=r"column 4 'current' in \[mV\]: \[mV\] cannot be "
                       r"converted to \[A\].*fix the header"):
        read_log(p)
