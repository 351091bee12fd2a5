"""Every public function's arguments as a Python user may get them wrong: a wrong type, a
negative or overflowing integer, NaN where a number must be finite, a bad choice among
strings, a bad path. Each raises formcage.Error (a ValueError and a TypeError) whose message
names the parameter. None for an optional parameter is its default, as the signatures, the
docstrings and the type stubs say; `plan` reads a drawing with load_part's options.
"""

import ast
import inspect
import math
import re
from pathlib import Path

import numpy as np
import pytest

import formcage
from test_formcage import PLAN_KW, PLAN_PX_MM, triangle_image

REPO = Path(__file__).resolve().parents[2]
TRI = [[0, 0], [4, 0], [1, 3]]
FINGERS = [-1, 1, -1, 1]
SMALL = {"nx": 24, "ntheta": 24, "backend": "cpu"}
TRI_FILE = REPO / "assets" / "parts" / "triangle.json"
IMAGE = np.full((32, 32), 200, np.uint8)


def test_error_is_a_value_error_and_a_type_error():
    assert issubclass(formcage.Error, ValueError)
    assert issubclass(formcage.Error, TypeError)
    assert formcage.Error.__module__ == "formcage"
    with pytest.raises(TypeError, match="^finger_radius must be a number, got str"):
        formcage.surface(TRI, FINGERS, finger_radius="1", **SMALL)


# The classes of fault, per function: (keyword arguments, start of the message).
WRONG_TYPE = "wrong type"
BAD_INT = "negative or overflowing integer"
NAN = "NaN where a number must be finite"
CHOICE = "bad string choice"
PATH = "bad path"

GRID_FAULTS = [
    (WRONG_TYPE, dict(finger_radius="0.5"), "finger_radius must be a number, got str '0.5'"),
    (WRONG_TYPE, dict(finger_radius=True), "finger_radius must be a number, got a bool"),
    (WRONG_TYPE, dict(finger_radius=[1.0]), "finger_radius must be a number, got list [1.0]"),
    (WRONG_TYPE, dict(nx="abc"), "nx must be an integer, got str 'abc'"),
    (WRONG_TYPE, dict(backend=3), "backend must be a str, got int 3"),
    (WRONG_TYPE, dict(stroke=object()), "stroke must be"),
    (BAD_INT, dict(nx=-5), "nx = -5 must be a positive integer"),
    (BAD_INT, dict(ntheta=2**80), "ntheta = 1208925819614629174706176 is too large"),
    (NAN, dict(finger_radius=math.nan), "invalid gripper: finger radius NaN must be finite"),
    (NAN, dict(finger_radius=10**400), "finger_radius = 1000"),
    (NAN, dict(x_range=(0, math.nan)), "invalid grid: x range"),
    (CHOICE, dict(backend="fast"), "unknown backend 'fast' (auto, cpu, gpu or reference)"),
]

ANALYZE_FAULTS = [
    (WRONG_TYPE, dict(dv="0.1"), "dv must be a number, got str '0.1'"),
    (WRONG_TYPE, dict(persistence=b"1"), "persistence must be a number, got bytes b'1'"),
    (WRONG_TYPE, dict(max_basins=2.0), "max_basins must be an integer, got float 2.0"),
    (BAD_INT, dict(max_basins=-1), "max_basins = -1 must be at least 1"),
    (BAD_INT, dict(max_basins=2**70), "max_basins = 1180591620717411303424 is too large"),
    (NAN, dict(dv=math.nan), "dv = NaN must be a positive number"),
    (NAN, dict(persistence=math.inf), "persistence = inf must be a non-negative number"),
]

VERIFY_FAULTS = [
    (WRONG_TYPE, dict(seed="1"), "seed must be an integer, got str '1'"),
    (WRONG_TYPE, dict(basins=1.5), "basins must be an integer, got float 1.5"),
    (BAD_INT, dict(seed=-1), "seed = -1 must be an integer from 0 to 18446744073709551615"),
    (BAD_INT, dict(seed=2**64), "seed = 18446744073709551616 must be an integer from 0"),
    (BAD_INT, dict(starts=0), "starts = 0 must be at least 1"),
]


