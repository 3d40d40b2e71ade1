"""Property test of the lossy gear's power-direction switch: the mesh loss is never negative."""

from __future__ import annotations

import pytest
import sympy

pytest.importorskip("hypothesis", reason="property tests need hypothesis (the 'test' extra)")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from bondgraph.components.gears import mesh_torque_factor  # noqa: E402


@settings(max_examples=200, deadline=None)
@given(st.floats(0.05, 1.0), st.floats(-1.0, 1.0), st.floats(-1e3, 1e3))
def test_mesh_loss_is_never_negative(eta_ab: float, eta_ba: float, power: float) -> None:
    P, a, b, r = sympy.symbols("P a b r", real=True)
    fn = sympy.lambdify((P, a, b, r), mesh_torque_factor(P, a, b, r), "math")
    for reg in (1e-6, 1.0):
        kappa = fn(power, eta_ab, eta_ba, reg)
        assert (kappa - 1.0) * power >= -1e-12 * abs(power)
