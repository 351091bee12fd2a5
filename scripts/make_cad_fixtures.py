#!/usr/bin/env python3
"""Writes the DXF fixtures of tests/it/import.rs with ezdxf, a third-party DXF writer, so the
reader is tested on files it did not write itself.

    python3 -m venv /tmp/venv && /tmp/venv/bin/pip install ezdxf
    /tmp/venv/bin/python scripts/make_cad_fixtures.py tests/fixtures/cad

The SVG fixtures beside them are written by hand. Every outline here is one the tests know
exactly: the slot is two semicircles of radius 10 about (-20, 0) and (20, 0) joined by
lines (60 x 20 mm); the plate is a 60 x 40 rectangle with a notch, and holes.
"""

import math
import random
import sys
from pathlib import Path

import ezdxf
from ezdxf.math import ConstructionArc, rational_bspline_from_arc

R = 10.0
C = 20.0  # the semicircles' centres at (-C, 0) and (C, 0)


def new(units=4, version="R2000"):
    """A drawing with $INSUNITS = units (4 mm, 1 inch, 0 unitless)."""
    doc = ezdxf.new(version, setup=False)
    if version != "R12":
        doc.header["$INSUNITS"] = units
    return doc


def save(doc, out, name):
    doc.saveas(out / name)


def slot_lw(msp, s=1.0, **attribs):
    """The slot as one closed LWPOLYLINE with bulges (scaled by s)."""
    pts = [(-C * s, -R * s, 0, 0, 0), (C * s, -R * s, 0, 0, 1),
           (C * s, R * s, 0, 0, 0), (-C * s, R * s, 0, 0, 1)]
    return msp.add_lwpolyline(pts, format="xyseb", close=True, dxfattribs=attribs)


def main(out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rng = random.Random(13)

    # The same slot in every entity style.
    doc = new()
    slot_lw(doc.modelspace())
    save(doc, out, "slot_lwpolyline.dxf")

    doc = new()
    msp = doc.modelspace()
    p = msp.add_polyline2d([(-C, -R, 0), (C, -R, 1), (C, R, 0), (-C, R, 1)],
                           format="xyb", close=True)
    save(doc, out, "slot_polyline.dxf")

    # Extrusion (0, 0, -1): object coordinates mirrored in x, the same slot seen from +Z.
    doc = new()
    msp = doc.modelspace()
    pts = [(C, -R, 0, 0, 0), (-C, -R, 0, 0, -1), (-C, R, 0, 0, 0), (C, R, 0, 0, -1)]
    msp.add_lwpolyline(pts, format="xyseb", close=True,
                       dxfattribs={"extrusion": (0, 0, -1)})
    save(doc, out, "slot_mirrored.dxf")

    # LINE + ARC in shuffled order, lines drawn in either direction.
    def lines_arcs(msp, s=1.0):
        ents = [
            ("arc", (C * s, 0), R * s, -90, 90),
            ("arc", (-C * s, 0), R * s, 90, 270),
            ("line", (-C * s, -R * s), (C * s, -R * s)),
            ("line", (C * s, R * s), (-C * s, R * s)),
        ]
        rng.shuffle(ents)
        for e in ents:
            if e[0] == "arc":
                msp.add_arc(e[1], e[2], e[3], e[4])
            else:
                a, b = e[1], e[2]
                if rng.random() < 0.5:
                    a, b = b, a
                msp.add_line(a, b)

    doc = new()
    lines_arcs(doc.modelspace())
    save(doc, out, "slot_lines_arcs.dxf")

    # The slot in inches (1/25.4 of the mm slot), $INSUNITS = 1.
    doc = new(units=1)
    lines_arcs(doc.modelspace(), s=1 / 25.4)
    save(doc, out, "slot_inch.dxf")

    # SPLINE: each semicircle as an exact rational quadratic B-spline, joined by LINEs.
    doc = new()
    msp = doc.modelspace()
    for centre, a0, a1 in (((C, 0), -90, 90), ((-C, 0), 90, 270)):
        sp = rational_bspline_from_arc(center=centre, radius=R, start_angle=a0,
                                       end_angle=a1)
        msp.add_rational_spline(sp.control_points, sp.weights(), degree=sp.degree,
                                knots=sp.knots())
    msp.add_line((-C, -R), (C, -R))
    msp.add_line((-C, R), (C, R))
    save(doc, out, "slot_spline.dxf")

    # A plate with a notch and holes (two circles, a rectangle, an ellipse), a text and a
    # dimension-free extra on another layer.
    doc = new()
    msp = doc.modelspace()
    doc.layers.add("OUTLINE")
    doc.layers.add("HOLES")
    msp.add_lwpolyline([(-30, -20), (30, -20), (30, 20), (5, 20), (5, 5), (-5, 5),
                        (-5, 20), (-30, 20)], close=True, dxfattribs={"layer": "OUTLINE"})
    msp.add_circle((-18, -8), 4, dxfattribs={"layer": "HOLES"})
    msp.add_circle((18, -8), 4, dxfattribs={"layer": "HOLES"})
    msp.add_lwpolyline([(-20, 8), (-12, 8), (-12, 14), (-20, 14)], close=True,
                       dxfattribs={"layer": "HOLES"})
    msp.add_ellipse((18, 10), major_axis=(5, 0), ratio=0.5, dxfattribs={"layer": "HOLES"})
    msp.add_text("plate", dxfattribs={"layer": "HOLES", "insert": (0, -15)})
    save(doc, out, "plate_holes.dxf")

    # Unitless: $INSUNITS = 0.
    doc = new(units=0)
    slot_lw(doc.modelspace())
    save(doc, out, "slot_unitless.dxf")

    # Errors.
    doc = new()
    msp = doc.modelspace()
    msp.add_arc((C, 0), R, -90, 90)
    msp.add_arc((-C, 0), R, 90, 270)
    msp.add_line((-C, -R), (C, -R))  # the top line is missing
    save(doc, out, "err_open.dxf")

    doc = new()
    msp = doc.modelspace()
    slot_lw(msp)
    msp.add_circle((100, 0), 5)
    save(doc, out, "err_two_outers.dxf")

    doc = new()
    msp = doc.modelspace()
    slot_lw(msp)
    msp.add_circle((C, 0), 6)     # a hole
    msp.add_circle((C, 0), 3)     # an island in the hole
    save(doc, out, "err_island.dxf")

    doc = new()
    msp = doc.modelspace()
    msp.add_text("no outline here")
    msp.add_point((1, 2))
    save(doc, out, "err_empty.dxf")

    doc = new()
    msp = doc.modelspace()
    slot_lw(msp)
    msp.add_circle((C + R, 0), 3)  # crosses the slot's right end
    save(doc, out, "err_crossing.dxf")

    doc = new()
    msp = doc.modelspace()
    msp.add_line((0, 0), (10, 0))
    msp.add_line((10, 0), (10, 10))
    msp.add_line((10, 10), (0, 0))
    msp.add_line((10, 0), (20, 5))  # a branch at (10, 0)
    msp.add_line((20, 5), (10, 10))
    save(doc, out, "err_branch.dxf")

    doc = new()
    msp = doc.modelspace()
    msp.add_spline(fit_points=[(0, 0), (10, 5), (20, 0), (10, -5), (0, 0)])
    save(doc, out, "err_fit_spline.dxf")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/fixtures/cad")