def check(call, message):
    with pytest.raises(formcage.Error) as e:
        call()
    assert str(e.value).startswith(message), str(e.value)
    assert isinstance(e.value, ValueError) and isinstance(e.value, TypeError)


@pytest.mark.parametrize("fault, kw, message", GRID_FAULTS, ids=lambda v: str(v)[:40])
def test_surface_arguments(fault, kw, message):
    check(lambda: formcage.surface(TRI, FINGERS, **{**SMALL, **kw}), message)


@pytest.mark.parametrize("fault, kw, message", GRID_FAULTS + ANALYZE_FAULTS,
                         ids=lambda v: str(v)[:40])
def test_analyze_arguments(fault, kw, message):
    check(lambda: formcage.analyze(TRI, FINGERS, **{**SMALL, **kw}), message)


@pytest.mark.parametrize("fault, kw, message", GRID_FAULTS + ANALYZE_FAULTS + VERIFY_FAULTS,
                         ids=lambda v: str(v)[:40])
def test_verify_arguments(fault, kw, message):
    check(lambda: formcage.verify(TRI, FINGERS, **{**SMALL, **kw}), message)


@pytest.mark.parametrize(
    "fault, kw, message",
    [
        (WRONG_TYPE, dict(name=5), "name must be a str, got int 5"),
        (WRONG_TYPE, dict(units=None, origin=1.0), "origin must be a str, got float 1.0"),
        (WRONG_TYPE, dict(vertices="abc"), "vertices: not an array of numbers"),
        (NAN, dict(vertices=[[0, 0], [math.nan, 1], [1, 0]]),
         "<polygon>: invalid polygon: vertex 1 has a non-finite coordinate"),
        (CHOICE, dict(origin="middle"), "origin 'middle' must be 'centroid' or 'file'"),
    ],
    ids=lambda v: str(v)[:40],
)
def test_part_arguments(fault, kw, message):
    check(lambda: formcage.Part(**{"vertices": TRI, **kw}), message)


@pytest.mark.parametrize(
    "fault, kw, message",
    [
        (WRONG_TYPE, dict(path=3), "path must be a path (a str or os.PathLike), got int 3"),
        (WRONG_TYPE, dict(layer=0), "layer must be a str, got int 0"),
        (WRONG_TYPE, dict(loop=1.5), "loop must be 'largest', a number from 1"),
        (WRONG_TYPE, dict(chord_tol="fine"), "chord_tol must be a number, got str 'fine'"),
        (WRONG_TYPE, dict(units=25.4), "units must be a str, got float 25.4"),
        (BAD_INT, dict(loop=0), "loop = 0: loops are numbered from 1"),
        (BAD_INT, dict(loop=-2), "loop = -2: loops are numbered from 1"),
        (BAD_INT, dict(loop="0"), "loop: loop 0: loops are numbered from 1"),
        (NAN, dict(chord_tol=math.nan), "chord_tol = NaN must be a positive number"),
        (NAN, dict(chord_tol=-1), "chord_tol = -1 must be a positive number"),
        (CHOICE, dict(origin="top"), "origin 'top' must be 'centroid' or 'file'"),
        (PATH, dict(path=""), "path is an empty path"),
        (PATH, dict(path=REPO / "no-such-part.json"), f"path: {REPO / 'no-such-part.json'}: "),
        (PATH, dict(path=REPO), f"path: {REPO} is a folder, not a file"),
    ],
    ids=lambda v: str(v)[:40],
)
def test_load_part_arguments(fault, kw, message):
    check(lambda: formcage.load_part(**{"path": TRI_FILE, **kw}), message)


