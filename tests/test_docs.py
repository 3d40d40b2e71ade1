"""The documentation's promises that can be checked without building it (issue 12): every
``python`` code block of the guide pages runs, every relative link points at a file of the
repository, no page points outside it, and every page says what the project is and links the
quick start. ``make docs`` builds the site itself, with the gallery, warnings as errors."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
GUIDES = ["quickstart.md", "units.md", "concepts.md"]
LINK = re.compile(r"\[[^\]]*\]\(([^)#\s]+)(?:#[^)]*)?\)")
GENERATED = {"auto_examples/index.rst": "gallery/README.rst"}  # made by sphinx-gallery


def _pages() -> list[Path]:
    return sorted(p for p in DOCS.glob("*.md") if p.name != "API_SUMMARY_FOR_DEVELOPERS.md")


@pytest.mark.parametrize("name", GUIDES)
def test_python_blocks_of_the_guides_run(name: str, tmp_path: Path) -> None:
    text = (DOCS / name).read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, f"{name} has no python block"
    proc = subprocess.run([sys.executable, "-c", "\n".join(blocks)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    if name == "quickstart.md":
        # v_C(0.5 s) = 10 V (1 - exp(-0.5 s / (1 kOhm * 100 uF))) = 9.933 V
        assert float(proc.stdout.split()[-1]) == pytest.approx(10 * (1 - math.exp(-5)),
                                                               abs=2e-3)


@pytest.mark.parametrize("page", _pages() + [ROOT / "README.md"], ids=lambda p: p.name)
def test_relative_links_resolve_inside_the_repository(page: Path) -> None:
    for target in LINK.findall(page.read_text()):
        if re.match(r"^[a-z]+:", target):
            continue  # an external address
        target = GENERATED.get(target, target)
        path = (page.parent / target).resolve()
        assert path.is_relative_to(ROOT), f"{page.name}: {target} points outside the repository"
        assert path.exists(), f"{page.name}: broken link {target}"


# the landing pages of this site (pages other parts of the project add, such as anomaly.md and
# runtime.md, are added here when they carry the paragraph too)
LANDING = ["index.md", "quickstart.md", "concepts.md", "units.md", "stage.md", "performance.md",
           "paper-targets.md", "api.rst", "gallery/README.rst"]


@pytest.mark.parametrize("name", LANDING)
def test_pages_point_nowhere_outside_and_say_what_the_project_is(name: str) -> None:
    page = DOCS / name
    text = page.read_text()
    assert "shared/paper" not in text and "../shared" not in text, page.name
    if page.name in ("quickstart.md",):
        return
    head = text[:1500]
    assert "bond-graph" in head and "linear stage" in head, f"{page.name}: no project paragraph"
    assert "quickstart" in head, f"{page.name}: no link to the quick start"


def test_readme_units_block_runs_and_converts(tmp_path: Path) -> None:
    """400 mOhm = 0.4 Ohm, 0.5 mH = 5e-4 H, 46 g*cm^2 = 4.6e-6 kg*m^2 once built."""
    text = (ROOT / "README.md").read_text().split("## Units", 1)[1]
    code = re.search(r"```python\n(.*?)```", text, re.S)
    assert code is not None
    code_ = code.group(1) + (
        "\nfrom bondgraph.components import Model, VoltageSource, Ground"
        "\nfrom bondgraph.components import rotational as rot"
        "\nm = Model('m'); s = m.add(VoltageSource('s', v=1.0)); g = m.add(Ground('g'))"
        "\nd = m.add(rot.Damper('d', d=1e-5)); f = m.add(rot.Fixed('f')); m.add(motor)"
        "\nm.connect(s.p, motor.p); m.connect(s.n, motor.n, g.p)"
        "\nm.connect(motor.shaft, d.flange_b); m.connect(d.flange_a, f.flange)"
        "\nsy = m.compile()"
        "\nprint(*(sy.parameter(n).value for n in ('motor.R.R', 'motor.L.L', 'motor.rotor.J')))")
    out = subprocess.run([sys.executable, "-c", code_], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300, env={**os.environ, "MPLBACKEND": "Agg"})
    assert out.returncode == 0, out.stderr[-2000:]
    assert [float(x) for x in out.stdout.split()] == pytest.approx([0.4, 5e-4, 4.6e-6])
