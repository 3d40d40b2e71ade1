"""Tests of the bond-graph drawing: one stroke per bond, at the textbook end, and a real PNG.

Where each stroke belongs is stated from the textbook rules, not read back from the drawing:
an effort source imposes the effort (stroke at the far end), a flow source the flow (stroke at the
source), a C in integral causality imposes the effort, an I in integral causality receives it,
and a 1-junction is a common-flow node that receives the effort from all but one bond.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from bondgraph import (BondGraph, C, I, Input, ModelError, OneJunction, R, Se, Sf,  # noqa: E402
                       ZeroJunction)
from bondgraph.components import Ground, Model, VoltageSource  # noqa: E402
from bondgraph.components import electrical as el  # noqa: E402
from bondgraph.drawing import Layout, causality_table, draw_bond_graph, element_label  # noqa: E402


def rlc() -> tuple[BondGraph, dict[str, object]]:
    """Series RLC: Se -> 1 -> R, I, C (the first bond-graph tutorial)."""
    bg = BondGraph("rlc")
    j = bg.add(OneJunction("loop"))
    parts = {"V": Se("V", Input("V")), "R": R("R", 10.0), "L": I("L", 1e-3), "C": C("C", 1e-6)}
    bg.connect(parts["V"], j)
    for k in ("R", "L", "C"):
        bg.connect(j, parts[k])
    return bg, parts


def lines_by_gid(ax: plt.Axes, kind: str) -> dict[int, object]:
    return {int(ln.get_gid().split(":")[1]): ln for ln in ax.lines
            if (ln.get_gid() or "").startswith(kind + ":")}


def test_one_stroke_per_bond_at_the_textbook_end() -> None:
    bg, parts = rlc()
    system = bg.compile()
    ax = draw_bond_graph(system)
    topo = system.causality.topology
    strokes = lines_by_gid(ax, "stroke")
    bonds = lines_by_gid(ax, "bond")
    assert sorted(strokes) == sorted(bonds) == [b.index for b in topo.bonds]
    # textbook: Se imposes the effort -> stroke at the junction; R in a series loop whose flow
    # the inductor sets takes the flow -> stroke at the junction (R imposes the effort);
    # integral I receives the effort -> stroke at I; integral C imposes it -> at the junction.
    expected_at_element = {"V": False, "R": False, "L": True, "C": False}
    pos = {t.get_gid().removeprefix("element:"): t.get_position() for t in ax.texts
           if (t.get_gid() or "").startswith("element:")}
    for b in topo.bonds:
        other = b.head.element if b.tail.element.name == "loop" else b.tail.element
        xs, ys = strokes[b.index].get_data()
        mid = ((xs[0] + xs[1]) / 2, (ys[0] + ys[1]) / 2)
        near_element = math.dist(mid, pos[other.name]) < math.dist(mid, pos["loop"])
        assert near_element == expected_at_element[other.name], other.name
        # the stroke crosses the bond at a right angle
        bx, by = bonds[b.index].get_data()
        u = (bx[1] - bx[0], by[1] - by[0])
        v = (xs[1] - xs[0], ys[1] - ys[0])
        disp = ax.transData.transform
        (u0, u1), (v0, v1) = [(disp((p[0], p[1])) - disp((0, 0))) for p in (u, v)]
        cos = abs(u0 * v0 + u1 * v1) / math.hypot(u0, u1) / math.hypot(v0, v1)
        assert cos < 1e-6
    plt.close(ax.figure)


def test_half_arrow_sits_at_the_head() -> None:
    bg, _ = rlc()
    ax = draw_bond_graph(bg.compile())
    for g in ax.bond_glyphs:
        assert g.barb[0] == g.end  # the barb starts where the bond ends (its head)
        d_head = math.dist(g.barb[1], g.end)
        d_tail = math.dist(g.barb[1], g.start)
        assert d_head < d_tail
    plt.close(ax.figure)


def test_flow_source_and_zero_junction_strokes() -> None:
    """Sf imposes the flow: stroke at the source. A 0-junction takes its effort from one bond."""
    bg = BondGraph("parallel")
    j = bg.add(ZeroJunction("node"))
    src, cap, res = Sf("Is", Input("i")), C("C", 1.0), R("R", 2.0)
    bg.connect(src, j)
    bg.connect(j, cap)
    bg.connect(j, res)
    system = bg.compile()
    ax = draw_bond_graph(system, layout={"node": (0, 0), "Is": (-1, 0), "C": (1, 0.5),
                                         "R": (1, -0.5)})
    by_other = {(g.bond.head.element if g.bond.tail.element is j else g.bond.tail.element).name: g
                for g in ax.bond_glyphs}
    # head of Is -> node is the node; the source imposes the flow, so the stroke is at Is (tail)
    assert by_other["Is"].stroke_at_head is False
    # C imposes the node's effort: the stroke is at the junction (tail of node -> C)
    assert by_other["C"].stroke_at_head is False
    # the node imposes the effort on R: stroke at R (the head)
    assert by_other["R"].stroke_at_head is True
    plt.close(ax.figure)


def stage_system():
    stages = pytest.importorskip("stages.model")
    return stages.build_stage().system


def test_stage_drawing_marks_the_dependent_carriage(tmp_path: Path) -> None:
    system = stage_system()
    ax = draw_bond_graph(system)
    topo = system.causality.topology
    assert len(lines_by_gid(ax, "stroke")) == len(topo.bonds)
    carriage = [t for t in ax.texts if t.get_gid() == "element:carriage"]
    assert len(carriage) == 1 and carriage[0].get_text() == "I:carriage"
    rotor = [t for t in ax.texts if t.get_gid() == "element:motor.rotor"][0]
    # derivative storage is shaded differently from integral storage
    assert carriage[0].get_bbox_patch().get_facecolor() != rotor.get_bbox_patch().get_facecolor()
    out = tmp_path / "stage_bond_graph.png"
    ax.figure.savefig(out, dpi=80)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    plt.close(ax.figure)


def test_labels_do_not_overlap_on_the_stage() -> None:
    system = stage_system()
    ax = draw_bond_graph(system)
    ax.figure.canvas.draw()  # lays the label boxes out where they are drawn
    r = ax.figure.canvas.get_renderer()
    boxes = [t.get_bbox_patch().get_window_extent(r) for t in ax.texts
             if (t.get_gid() or "").startswith("element:") and t.get_bbox_patch() is not None]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not a.overlaps(b)
    plt.close(ax.figure)


def test_component_model_and_png(tmp_path: Path) -> None:
    m = Model("rc")
    src = m.add(VoltageSource("src", v=Input("V")))
    r = m.add(el.Resistor("R", R=1e3))
    c = m.add(el.Capacitor("C", C=1e-6))
    g = m.add(Ground("gnd"))
    m.connect(src.p, r.p)
    m.connect(r.n, c.p)
    m.connect(c.n, src.n, g.p)
    ax = draw_bond_graph(m, layout=Layout.SPRING)
    out = tmp_path / "rc.png"
    ax.figure.savefig(out)
    assert out.stat().st_size > 5_000
    plt.close(ax.figure)


def test_topology_is_drawn_without_strokes() -> None:
    bg, _ = rlc()
    ax = draw_bond_graph(bg.topology())
    assert lines_by_gid(ax, "stroke") == {}
    assert len(lines_by_gid(ax, "barb")) == 4
    plt.close(ax.figure)


def test_causality_table_names_who_sets_what() -> None:
    bg, _ = rlc()
    text = causality_table(bg.compile())
    rows = {line.split()[0]: line for line in text.splitlines()[1:5]}
    # bond 2 (1 -> I:L): the junction imposes the effort, the inductor the flow
    assert rows["2"].split()[-2:] == ["1(loop)", "I:L"]
    # bond 3 (1 -> C:C): the capacitor imposes the effort
    assert rows["3"].split()[-2:] == ["C:C", "1(loop)"]
    assert "L" in text and "integral" in text


def test_labels() -> None:
    assert element_label(ZeroJunction("n")) == "0"
    assert element_label(OneJunction("n")) == "1"
    assert element_label(R("fr", 1.0)) == "R:fr"


def test_bad_arguments_are_our_errors() -> None:
    bg, _ = rlc()
    with pytest.raises(ModelError, match="layout must be a Layout"):
        draw_bond_graph(bg.compile(), layout="spring")
    with pytest.raises(ModelError, match="no position for element.s. 'V', 'R', 'L', 'C'"):
        draw_bond_graph(bg.compile(), layout={"loop": (0, 0)})
    with pytest.raises(ModelError, match="cannot draw 'int'"):
        draw_bond_graph(3)
    plt.close("all")
