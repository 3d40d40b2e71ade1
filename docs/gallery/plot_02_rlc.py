"""
Series RLC: an oscillator with damping
======================================

Resistor, inductor and capacitor in series: two storage elements, two states. The natural
frequency is ``w0 = 1 / sqrt(L C)`` and the damping ratio ``zeta = R/2 sqrt(C/L)``; the poles of
the linearised system are ``-zeta w0 +- j w0 sqrt(1 - zeta^2)``.
"""

import matplotlib.pyplot as plt
import numpy as np

from bondgraph import simulate
from bondgraph.library import series_rlc
from bondgraph.units import axis_label

R, L, C = 10.0, 1e-3, 1e-6   # [Ohm], [H], [F]
system = series_rlc(R, L, C).compile()
print(system)

w0, zeta = 1 / np.sqrt(L * C), R / 2 * np.sqrt(C / L)
expected = -zeta * w0 + 1j * w0 * np.sqrt(1 - zeta**2)
poles = system.linearize().poles()
print(f"poles: {np.round(poles, 1)}; analytic: {expected:.1f} and its conjugate")

# %%
# The step response rings at ``w0 sqrt(1 - zeta^2)`` and settles at the source voltage.
result = simulate(system, (0, 2e-3), inputs={"V": 1.0}, t_eval=np.linspace(0, 2e-3, 400))
state = system.state_names[0] if system.state_names[0].startswith("C") else system.state_names[1]
fig, ax = plt.subplots(figsize=(6, 3.2))
ax.plot(1e3 * result.t, result[state])
ax.set(xlabel="time [ms]", ylabel=axis_label(system, state, "capacitor voltage"),
       title=f"zeta = {zeta:.2f}")
ax.grid(alpha=0.3)
fig.tight_layout()
