"""`reproduce()` end to end at CI size (a 3 s sweep instead of the paper's 25 s): every figure
and the report are written, and every "within 10 %" verdict of the report is recomputed here
from the numbers the report prints and the paper's values (TARGETS.md, written out below, not
read from the code) through the reproduction checks, so a wrong verdict, a value printed in
the wrong unit or a paper value misquoted in the table fails. ``make reproduce`` runs the full
size (25 s sweep)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from stages.reproduce import ReproductionReport, ReproductionRow, reproduce
from stages.reproduce_checks import (asymmetric_slopes, band_edges_ok, barely_move, inside,
                                     mark, roots_trend, soft_stiff_tradeoff, within, zones_grow)

#: The paper's values (/work/shared/paper/TARGETS.md: Fig. 2b, Sec. 4.1, Fig. 3) [SI].
PAPER: dict[str, float] = {"v+24": 12.2e-3, "v-24": -10.3e-3, "peak": 11e-3,
                           "overshoot": 0.1625, "settling": 0.24, "leaves": 0.08,
                           "band": 2.5e-3}
OPEN_LOOP_SETTLING = (0.05, 0.15)   # [s], Sec. 4.1

NUM = r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"


def nums(text: str) -> list[float]:
    return [float(v) for v in re.findall(NUM, text)]


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> ReproductionReport:
    return reproduce(tmp_path_factory.mktemp("reproduce"), progress=False, sweep_duration=3.0)


def row(rep: ReproductionReport, figure: str, quantity: str) -> ReproductionRow:
    got = [r for r in rep.rows if r.figure == figure and r.quantity.startswith(quantity)]
    assert len(got) == 1, (figure, quantity, [r.quantity for r in rep.rows])
    return got[0]


def test_every_figure_and_the_report_are_written(report: ReproductionReport) -> None:
    assert set(report.figures) == {"fig2a", "fig2b", "fig3", "fig4", "fig5a", "fig5b"}
    for path in report.figures.values():
        assert path.parent == report.outdir
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
    text = (report.outdir / "report.md").read_text()
    assert report.markdown() in text
    assert text.startswith("# Reproduction of the paper with the twin")
    assert {r.figure for r in report.rows} == {"2a", "2b", "2b / 4.1", "3", "4", "5a", "5b"}
    assert all(r.ok in ("yes", "no", "-") for r in report.rows)


def test_fig2b_and_fig3_verdicts_against_the_papers_numbers(report: ReproductionReport) -> None:
    for key, q in (("v+24", "terminal velocity at +24 V"), ("v-24", "terminal velocity at -24 V")):
        r = row(report, "2b", q)
        assert nums(r.paper)[0] * 1e-3 == pytest.approx(PAPER[key])
        twin = nums(r.twin)[0] * 1e-3                     # printed in mm/s
        assert r.ok == mark(within(twin, PAPER[key]))
    for key, q, scale in (("peak", "peak velocity", 1e-3), ("overshoot", "overshoot", 1e-2),
                          ("settling", "settling time", 1.0), ("leaves", "leaves saturation", 1.0)):
        r = row(report, "3", q)
        assert nums(r.paper)[0] * scale == pytest.approx(PAPER[key])
        assert r.ok == mark(within(nums(r.twin)[0] * scale, PAPER[key]))
    r = row(report, "3", "steady-state error")
    assert r.ok == mark(inside([abs(nums(r.twin)[0]) * 1e-6], 0.0, 1e-5))   # printed in um
    r = row(report, "2b / 4.1", "open-loop settling")
    lo, hi = OPEN_LOOP_SETTLING
    assert [abs(v) for v in nums(r.paper)[:2]] == [lo, hi]        # "0.05-0.15 s"
    st = [abs(v) for v in nums(r.twin)[:2]]                   # min-max of the moving runs
    assert st[0] <= st[1]
    assert r.ok == mark(inside(st, lo, hi))
    r = row(report, "2b", "low-voltage runs")
    speeds = [v * 1e-3 for v in nums(r.twin)[1::2]]          # "+4.8 V: +1.54 mm/s, ..."
    assert len(speeds) == 4
    assert r.ok == mark(barely_move(speeds))


def test_fig2a_fig4_and_fig5_verdicts_follow_their_checks(report: ReproductionReport) -> None:
    r = row(report, "2a", "static band edges")
    edges = [abs(v) * 1e-3 for v in nums(r.twin)]
    assert r.ok == mark(band_edges_ok(edges, PAPER["band"], 0.2))
    r = row(report, "2a", "viscous slopes")
    assert r.ok == mark(asymmetric_slopes([abs(v) for v in nums(r.twin)], 0.05))
    zones = [row(report, "4", f"zone {z} max error") for z in ("I", "II", "III")]
    errors = [nums(z.twin)[0] for z in zones]
    efforts = [nums(z.twin)[1] for z in zones]
    assert {z.ok for z in zones} == {mark(zones_grow(errors, efforts))}
    stiff, soft = row(report, "5a", "stiff 1 Hz"), row(report, "5a", "soft 1 Hz")
    assert stiff.ok == "-"
    assert soft.ok == mark(soft_stiff_tradeoff(nums(stiff.twin)[0], nums(soft.twin)[0]))
    r = row(report, "5b", "dominant roots")
    stiff_txt, soft_txt = r.twin.split(";")
    roots = [[complex(c.strip().replace(" ", "")) for c in part.split(":")[1].split(",")]
             for part in (stiff_txt, soft_txt)]
    # x0.5 lies in the range (0.2, 0.8) where the report looks for a complex pair, and the
    # linearised loop has one there (tests/test_reproduce.py checks it on its own)
    assert any(abs(c.imag) > 1e-3 for c in roots[1])
    assert r.ok == mark(roots_trend(roots[0], roots[1], True))


def test_reproduce_rejects_a_bad_sweep_before_any_work(tmp_path: Path) -> None:
    from stages.reproduce import ReproductionError
    with pytest.raises(ReproductionError, match=r"sweep_duration must be a finite number in "
                       r"\(0, 600\] \[s\] \(the paper's sweep is 25 s\), got 0"):
        reproduce(tmp_path / "out", progress=False, sweep_duration=0)
    assert not (tmp_path / "out").exists()