@pytest.mark.parametrize(
    "fault, kw, message",
    [
        (WRONG_TYPE, dict(px_mm="0.25"), "px_mm must be a number, got str '0.25'"),
        (WRONG_TYPE, dict(threshold="otsu"), "threshold must be a number, got str 'otsu'"),
        (WRONG_TYPE, dict(simplify_px=[1]), "simplify_px must be a number, got list [1]"),
        (WRONG_TYPE, dict(polarity=1), "polarity must be a str, got int 1"),
        (WRONG_TYPE, dict(name=b"x"), "name must be a str, got bytes b'x'"),
        (WRONG_TYPE, dict(channels=None, seed=1.0), "seed must be an integer, got float 1.0"),
        (WRONG_TYPE, dict(part=3), "part must be a formcage.Part or a path to a part file"),
        (WRONG_TYPE, dict(gripper=3.5), "gripper must be a path (a str or os.PathLike)"),
        (BAD_INT, dict(verify=-1), "verify = -1 must be a non-negative integer"),
        (BAD_INT, dict(seed=2**64), "seed = 18446744073709551616 must be an integer from 0"),
        (NAN, dict(px_mm=math.nan), "px_mm = NaN must be a positive number"),
        (NAN, dict(fit_px=math.inf), "fit_px = inf must be a positive number"),
        (NAN, dict(threshold=math.nan), "threshold = NaN must be auto or a number in 0-255"),
        (CHOICE, dict(polarity="grey"), "polarity 'grey': expected auto, dark or light"),
        (CHOICE, dict(channels="hsv"), "channels = \"hsv\": expected 'rgb' or 'bgr'"),
        (CHOICE, dict(backend="npu"), "unknown backend 'npu'"),
        (PATH, dict(gripper=REPO / "no-such-gripper.toml"),
         f"gripper: {REPO / 'no-such-gripper.toml'}: "),
        (PATH, dict(part=REPO / "no-such-part.dxf"), f"part: {REPO / 'no-such-part.dxf'}: "),
        (PATH, dict(part=""), "part must be a formcage.Part or a path"),
    ],
    ids=lambda v: str(v)[:40],
)
def test_plan_arguments(fault, kw, message):
    args = {"px_mm": PLAN_PX_MM, "fingers": FINGERS, **SMALL, **kw}
    check(lambda: formcage.plan(IMAGE, **args), message)


def test_missing_and_unknown_arguments_stay_python_type_errors():
    # Python's own checks of the call, not formcage's: a TypeError, not formcage.Error.
    with pytest.raises(TypeError) as e:
        formcage.surface(TRI)
    assert not isinstance(e.value, formcage.Error)
    with pytest.raises(TypeError) as e:
        formcage.analyze(TRI, FINGERS, nx_samples=5)
    assert not isinstance(e.value, formcage.Error)


# --- None is the default ----------------------------------------------------------------

FUNCTIONS = ["load_part", "surface", "analyze", "verify", "plan"]


def stub_signatures():
    """The type stubs' parameters and defaults, per function (and Part's __init__)."""
    tree = ast.parse((Path(formcage.__file__).parent / "__init__.pyi").read_text())
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and node.name in FUNCTIONS + ["__init__"]:
            a = node.args
            names = [x.arg for x in a.args if x.arg != "self"]
            defaults = [ast.literal_eval(d) for d in a.defaults]
            out[node.name] = (names, dict(zip(names[len(names) - len(defaults):], defaults)))
    return out


@pytest.mark.parametrize("name", FUNCTIONS + ["Part"])
def test_signatures_and_stubs_agree(name):
    obj = getattr(formcage, name)
    sig = inspect.signature(obj)
    names = list(sig.parameters)
    defaults = {k: p.default for k, p in sig.parameters.items()
                if p.default is not inspect.Parameter.empty}
    stub_names, stub_defaults = stub_signatures()["__init__" if name == "Part" else name]
    assert names == stub_names
    assert defaults == stub_defaults
    # Every documented default that is not None is also what None gives (docstring).
    if any(v is not None for v in defaults.values()):
        assert "None" in (obj.__doc__ or ""), name


