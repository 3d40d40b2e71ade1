"""Linearisation: numeric state space, transfer functions, zeros and the python-control export,
checked against the analytic series RLC."""

from __future__ import annotations

import numpy as np
import pytest
import sympy

from bondgraph.components import VoltageSensor
from bondgraph.library import series_rlc

R, L, C = 10.0, 1e-3, 1e-6


def rlc(sensor_on: str = "C"):
    m = series_rlc(R, L, C)
    parts = {c.name: c for c in m.components}
    vs = m.add(VoltageSensor("vs"))
    if sensor_on == "C":
        m.connect(vs.p, parts["C"].p)
        m.connect(vs.n, parts["C"].n)
    else:  # across the resistor and inductor: V - v_C
        m.connect(vs.p, parts["R"].p)
        m.connect(vs.n, parts["C"].p)
    return m.compile()


def test_transfer_function_matches_1_over_lcs2_rcs_1() -> None:
    lin = rlc().linearize()
    num, den = lin.transfer_function()
    # G(s) = 1 / (L C s^2 + R C s + 1): normalise by the leading coefficient
    np.testing.assert_allclose(den / den[0], [1.0, R / L, 1 / (L * C)], rtol=1e-12)
    np.testing.assert_allclose(num[-1] / den[0], 1 / (L * C), rtol=1e-12)
    w = np.array([1e3, 3.16e4, 1e6])
    H = lin.frequency_response(w)
    np.testing.assert_allclose(H, 1 / (L * C * (1j * w) ** 2 + R * C * 1j * w + 1), rtol=1e-10)


def test_zeros_of_the_series_branch_voltage() -> None:
    # V - v_C over V is (L C s^2 + R C s) / (L C s^2 + R C s + 1): zeros at 0 and -R/L
    lin = rlc("series").linearize()
    z = np.sort(lin.zeros().real)
    np.testing.assert_allclose(z, [-R / L, 0.0], atol=1e-6 * R / L)


def test_symbolic_transfer_function() -> None:
    sys_ = rlc()
    g = sys_.linearize_symbolic().transfer_function()
    s = sympy.Symbol("s")
    Rs, Ls, Cs = (sys_.parameter(n).symbol for n in ("R.R", "L.L", "C.C"))
    assert sympy.simplify(g - 1 / (Ls * Cs * s**2 + Rs * Cs * s + 1)) == 0


def test_python_control_export() -> None:
    control = pytest.importorskip("control")
    lin = rlc().linearize()
    ss = lin.to_control()
    assert isinstance(ss, control.StateSpace)
    np.testing.assert_allclose(np.sort_complex(control.poles(ss)), np.sort_complex(lin.poles()),
                               rtol=1e-12)
    roots = np.roots([L * C, R * C, 1.0])
    np.testing.assert_allclose(np.sort_complex(lin.poles()), np.sort_complex(roots), rtol=1e-9)
    assert list(ss.input_labels) == ["V"] and list(ss.output_labels) == ["vs_v"]
