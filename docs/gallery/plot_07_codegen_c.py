"""
Code generation: standalone C and an FMU
========================================

The compiled equations become dependency-free C99 (``export_c``: a header, the model with an
RK4 stepper, and an example ``main`` printing CSV) and an FMI 2.0 FMU (``export_fmu``) that any
FMI tool imports. Here the C example is compiled with the system C compiler and run, and its
output is compared with the Python simulation of the same model.
"""

import csv
import io
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from bondgraph import simulate
from bondgraph.codegen import export_c
from bondgraph.codegen.fmu import export_fmu
from bondgraph.library import rc_circuit

system = rc_circuit(R=1e3, C=1e-6).compile()
work = Path(tempfile.mkdtemp(prefix="bondgraph_gallery_"))
files = export_c(system, work / "c", inputs={"V": 1.0}, t_end=5e-3, dt=1e-4, substeps=4)
header = files.header.read_text().splitlines()
print("\n".join(line for line in header if "N_STATES" in line or "_rhs(" in line))

# %%
# Compile and run the example ``main`` (it prints ``t, states, outputs`` as CSV).
cc = shutil.which("gcc") or shutil.which("cc")
if cc is not None:
    exe = work / "c" / "rc_example"
    subprocess.run([cc, "-O2", "-o", str(exe), str(files.source), str(files.main), "-lm"],
                   check=True)
    rows = list(csv.reader(io.StringIO(subprocess.run([str(exe)], capture_output=True,
                                                      text=True, check=True).stdout)))
    data = np.array(rows[1:], dtype=float)
    py = simulate(system, (0, 5e-3), inputs={"V": 1.0}, t_eval=data[:, 0], rtol=1e-10,
                  atol=1e-12)
    print(f"C (RK4) against Python (solve_ivp): largest difference "
          f"{np.max(np.abs(data[:, 1] - py['C.v'])):.1e} V")
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.plot(1e3 * data[:, 0], data[:, 1], label="generated C")
    ax.plot(1e3 * py.t, py["C.v"], "--", label="Python")
    ax.set(xlabel="time [ms]", ylabel="C.v [V]")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()

# %%
# The FMU is a zip file with the model description and the C sources (and a binary when a C
# compiler is present).
fmu = export_fmu(system, work / "rc.fmu", binary=cc is not None)
with zipfile.ZipFile(fmu.path) as z:
    print("\n".join(sorted(z.namelist())))
shutil.rmtree(work)
