"""FMI 2.0 FMU export: the archive and its model description (always), validation and
simulation with fmpy against the native simulation (when fmpy is installed)."""

from __future__ import annotations

import math
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from bondgraph import Method, Stepper, simulate
from bondgraph.codegen.fmu import BUILD_FLAGS, ExportError, export_fmu, fmi2_header_dir
from test_sweep import rc_system, stage_system

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc to build the binary")


def _fmpy():
    return pytest.importorskip("fmpy", reason="fmpy is not installed (pip install -e '.[fmu]'); "
                               "the export itself is tested without it")


@pytest.fixture(scope="module")
def stage():
    return stage_system()


@pytest.fixture(scope="module")
def stage_fmu(stage, tmp_path_factory):
    return export_fmu(stage, tmp_path_factory.mktemp("fmu") / "stage.fmu",
                      tunable=["bearing.d"], experiment=(0.0, 0.05, 1e-4))


@pytest.fixture(scope="module")
def rc_fmu(tmp_path_factory):
    return export_fmu(rc_system(), tmp_path_factory.mktemp("fmu") / "rc.fmu", cs_max_step=1e-5)


def _scaled_error(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


# ---------------------------------------------------------------------------- the archive
@needs_gcc
def test_archive_layout_and_description(stage, stage_fmu):
    with zipfile.ZipFile(stage_fmu.path) as zf:
        names = set(zf.namelist())
        md = ET.fromstring(zf.read("modelDescription.xml"))
    assert {"modelDescription.xml", "sources/stage.c", "binaries/linux64/stage.so"} <= names
    assert md.get("fmiVersion") == "2.0" and md.get("guid") == stage_fmu.guid
    assert md.find("ModelExchange").get("modelIdentifier") == "stage"
    assert md.find("CoSimulation").get("modelIdentifier") == "stage"
    sv = {v.get("name"): v for v in md.iter("ScalarVariable")}
    # parameters: start values, units, fixed or tunable
    R = sv["motor.R.R"]
    assert (R.get("causality"), R.get("variability"), R.get("initial")) == (
        "parameter", "fixed", "exact")
    assert float(R.find("Real").get("start")) == 0.399 and R.find("Real").get("unit") == "Ohm"
    assert sv["bearing.d"].get("variability") == "tunable"
    # states (the encoder's position is a state and an output), derivatives, inputs, outputs
    assert sv["motor.L.i"].get("causality") == "local"
    assert sv["encoder.s"].get("causality") == "output"
    assert sv["der(motor.L.i)"].find("Real").get("derivative") == str(
        list(sv).index("motor.L.i") + 1)
    assert sv["der(motor.L.i)"].find("Real").get("unit") == "A/s"
    assert sv["V"].get("causality") == "input" and sv["V"].find("Real").get("start") == "0.0"
    assert sv["ammeter.i"].get("initial") == "calculated"
    units = {u.get("name") for u in md.iter("Unit")}
    assert {"Ohm", "H", "kg", "m", "A", "A/s"} <= units
    # ModelStructure: derivatives in state order; d(encoder.s)/dt depends on the speed only
    order = list(sv)
    ders = [order[int(u.get("index")) - 1] for u in md.find("ModelStructure/Derivatives")]
    assert ders == [f"der({n})" for n in stage.state_names]
    enc = md.find("ModelStructure/Derivatives")[2]
    assert enc.get("dependencies") == str(order.index("motor.rotor.w") + 1)
    outs = [order[int(u.get("index")) - 1] for u in md.find("ModelStructure/Outputs")]
    assert outs == ["encoder.s", "ammeter.i"]
    init = [order[int(u.get("index")) - 1] for u in md.find("ModelStructure/InitialUnknowns")]
    assert init == [f"der({n})" for n in stage.state_names] + ["ammeter.i"]


def test_sources_only_without_compiler(tmp_path):
    ex = export_fmu(rc_system(), tmp_path / "rc.fmu", binary=False)
    assert ex.binary is None
    with zipfile.ZipFile(ex.path) as zf:
        assert sorted(zf.namelist()) == ["modelDescription.xml", "sources/rc.c"]


@needs_gcc
@pytest.mark.parametrize("official", [False, True])
def test_sources_compile_cleanly(tmp_path, stage_fmu, official):
    """The shipped source builds with -Werror, with its own declarations or the official
    headers (which also checks every FMI signature against the standard)."""
    hdr = fmi2_header_dir()
    if official and hdr is None:
        pytest.skip("fmpy (which ships the FMI 2.0 headers) is not installed")
    with zipfile.ZipFile(stage_fmu.path) as zf:
        src = tmp_path / "stage.c"
        src.write_bytes(zf.read("sources/stage.c"))
    extra = ["-DBG_FMI2_OFFICIAL_HEADERS", f"-I{hdr}"] if official else []
    proc = subprocess.run(["gcc", *BUILD_FLAGS, "-Werror", "-pedantic", *extra, "-o",
                           str(tmp_path / "x.so"), str(src), "-lm"], capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stderr
    assert stage_fmu.build_log == ""


def test_export_errors(tmp_path):
    rc = rc_system()
    with pytest.raises(ExportError, match="has the name of a state but another value"):
        export_fmu(rc.with_outputs({"C1.v": 2 * rc.states[0].symbol}), tmp_path / "a.fmu",
                   binary=False)
    with pytest.raises(ExportError, match="is not a C identifier; use 'my_rc'"):
        export_fmu(rc, tmp_path / "b.fmu", model_identifier="my rc", binary=False)
    with pytest.raises(ExportError, match="no C compiler 'no-such-cc' found.*binary=False"):
        export_fmu(rc, tmp_path / "c.fmu", cc="no-such-cc")
    with pytest.raises(ExportError, match="cs_max_step must be a positive step"):
        export_fmu(rc, tmp_path / "d.fmu", cs_max_step=0.0, binary=False)
    with pytest.raises(ExportError, match="nominal of 'C1.v' must be > 0"):
        export_fmu(rc, tmp_path / "e.fmu", nominals={"C1.v": -1.0}, binary=False)


# ---------------------------------------------------------------------------- with fmpy
@needs_gcc
def test_fmpy_validation_passes(stage_fmu, rc_fmu):
    _fmpy()
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(stage_fmu.path)) == []
    assert validate_fmu(str(rc_fmu.path)) == []
    assert stage_fmu.official_headers


@needs_gcc
def test_model_exchange_matches_native(stage, stage_fmu):
    """CVode on the ME FMU == our LSODA simulation, to 1e-9 of each signal's range."""
    fmpy = _fmpy()
    start = {"V": 24.0, "P": 3.0, "bearing.d": 80.0, "motor.rotor.w": 10.0}
    names = list(stage.state_names) + ["ammeter.i"]
    res = fmpy.simulate_fmu(str(stage_fmu.path), fmi_type="ModelExchange", stop_time=0.05,
                            output_interval=1e-4, relative_tolerance=1e-12, start_values=start,
                            output=names)
    nat = simulate(stage, (0.0, 0.05), inputs={"V": 24.0, "P": 3.0},
                   params={"bearing.d": 80.0}, x0={"motor.rotor.w": 10.0}, t_eval=res["time"],
                   rtol=1e-12, atol=1e-14)
    for n in names:
        assert _scaled_error(res[n], nat[n]) < 1e-9, n


@needs_gcc
def test_co_simulation_matches_fixed_step_rk4(stage, stage_fmu, rc_fmu):
    """fmi2DoStep is RK4 with inputs held over the step: the same as Stepper(dt, RK4)."""
    fmpy = _fmpy()
    res = fmpy.simulate_fmu(str(stage_fmu.path), fmi_type="CoSimulation", stop_time=0.05,
                            output_interval=1e-4, start_values={"V": 24.0, "P": 3.0},
                            output=list(stage.state_names))
    st = Stepper(stage, 1e-4, Method.RK4)
    x, X = stage.x0, [stage.x0]
    for _ in range(res["time"].size - 1):
        x = st.step(x, [24.0, 3.0])
        X.append(x)
    X = np.array(X).T
    for i, n in enumerate(stage.state_names):
        assert _scaled_error(res[n], X[i]) < 1e-9, n
    # RC with 10 internal substeps per 1e-4 communication step, fixed R changed at start
    rc = rc_system()
    out = fmpy.simulate_fmu(str(rc_fmu.path), fmi_type="CoSimulation", stop_time=5e-3,
                            output_interval=1e-4, start_values={"V": 2.0, "R1.R": 2e3},
                            output=["vm.v"])
    st = Stepper(rc, 1e-4, Method.RK4, substeps=10, params={"R1.R": 2e3})
    x, ref = rc.x0, [0.0]
    for _ in range(out["time"].size - 1):
        x = st.step(x, [2.0])
        ref.append(float(x[0]))
    assert _scaled_error(out["vm.v"], ref) < 1e-9
    exact = 2.0 * (1 - np.exp(-out["time"] / 2e-3))           # tau = R C = 2 ms
    assert np.max(np.abs(out["vm.v"] - exact)) < 1e-9


@needs_gcc
def test_modes_parameters_and_fmu_state(stage_fmu):
    """Fixed parameters are refused after initialisation, tunable ones accepted; the FMU state
    round-trips through serialisation; a wrong GUID is refused."""
    _fmpy()
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(stage_fmu.path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(stage_fmu.path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="stage",
                    instanceName="t")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.setReal([vr["motor.R.R"]], [1.0])
    fmu.setReal([vr["bearing.d"], vr["V"]], [50.0, 24.0])
    fmu.doStep(0.0, 1e-3)
    state = fmu.serializeFMUstate(fmu.getFMUstate())
    fmu.doStep(1e-3, 1e-3)
    after = fmu.getReal([vr["motor.rotor.w"]])[0]
    fmu.setFMUstate(fmu.deSerializeFMUstate(state))
    fmu.doStep(1e-3, 1e-3)
    assert fmu.getReal([vr["motor.rotor.w"]])[0] == after and math.isfinite(after)
    fmu.terminate()
    fmu.freeInstance()
    bad = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzip,
                    modelIdentifier="stage", instanceName="bad")
    # fmpy itself raises a bare Exception here (fmpy.fmi2._FMU2.instantiate): the message is the check
    with pytest.raises(Exception, match="Failed to instantiate"):
        bad.instantiate()
    shutil.rmtree(unzip, ignore_errors=True)


@needs_gcc
def test_model_without_states(tmp_path):
    """A purely algebraic model (a resistor across a source) exports, validates and runs."""
    from bondgraph import Input
    from bondgraph.components import CurrentSensor, Ground, Model, Resistor, VoltageSource
    m = Model("divider")
    src = m.add(VoltageSource("src", v=Input("V")))
    g = m.add(Ground("gnd"))
    r = m.add(Resistor("R1", R=10.0))
    amm = m.add(CurrentSensor("amm"))
    m.connect(src.p, amm.p)
    m.connect(amm.n, r.p)
    m.connect(r.n, src.n, g.p)
    ex = export_fmu(m.compile(), tmp_path / "divider.fmu")
    fmpy = _fmpy()
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(ex.path)) == []
    for kind in ("ModelExchange", "CoSimulation"):
        res = fmpy.simulate_fmu(str(ex.path), fmi_type=kind, stop_time=1.0,
                                start_values={"V": 5.0, "R1.R": 20.0})
        np.testing.assert_allclose(res["amm.i"], 0.25, rtol=1e-15)
