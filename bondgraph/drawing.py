"""Drawing a (causal) bond graph with matplotlib, and a printable table of its causality.

The picture follows the textbook conventions (Karnopp, Margolis and Rosenberg):

* each element is a label: ``Se:name``, ``R:name``, ``C:name``, ``I:name``, ``TF:name``,
  ``GY:name``, and the junctions ``0`` and ``1``;
* each bond is a line with a *half-arrow* (a single barb) at its head: positive power flows from
  tail to head;
* each bond carries a *causal stroke*, a short bar across the bond at one end: the element at the
  stroke end *receives* the effort (and imposes the flow); the other end imposes the effort;
* storage in integral causality (it carries a state) is shaded blue; storage forced into
  derivative causality (dependent storage, reduced away) is shaded red.

This module sits above the structure layer: it reads a :class:`~bondgraph.causality.Causality`
and never changes it. Matplotlib and networkx are imported when a drawing is made.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any, Mapping, cast

from .causality import Causality, StorageCausality
from .elements import (GY, MGY, MTF, TF, C, De, Df, Element, I, OneJunction, R, Se, Sf,
                       ZeroJunction)
from .errors import ModelError
from .graph import Bond, BondGraph, Topology

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from .odesystem import ODESystem

__all__ = ["Layout", "BondGlyph", "draw_bond_graph", "causality_table", "element_label"]

Point = tuple[float, float]


def _pt(a: Any) -> Point:
    """A 2-vector (a transformed point) as a pair of floats."""
    return (float(a[0]), float(a[1]))


class Layout(Enum):
    """How element positions are chosen (networkx layouts)."""

    KAMADA_KAWAI = "kamada_kawai"
    SPRING = "spring"
    PLANAR = "planar"


@dataclass(frozen=True)
class BondGlyph:
    """The drawn geometry of one bond, in data coordinates of the axes.

    Attributes
    ----------
    bond : Bond
        The bond.
    start, end : (float, float)
        Ends of the drawn line (tail side, head side), cut back to the element labels [drawing
        units].
    barb : ((float, float), (float, float))
        The half-arrow's barb, from the head end back along the bond to one side [drawing units].
    stroke : ((float, float), (float, float))
        The causal stroke, a bar across the bond at the end of the element receiving the effort
        [drawing units].
    stroke_at_head : bool
        Whether the stroke sits at the head end (else at the tail end).
    """

    bond: Bond
    start: Point
    end: Point
    barb: tuple[Point, Point]
    stroke: tuple[Point, Point] | None
    stroke_at_head: bool | None


_PREFIX: tuple[tuple[type, str], ...] = (
    (MTF, "MTF"), (MGY, "MGY"), (TF, "TF"), (GY, "GY"), (Se, "Se"), (Sf, "Sf"), (R, "R"),
    (C, "C"), (I, "I"), (De, "De"), (Df, "Df"),
)

_FILL = {"source": "#d9f2d9", "R": "#fff2cc", "integral": "#dbe9f7", "derivative": "#f8c9c4",
         "twoport": "#e8e0f5", "detector": "#eeeeee"}


def element_label(element: Element) -> str:
    """The textbook label of an element: ``"0"``, ``"1"``, ``"R:name"``, ``"TF:name"`` ..."""
    if isinstance(element, ZeroJunction):
        return "0"
    if isinstance(element, OneJunction):
        return "1"
    for cls, prefix in _PREFIX:
        if isinstance(element, cls):
            return f"{prefix}:{element.name}"
    return element.name  # pragma: no cover - every element kind is listed above


def _as_causality(obj: Any) -> tuple[Topology, Causality | None]:
    from .odesystem import ODESystem
    if isinstance(obj, Causality):
        return obj.topology, obj
    if isinstance(obj, ODESystem):
        if obj.causality is None:
            raise ModelError(f"system {obj.name!r} carries no causal bond graph (it was not "
                             "derived from one); draw the BondGraph or Model it came from")
        return obj.causality.topology, obj.causality
    if isinstance(obj, BondGraph):
        return obj.topology(), obj.causality()
    if isinstance(obj, Topology):
        return obj, None
    if hasattr(obj, "bond_graph") and callable(obj.bond_graph):  # a components.Model
        bg = obj.bond_graph()
        return bg.topology(), bg.causality()
    raise ModelError(f"draw_bond_graph: cannot draw {type(obj).__name__!r}; pass an ODESystem, "
                     "a Causality, a BondGraph, a Topology or a components Model")


def _positions(topo: Topology, layout: Layout | Mapping[Any, Point]) -> dict[int, Point]:
    import networkx as nx
    if isinstance(layout, Mapping):
        pos: dict[int, Point] = {}
        missing = []
        for el in topo.elements:
            p = layout.get(el, layout.get(el.name))
            if p is None:
                missing.append(repr(el.name))
            else:
                pos[id(el)] = (float(p[0]), float(p[1]))
        if missing:
            raise ModelError(f"draw_bond_graph: the layout mapping has no position for "
                             f"element(s) {', '.join(missing)}; give every element (or its "
                             "name) an (x, y)")
        return pos
    if not isinstance(layout, Layout):
        raise ModelError(f"draw_bond_graph: layout must be a Layout (Layout.KAMADA_KAWAI, "
                         f"Layout.SPRING, Layout.PLANAR) or a mapping of elements to (x, y), "
                         f"got {layout!r}")
    G = nx.MultiGraph()
    G.add_nodes_from(range(len(topo.elements)))
    index = {id(el): k for k, el in enumerate(topo.elements)}
    for b in topo.bonds:
        G.add_edge(index[id(b.tail.element)], index[id(b.head.element)])
    simple = nx.Graph(G)
    if layout is Layout.PLANAR:
        try:
            raw = nx.planar_layout(simple)
        except nx.NetworkXException:
            raise ModelError("draw_bond_graph: this bond graph is not planar; use "
                             "Layout.KAMADA_KAWAI") from None
    elif layout is Layout.SPRING:
        raw = nx.spring_layout(simple, seed=1, k=1.5 / math.sqrt(max(len(simple), 1)))
    else:
        raw = nx.kamada_kawai_layout(simple) if len(simple) > 1 else {0: (0.0, 0.0)}
    return {id(el): (float(raw[index[id(el)]][0]), float(raw[index[id(el)]][1]))
            for el in topo.elements}


def _fill(el: Element, causality: Causality | None) -> str | None:
    if isinstance(el, (ZeroJunction, OneJunction)):
        return None
    if isinstance(el, (C, I)):
        if causality is None:
            return _FILL["integral"]
        c = dict(causality.storage).get(el)
        return _FILL["derivative" if c is StorageCausality.DERIVATIVE else "integral"]
    if isinstance(el, (Se, Sf)):
        return _FILL["source"]
    if isinstance(el, R):
        return _FILL["R"]
    if isinstance(el, (TF, GY)):
        return _FILL["twoport"]
    return _FILL["detector"]


def _cut(center: Point, toward: Point, half: Point) -> Point:
    """Where the segment from ``center`` toward ``toward`` leaves a box of half-size ``half``."""
    dx, dy = toward[0] - center[0], toward[1] - center[1]
    tx = half[0] / abs(dx) if dx else math.inf
    ty = half[1] / abs(dy) if dy else math.inf
    t = min(tx, ty, 0.45)  # never cut more than 45 % of the bond from one end
    return center[0] + t * dx, center[1] + t * dy


def _glyph_px(tail: Point, head: Point, half_tail: Point, half_head: Point, tick: float,
              stroke_at_head: bool | None) -> tuple[Point, Point, tuple[Point, Point],
                                                    tuple[Point, Point] | None]:
    """Bond line, barb and stroke in display (pixel) coordinates."""
    start = _cut(tail, head, half_tail)
    end = _cut(head, tail, half_head)
    dx, dy = end[0] - start[0], end[1] - start[1]
    length = math.hypot(dx, dy) or 1.0
    ux, uy = dx / length, dy / length
    nx_, ny_ = -uy, ux  # left of the power direction
    barb = (end, (end[0] - 1.3 * tick * ux + 0.8 * tick * nx_,
                  end[1] - 1.3 * tick * uy + 0.8 * tick * ny_))
    stroke = None
    if stroke_at_head is not None:
        c = end if stroke_at_head else start
        stroke = ((c[0] - tick * nx_, c[1] - tick * ny_), (c[0] + tick * nx_, c[1] + tick * ny_))
    return start, end, barb, stroke


def _principal(pos: dict[int, Point]) -> dict[int, Point]:
    """Rotate positions so that their long axis is horizontal (a landscape picture)."""
    import numpy as np
    keys = list(pos)
    P = np.array([pos[k] for k in keys], dtype=float)
    P -= P.mean(axis=0)
    if len(keys) > 2:
        _, vecs = np.linalg.eigh(P.T @ P)
        P = P @ vecs[:, ::-1]
    return {k: (float(x), float(y)) for k, (x, y) in zip(keys, P)}


def _separate(pos: dict[int, Point], half: dict[int, Point], ax: "Axes", margin: float,
              rounds: int = 60) -> dict[int, Point]:
    """Push apart labels whose boxes overlap (in pixels), keeping the layout's shape."""
    import numpy as np
    keys = list(pos)
    P = ax.transData.transform(np.array([pos[k] for k in keys], dtype=float))
    H = np.array([half[k] for k in keys], dtype=float) + margin / 2
    for _ in range(rounds):
        moved = False
        for i in range(len(keys)):
            d = P[i + 1:] - P[i]
            over = H[i + 1:] + H[i] - np.abs(d)
            hit = np.nonzero((over[:, 0] > 0) & (over[:, 1] > 0))[0]
            for j in hit:
                k = i + 1 + j
                ox, oy = over[j]
                if ox < oy:  # separate along the axis of least overlap
                    step = np.array([ox / 2 * (1 if d[j, 0] >= 0 else -1), 0.0])
                else:
                    step = np.array([0.0, oy / 2 * (1 if d[j, 1] >= 0 else -1)])
                P[i] -= step * 1.05
                P[k] += step * 1.05
                moved = True
        if not moved:
            break
    Q = ax.transData.inverted().transform(P)
    return {k: (float(x), float(y)) for k, (x, y) in zip(keys, Q)}