def test_none_is_the_default_everywhere():
    explicit = formcage.analyze(TRI, FINGERS, finger_radius=0.0, stroke=None, nx=512,
                                ntheta=720, backend="cpu", max_basins=100)
    nones = formcage.analyze(TRI, FINGERS, finger_radius=None, stroke=None, nx=None,
                             ntheta=None, backend="cpu", max_basins=None, dv=None,
                             persistence=None)
    left_out = formcage.analyze(TRI, FINGERS, backend="cpu")
    for r in (nones, left_out):
        assert r["grid"] == explicit["grid"] and r["basins"] == explicit["basins"]
    assert explicit["grid"]["nx"] == 512 and explicit["grid"]["ntheta"] == 720
    a = formcage.Part(TRI, name=None, units=None, origin=None)
    b = formcage.Part(TRI, name="part", units="mm", origin="centroid")
    assert a.to_dict() == b.to_dict()
    p = formcage.load_part(TRI_FILE, origin=None, layer=None, loop=None, chord_tol=None,
                           units=None)
    assert p.to_dict() == formcage.load_part(TRI_FILE).to_dict()


# --- plan takes a drawing with load_part's options ----------------------------------------


def two_part_svg(path: Path) -> Path:
    """The bundled triangle (id "tri") and a small square (id "dot") far from it, in mm:
    a drawing with two outer loops, which needs a loop choice."""
    verts = formcage.load_part(TRI_FILE, origin="file").vertices
    # SVG's y points down; the drawing's y up from the page's lower-left corner.
    tri = " ".join(f"{x:g},{200 - y:g}" for x, y in verts)
    path.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" width="200mm" height="200mm" '
        'viewBox="0 0 200 200">'
        f'<polygon id="tri" points="{tri}"/>'
        '<polygon id="dot" points="150,20 160,20 160,30 150,30"/></svg>'
    )
    return path


def test_plan_reads_a_drawing_with_load_parts_options(tmp_path):
    svg = two_part_svg(tmp_path / "two.svg")
    img = triangle_image()
    with pytest.raises(formcage.Error, match=re.escape('loop="largest"')):
        formcage.plan(img, px_mm=PLAN_PX_MM, part=svg, **PLAN_KW)
    loaded = formcage.load_part(svg, loop="tri", chord_tol=0.01)
    by_part = formcage.plan(img, px_mm=PLAN_PX_MM, part=loaded, **PLAN_KW)
    for choice in ("tri", "largest"):
        by_path = formcage.plan(img, px_mm=PLAN_PX_MM, part=svg, loop=choice,
                                chord_tol=0.01, **PLAN_KW)
        assert by_path["grasp"] is not None
        assert by_path["grasp"] == by_part["grasp"], choice
    # The drawing options belong to a path: with a loaded Part they are refused.
    with pytest.raises(formcage.Error, match="^layer: a drawing option"):
        formcage.plan(img, px_mm=PLAN_PX_MM, part=loaded, layer="0", **PLAN_KW)
    with pytest.raises(formcage.Error, match="^chord_tol: a drawing option"):
        formcage.plan(img, px_mm=PLAN_PX_MM, chord_tol=0.1, **PLAN_KW)
    with pytest.raises(formcage.Error, match="^units must be a str"):
        formcage.plan(img, px_mm=PLAN_PX_MM, part=svg, loop="tri", units=1, **PLAN_KW)


# --- a build without the GPU backend ------------------------------------------------------


@pytest.mark.skipif(formcage.HAS_GPU, reason="this build has the GPU backend")
def test_a_build_without_the_gpu_backend_says_so():
    for call in (
        lambda: formcage.surface(TRI, FINGERS, nx=24, ntheta=24, backend="gpu"),
        lambda: formcage.analyze(TRI, FINGERS, nx=24, ntheta=24, backend="GPU"),
        lambda: formcage.plan(IMAGE, px_mm=1.0, fingers=FINGERS, backend="gpu"),
    ):
        check(call, "backend = 'gpu': this build of the formcage package has no GPU backend")
    with pytest.raises(formcage.Error) as e:
        formcage.verify(TRI, FINGERS, nx=24, ntheta=24, backend="gpu")
    assert 'MATURIN_PEP517_ARGS="--features gpu" pip install ./python' in str(e.value)
    # "auto" computes on the CPU path, quietly: the CPU backend's surface.
    auto, _ = formcage.surface(TRI, FINGERS, nx=24, ntheta=24, backend="auto")
    cpu, _ = formcage.surface(TRI, FINGERS, nx=24, ntheta=24, backend="cpu")
    assert np.array_equal(auto, cpu)