def draw_bond_graph(causality_or_system: Any, ax: "Axes | None" = None, *,
                    layout: Layout | Mapping[Any, Point] = Layout.KAMADA_KAWAI,
                    bond_numbers: bool = True, legend: bool = True,
                    fontsize: float = 9.0) -> "Axes":
    """Draw a bond graph with its power half-arrows and causal strokes.

    Parameters
    ----------
    causality_or_system : ODESystem, Causality, BondGraph, Topology or components Model
        What to draw. A :class:`~bondgraph.graph.Topology` is drawn without causal strokes.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure sized so that bonds are about 1.2 inch long.
    layout : Layout or mapping
        A :class:`Layout` (default ``KAMADA_KAWAI``), or explicit positions: a mapping of
        elements (or element names) to ``(x, y)`` [data units].
    bond_numbers : bool
        Write each bond's index beside it (the index of ``system.bond_values``).
    legend : bool
        Add a key below the graph: the half-arrow, the causal stroke and the colours.
    fontsize : float
        Label size [pt].

    Returns
    -------
    matplotlib.axes.Axes
        The axes. The drawn geometry is in ``ax.bond_glyphs`` (a tuple of :class:`BondGlyph`,
        one per bond, in bond order, in data coordinates); each line artist has a ``gid`` of
        ``"bond:<k>"``, ``"barb:<k>"`` or ``"stroke:<k>"``. Draw into the axes' final size:
        the glyphs are laid out for the axes as they are when this function runs.

    Raises
    ------
    ModelError
        If the argument cannot be drawn or the layout is not usable.

    Examples
    --------
    >>> from bondgraph import BondGraph, Se, R, C, OneJunction, Input
    >>> bg = BondGraph("rc")
    >>> j = bg.add(OneJunction("loop"))
    >>> _ = bg.connect(Se("V", Input("V")), j); _ = bg.connect(j, R("R", 1e3))
    >>> _ = bg.connect(j, C("C", 1e-6))
    >>> ax = draw_bond_graph(bg.compile())
    >>> ax.figure.savefig("rc_bond_graph.png")
    """
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    topo, causality = _as_causality(causality_or_system)
    if not topo.elements:
        raise ModelError("draw_bond_graph: the bond graph is empty")
    pos = _positions(topo, layout)
    if not isinstance(layout, Mapping):
        pos = _principal(pos)
    xs = [p[0] for p in pos.values()]
    ys = [p[1] for p in pos.values()]
    lengths = sorted(math.dist(pos[id(b.tail.element)], pos[id(b.head.element)])
                     for b in topo.bonds) or [1.0]
    unit = lengths[len(lengths) // 2] or 1.0  # median bond length [layout units]
    xr, yr = max(max(xs) - min(xs), unit), max(max(ys) - min(ys), unit)
    if ax is None:
        inch = 1.25 / unit  # inches per layout unit: a median bond of 1.25 inch
        w, h = xr * inch + 2.0, yr * inch + 1.6
        shrink = min(1.0, 22.0 / w, 16.0 / h)
        fw, fh = max(w * shrink, 6.5), max(h * shrink, 3.5) + (1.1 if legend else 0.0)
        fig, ax = plt.subplots(figsize=(fw, fh))
        fig.subplots_adjust(left=0.02, right=0.98, top=1 - 0.45 / fh,
                            bottom=(1.15 if legend else 0.1) / fh)
    # the text extents need a renderer: an Agg-based canvas (Agg, TkAgg, QtAgg, ...) has one
    renderer = cast("FigureCanvasAgg", ax.figure.canvas).get_renderer()
    px_per_pt = ax.figure.dpi / 72.0
    tick = 5.0 * px_per_pt  # half-length of a stroke [px]
    gap = 2.5 * px_per_pt
    pad = 0.45 * unit
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(min(ys) - pad, max(ys) + pad)
    ax.set_axis_off()
    # labels first: their extents decide where each bond starts and ends
    texts = {}
    half: dict[int, Point] = {}
    for el in topo.elements:
        junction = isinstance(el, (ZeroJunction, OneJunction))
        fill = _fill(el, causality)
        box = (dict(boxstyle="round,pad=0.3", fc=fill, ec="0.35", lw=0.8) if fill else
               dict(boxstyle="circle,pad=0.12", fc="white", ec="none"))
        txt = ax.text(*pos[id(el)], element_label(el), ha="center", va="center",
                      fontsize=fontsize * (1.35 if junction else 1.0),
                      fontweight="bold" if junction else "normal", bbox=box, zorder=3,
                      gid=f"element:{el.name}")
        txt.draw(renderer)  # lays out the box so that its extent is known
        patch = txt.get_bbox_patch()
        bb = patch.get_window_extent(renderer) if patch is not None else \
            txt.get_window_extent(renderer)
        half[id(el)] = (bb.width / 2 + gap, bb.height / 2 + gap)
        texts[id(el)] = txt
    if not isinstance(layout, Mapping):  # automatic layouts: push overlapping labels apart
        for _ in range(4):  # widening the limits rescales the pixels: separate again
            pos = _separate(pos, half, ax, 1.5 * gap)
            xs = [p[0] for p in pos.values()]
            ys = [p[1] for p in pos.values()]
            (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
            lims = (min(min(xs) - pad, x0), max(max(xs) + pad, x1),
                    min(min(ys) - pad, y0), max(max(ys) + pad, y1))
            if lims == (x0, x1, y0, y1):
                break
            ax.set_xlim(lims[0], lims[1])
            ax.set_ylim(lims[2], lims[3])
        for k, txt in texts.items():
            txt.set_position(pos[k])
    to_px = ax.transData.transform
    to_data = ax.transData.inverted().transform
    centre = {k: _pt(to_px(p)) for k, p in pos.items()}

    glyphs: list[BondGlyph] = []
    for b in topo.bonds:
        t_el, h_el = b.tail.element, b.head.element
        at_head = None if causality is None else causality.stroke_end(b) is h_el
        start, end, barb, stroke = _glyph_px(centre[id(t_el)], centre[id(h_el)],
                                             half[id(t_el)], half[id(h_el)], tick, at_head)
        def d(p: Point) -> Point:
            return _pt(to_data(p))
        g = BondGlyph(b, d(start), d(end), (d(barb[0]), d(barb[1])),
                      None if stroke is None else (d(stroke[0]), d(stroke[1])), at_head)
        glyphs.append(g)
        ax.add_line(Line2D([g.start[0], g.end[0]], [g.start[1], g.end[1]], color="black",
                           lw=1.3, zorder=2, gid=f"bond:{b.index}"))
        ax.add_line(Line2D([g.barb[0][0], g.barb[1][0]], [g.barb[0][1], g.barb[1][1]],
                           color="black", lw=1.3, zorder=2, gid=f"barb:{b.index}"))
        if g.stroke is not None:
            ax.add_line(Line2D([g.stroke[0][0], g.stroke[1][0]],
                               [g.stroke[0][1], g.stroke[1][1]], color="#c0392b", lw=2.2,
                               zorder=2, solid_capstyle="butt", gid=f"stroke:{b.index}"))
        if bond_numbers:
            mx, my = (start[0] + end[0]) / 2, (start[1] + end[1]) / 2
            ux, uy = end[0] - start[0], end[1] - start[1]
            n = math.hypot(ux, uy) or 1.0
            off = 1.6 * tick
            tx, ty = to_data((mx + off * uy / n, my - off * ux / n))
            ax.text(tx, ty, str(b.index),
                    color="0.45", fontsize=fontsize * 0.75, ha="center", va="center",
                    zorder=2, gid=f"number:{b.index}")
    ax.bond_glyphs = tuple(glyphs)  # type: ignore[attr-defined]
    storage = "" if causality is None else (
        f"; storage: {len(causality.integral)} integral, {len(causality.derivative)} derivative")
    ax.set_title(f"bond graph {topo.name!r}: {len(topo.elements)} elements, "
                 f"{len(topo.bonds)} bonds{storage}", fontsize=fontsize * 1.2)
    if legend:
        _key(ax, topo, causality, fontsize, tick)
    return ax


def _key(ax: "Axes", topo: Topology, causality: Causality | None, fontsize: float,
         tick: float) -> None:
    """A key under the graph, drawn with the same glyphs as the bonds."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    fig = ax.figure
    assert isinstance(fig, Figure)  # a SubFigure has no size of its own
    fh = fig.get_figheight() * ax.get_position().height  # axes height [inch]
    key = ax.inset_axes((0.0, -1.0 / fh, 1.0, 0.95 / fh))
    key.set_xlim(0, 1)
    key.set_ylim(0, 1)
    key.set_axis_off()
    to_px = key.transData.transform
    to_data = key.transData.inverted().transform
    w = 0.7 / (fig.get_figwidth() * ax.get_position().width)  # a 0.7 inch sample bond
    samples: list[tuple[Point, Point, bool | None, str]] = [((0.02, 0.85), (0.02 + w, 0.85), None,
                "A --> B: positive power flows from A to B (half-arrow at B)")]
    if causality is not None:
        samples.append(((0.02, 0.55), (0.02 + w, 0.55), True,
                        "stroke at B: B receives the effort from A and returns the flow"))
    for a, b, at_head, text in samples:
        start, end, barb, stroke = _glyph_px(tuple(to_px(a)), tuple(to_px(b)), (0.0, 0.0),
                                             (0.0, 0.0), tick, at_head)
        for (p, q), colour, lw in [((start, end), "black", 1.3), (barb, "black", 1.3)] + (
                [(stroke, "#c0392b", 2.2)] if stroke is not None else []):
            (x0, y0), (x1, y1) = to_data(p), to_data(q)
            key.add_line(Line2D([x0, x1], [y0, y1], color=colour, lw=lw,
                                solid_capstyle="butt"))
        key.text(b[0] + 0.015, b[1], text, fontsize=fontsize * 0.85, va="center")
    present = {_fill(el, causality) for el in topo.elements}
    names = [("integral", "storage, integral (a state)"),
             ("derivative", "storage, derivative (dependent)"), ("source", "source"),
             ("R", "resistor"), ("twoport", "transformer / gyrator"), ("detector", "detector")]
    handles = [Patch(fc=_FILL[k], ec="0.35", label=text) for k, text in names
               if _FILL[k] in present]
    key.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.0, -0.15), ncol=3,
               fontsize=fontsize * 0.85, frameon=False, handlelength=1.5, columnspacing=1.2)


def causality_table(causality_or_system: Any) -> str:
    """A printable table of every bond: its ends, who imposes the effort and the flow.

    Parameters
    ----------
    causality_or_system : ODESystem, Causality, BondGraph or components Model

    Returns
    -------
    str
        One row per bond, then the storage causality (:meth:`Causality.table`).

    Examples
    --------
    >>> from bondgraph import BondGraph, Se, R, C, OneJunction, Input
    >>> bg = BondGraph("rc")
    >>> j = bg.add(OneJunction("loop"))
    >>> _ = bg.connect(Se("V", Input("V")), j); _ = bg.connect(j, R("R", 1e3))
    >>> _ = bg.connect(j, C("C", 1e-6))
    >>> print(causality_table(bg.compile()))
    bond  power: tail -> head  effort set by  flow set by
       0  Se:V -> 1(loop)      Se:V           1(loop)
       1  1(loop) -> R:R       1(loop)        R:R
       2  1(loop) -> C:C       C:C            1(loop)
    <BLANKLINE>
    storage element          causality
    C  C                      integral
    """
    topo, causality = _as_causality(causality_or_system)
    if causality is None:
        raise ModelError("causality_table: a Topology carries no causality; pass the BondGraph")

    def name(el: Element) -> str:
        lab = element_label(el)
        return f"{lab}({el.name})" if lab in ("0", "1") else lab

    rows = [(str(b.index), f"{name(b.tail.element)} -> {name(b.head.element)}",
             name(causality.effort_setter(b)), name(causality.stroke_end(b)))
            for b in topo.bonds]
    head = ("bond", "power: tail -> head", "effort set by", "flow set by")
    widths = [max(len(r[k]) for r in rows + [head]) for k in range(4)]
    fmt = f"{{:>{widths[0]}}}  {{:<{widths[1]}}}  {{:<{widths[2]}}}  {{:<{widths[3]}}}"
    lines = [fmt.format(*r).rstrip() for r in [head] + rows]
    return "\n".join(lines) + "\n\n" + causality.table()
