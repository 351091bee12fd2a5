"""The formcage Python package against the formcage CLI: the same surfaces bit for bit
(CPU backend), the same report.json, the same one-line errors; arrays handed over without
a copy; the GIL released while computing; the README's Python examples run.

The CLI binary is $FORMCAGE_BIN, else the newest of target/{release,debug}/formcage
(under $CARGO_TARGET_DIR when set). Needs Python 3.11+ (tomllib reads the gripper files).
"""

import json
import os
import re
import shutil
import subprocess
import sys
import threading
import time
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

import formcage

REPO = Path(__file__).resolve().parents[2]
PARTS = ["triangle", "five_edge", "convex39", "concave", "rectangle"]
GRID = {"nx": 96, "ntheta": 120}


def formcage_bin() -> str:
    env = os.environ.get("FORMCAGE_BIN")
    if env:
        return env
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    found = [p for p in (target / d / "formcage" for d in ("release", "debug")) if p.exists()]
    if not found:
        pytest.fail("no formcage binary: run `cargo build` or set FORMCAGE_BIN")
    return str(max(found, key=lambda p: p.stat().st_mtime))


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [formcage_bin(), *args], capture_output=True, text=True, timeout=300
    )


def cli_error(*args: str) -> str:
    """The CLI's one error line, without the `formcage: error: ` prefix."""
    r = cli(*args)
    assert r.returncode == 1, r
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith("formcage: error: "), r.stderr
    return line[len("formcage: error: ") :]


def gripper(name: str) -> dict:
    return tomllib.loads((REPO / "assets" / "grippers" / f"{name}.toml").read_text())


def part_file(name: str) -> Path:
    return REPO / "assets" / "parts" / f"{name}.json"


def cli_surface(tmp_path: Path, *args: str):
    out = tmp_path / "cli"
    r = cli("surface", *args, "--backend", "cpu", "--outputs", "npy,json", "--out", str(out))
    assert r.returncode == 0, r.stderr
    meta = json.loads((out / "surface.json").read_text())
    return np.load(out / "surface.npy"), meta


def assert_bits_equal(a: np.ndarray, b: np.ndarray) -> None:
    assert a.dtype == b.dtype == np.float32 and a.shape == b.shape
    differ = a.view(np.uint32) != b.view(np.uint32)
    assert not differ.any(), f"{differ.sum()} cells differ, first at {np.argwhere(differ)[0]}"


def meta_axes(meta: dict) -> dict:
    return {**meta["axes"], "dx": meta["dx"], "dtheta": meta["dtheta"]}


# --- results equal to the CLI's ---------------------------------------------------------


@pytest.mark.parametrize("name", PARTS)
def test_surface_equals_cli_bit_for_bit(tmp_path, name):
    g = gripper(name)
    ref, meta = cli_surface(
        tmp_path,
        "--object", str(part_file(name)),
        "--gripper", str(REPO / "assets" / "grippers" / f"{name}.toml"),
        "--nx", str(GRID["nx"]), "--ntheta", str(GRID["ntheta"]),
    )
    part = formcage.load_part(part_file(name))
    G, axes = formcage.surface(
        part, g["fingers"], finger_radius=g.get("finger_radius", 0.0),
        stroke=g.get("stroke"), backend="cpu", **GRID,
    )
    assert_bits_equal(G, ref)
    assert axes == meta_axes(meta)
    assert part.to_dict() == meta["object"]
    # Some cells escape and some do not: the comparison covered both kinds of value.
    assert np.isinf(G).any() and np.isfinite(G).any()


def test_raw_vertices_radius_stroke_and_range_equal_cli(tmp_path):
    # Vertices given as a list (clockwise, so formcage reverses them) with the centroid
    # origin, as the CLI reads the same file; finger discs, a stroke and an x range.
    verts = json.loads(part_file("concave").read_text())["vertices"][::-1]
    path = tmp_path / "cw.json"
    path.write_text(json.dumps({"name": "cw", "vertices": verts}))
    ref, meta = cli_surface(
        tmp_path, "--object", str(path), "--fingers=-12,12,-8,8", "--finger-radius", "1.5",
        "--stroke", "2:40", "--x-range=-50:45", "--nx", "80", "--ntheta", "90",
    )
    G, axes = formcage.surface(
        verts, [-12, 12, -8, 8], finger_radius=1.5, stroke=(2, 40), x_range=(-50, 45),
        nx=80, ntheta=90, backend="cpu",
    )
    assert_bits_equal(G, ref)
    assert axes == meta_axes(meta)
    assert meta["object"]["reversed"] is True
    # The same stroke given as the CLI's text.
    G2, _ = formcage.surface(verts, [-12, 12, -8, 8], finger_radius=1.5, stroke="2:40",
                             x_range=(-50, 45), nx=80, ntheta=90, backend="cpu")
    assert_bits_equal(G2, ref)


def test_origin_file_equals_cli(tmp_path):
    ref, meta = cli_surface(
        tmp_path, "--object", str(part_file("triangle")), "--origin", "file",
        "--fingers=0,40,10,30", "--nx", "64", "--ntheta", "72",
    )
    part = formcage.load_part(part_file("triangle"), origin="file")
    assert part.origin_shift == (0.0, 0.0)
    G, axes = formcage.surface(part, [0, 40, 10, 30], nx=64, ntheta=72, backend="cpu")
    assert_bits_equal(G, ref)
    assert axes == meta_axes(meta)
    # Part(...) from the file's vertices is the same part as load_part's.
    raw = json.loads(part_file("triangle").read_text())["vertices"]
    G3, _ = formcage.surface(formcage.Part(raw, origin="file"), [0, 40, 10, 30],
                             nx=64, ntheta=72, backend="cpu")
    assert_bits_equal(G3, ref)


@pytest.mark.parametrize("name", ["triangle", "concave"])
def test_analyze_equals_cli_report(tmp_path, name):
    g = gripper(name)
    r = cli(
        "analyze", "--object", str(part_file(name)),
        "--gripper", str(REPO / "assets" / "grippers" / f"{name}.toml"),
        "--backend", "cpu", "--nx", "128", "--ntheta", "160", "--json",
        "--out", str(tmp_path / "cli"),
    )
    assert r.returncode == 0, r.stderr
    ref = json.loads(r.stdout)
    report = formcage.analyze(
        formcage.load_part(part_file(name)), g["fingers"],
        finger_radius=g.get("finger_radius", 0.0), backend="cpu", nx=128, ntheta=160,
    )
    assert list(report) == [
        "schema_version", "part", "gripper", "grid", "persistence_tolerance",
        "dropped_minima", "omitted_basins", "omitted", "screened", "border_escape",
        "notes", "basins", "cages",
    ]
    assert report == ref
    assert report == json.loads((tmp_path / "cli" / "report.json").read_text())
    assert report["basins"], "the bundled part has at least one basin"
    # The certified finger tolerance: on every V-bottom in form closure, null elsewhere.
    for b in report["basins"]:
        secure = b["bottom"] == "v" and b["form_closure"]["closed"] and not b.get("marginal")
        assert (b["finger_tolerance"] is not None) == secure, b["min"]
    certified = [b["finger_tolerance"] for b in report["basins"]
                 if b["finger_tolerance"] and b["finger_tolerance"]["mm"] is not None]
    assert certified, "a bundled part has a certified grasp"
    for t in certified:
        assert t["mm"] > 0 and t["limit"]["reason"] and len(t["limit"]["direction"]) == 4


def test_analyze_options_reach_the_analysis():
    part = formcage.load_part(part_file("triangle"))
    kw = dict(backend="cpu", nx=128, ntheta=160)
    full = formcage.analyze(part, [-10, 10, -10, 10], **kw)
    assert len(full["basins"]) >= 2
    one = formcage.analyze(part, [-10, 10, -10, 10], max_basins=1, **kw)
    assert len(one["basins"]) == 1 and one["omitted_basins"] == len(full["basins"]) - 1
    tol = formcage.analyze(part, [-10, 10, -10, 10], persistence=0.25, **kw)
    assert tol["persistence_tolerance"] == 0.25


def test_verify_equals_cli_verify(tmp_path):
    name = "triangle"
    g = gripper(name)
    grid = ("--backend", "cpu", "--nx", "256", "--ntheta", "360")
    r = cli(
        "verify", "--object", str(part_file(name)),
        "--gripper", str(REPO / "assets" / "grippers" / f"{name}.toml"),
        *grid, "--starts", "2", "--seed", "3", "--json", "--out", str(tmp_path / "cli"),
    )
    assert r.returncode == 0, r.stderr
    ref = json.loads(r.stdout)
    kw = dict(finger_radius=g.get("finger_radius", 0.0), backend="cpu", nx=256, ntheta=360,
              starts=2, seed=3)
    report, verification = formcage.verify(formcage.load_part(part_file(name)), g["fingers"], **kw)
    assert list(verification) == ["schema_version", "engine", "squeezes", "summary"]
    assert verification == ref
    assert verification == json.loads((tmp_path / "cli" / "verify.json").read_text())
    assert report == json.loads((tmp_path / "cli" / "report.json").read_text())
    assert report["verification"] == verification["summary"]
    assert len(verification["squeezes"]) == 2 * len(report["basins"])
    # Deterministic per seed; another seed, other starts; basins limits the basins checked.
    assert formcage.verify(formcage.load_part(part_file(name)), g["fingers"], **kw) == (
        report, verification)
    _, one = formcage.verify(formcage.load_part(part_file(name)), g["fingers"],
                             **{**kw, "basins": 1})
    assert len(one["squeezes"]) == 2


# --- errors: ValueError with the CLI's message ------------------------------------------


def test_bad_polygon_file_raises_the_cli_message(tmp_path):
    path = tmp_path / "bowtie.json"
    path.write_text(json.dumps({"vertices": [[0, 0], [1, 1], [1, 0], [0, 1]]}))
    expected = cli_error("surface", "--object", str(path), "--fingers=-1,1,-1,1",
                         "--out", str(tmp_path / "o"))
    assert "invalid polygon: edges 0 and 2 cross" in expected
    with pytest.raises(formcage.Error) as e:
        formcage.load_part(path)
    assert str(e.value) == expected
    assert isinstance(e.value, ValueError)


def test_load_part_takes_the_drawing_options_of_the_cli(tmp_path):
    sheet = REPO / "tests/fixtures/cad/public/ezdxf_forms.dxf"
    # A sheet of 23 parts: refused without a choice, with the CLI's message, whose advice
    # names load_part's keyword instead of the flag (and leaves out `import --all`).
    expected = cli_error("surface", "--object", str(sheet), "--fingers=-1,1,-1,1")
    with pytest.raises(formcage.Error) as e:
        formcage.load_part(sheet)
    flags = "--loop largest, --loop N or --loop HANDLE, or import each with import --all"
    assert flags in expected
    assert str(e.value) == expected.replace(
        flags, 'loop="largest", loop=N or loop="HANDLE"')
    out = tmp_path / "largest.json"
    subprocess.run([formcage_bin(), "import", str(sheet), "--loop", "largest",
                    "--chord-tol", "0.05", "--out", str(out)], check=True, capture_output=True)
    cli = formcage.load_part(out, origin="file")
    for loop in ("largest", 7, "7", "id:55"):
        part = formcage.load_part(sheet, origin="file", loop=loop, chord_tol=0.05)
        assert np.array_equal(np.asarray(part.vertices), np.asarray(cli.vertices)), loop
    unitless = REPO / "tests/fixtures/cad/public/ezdxf_cc_dxflib.dxf"
    assert formcage.load_part(unitless, units="in").units == "in"
    with pytest.raises(formcage.Error):
        formcage.load_part(sheet, loop=0)


def test_missing_file_raises_the_cli_message_naming_the_parameter(tmp_path):
    path = tmp_path / "missing.json"
    expected = cli_error("surface", "--object", str(path), "--fingers=-1,1,-1,1")
    with pytest.raises(ValueError) as e:
        formcage.load_part(str(path))
    # A file that cannot be opened names the parameter first.
    assert str(e.value) == f"path: {expected}"


def test_bad_gripper_and_grid_raise_the_cli_messages(tmp_path):
    tri = str(part_file("triangle"))
    part = formcage.load_part(tri)
    cases = [
        (["--fingers=-10,10,-10,10", "--finger-radius=-1"], dict(finger_radius=-1.0)),
        (["--fingers=-10,10,-10,10", "--stroke", "5:2"], dict(stroke=(5, 2))),
        (["--fingers=-10,10,-10,10", "--nx", "1"], dict(nx=1)),
        (["--fingers=-10,inf,-10,10"], dict(fingers=[-10, np.inf, -10, 10])),
    ]
    for flags, kw in cases:
        expected = cli_error("surface", "--object", tri, *flags, "--out", str(tmp_path / "o"))
        with pytest.raises(formcage.Error) as e:
            formcage.surface(part, **{"fingers": [-10, 10, -10, 10], **kw})
        # The CLI may name its flag first (`--stroke: invalid gripper: ...`).
        assert expected == str(e.value) or expected == f"--stroke: {e.value}", flags


BOWTIE = [[0, 0], [1, 1], [1, 0], [0, 1]]


@pytest.mark.parametrize(
    "vertices, fingers, kw, message",
    [
        (BOWTIE, [-1, 1, -1, 1], {},
         "<polygon>: invalid polygon: edges 0 and 2 cross at (0.500000, 0.500000)"),
        ([[0, 0], [float("nan"), 1], [1, 0]], [-1, 1, -1, 1], {},
         "<polygon>: invalid polygon: vertex 1 has a non-finite coordinate (NaN, 1)"),
        ([[0, 0], [1, 0], [2, 0]], [-1, 1, -1, 1], {},
         "<polygon>: invalid polygon: zero area"),
        ([[0, 0], [1, 0]], [-1, 1, -1, 1], {},
         "<polygon>: invalid polygon: only 2 distinct vertices"),
        (np.zeros((3, 3)), [-1, 1, -1, 1], {},
         "vertices must have shape (N, 2) (one x, y row per vertex), got shape (3, 3)"),
        ([0, 0, 1, 0, 0, 1], [-1, 1, -1, 1], {},
         "vertices must have shape (N, 2) (one x, y row per vertex), got shape (6,)"),
        ([[0, 0], [1]], [-1, 1, -1, 1], {}, "vertices: not an array of numbers"),
        ("abc", [-1, 1, -1, 1], {}, "vertices: not an array of numbers"),
        ([[0, 0], [1, 0], [0, 1]], [-1, 1, 1], {},
         "fingers must be 4 numbers F1, F2 (upper plate), F3, F4 (lower plate), got shape (3,)"),
        ([[0, 0], [1, 0], [0, 1]], [[-1, 1], [-1, 1]], {},
         "fingers must be 4 numbers F1, F2 (upper plate), F3, F4 (lower plate), got shape (2, 2)"),
        ([[0, 0], [1, 0], [0, 1]], [-1, float("nan"), -1, 1], {}, "invalid gripper"),
        ([[0, 0], [1, 0], [0, 1]], [-1, 1, -1, 1], dict(x_range=(0, 1, 2)),
         "x_range must be 2 numbers (MIN, MAX), got shape (3,)"),
        ([[0, 0], [1, 0], [0, 1]], [-1, 1, -1, 1], dict(x_range=(1, -1)),
         "invalid grid: x range 1:-1 must be finite with MIN < MAX"),
        ([[0, 0], [1, 0], [0, 1]], [-1, 1, -1, 1], dict(nx=-5), "nx = -5 must be a positive integer"),
        ([[0, 0], [1, 0], [0, 1]], [-1, 1, -1, 1], dict(stroke=[1, 2, 3]),
         "invalid gripper: stroke needs [MIN] or [MIN, MAX], got 3 values"),
        ([[0, 0], [1, 0], [0, 1]], [-1, 1, -1, 1], dict(stroke={"a": 1}), "stroke must be"),
    ],
)
def test_errors_raise_value_error(vertices, fingers, kw, message):
    with pytest.raises(formcage.Error) as e:
        formcage.surface(vertices, fingers, **{"nx": 16, "ntheta": 16, "backend": "cpu", **kw})
    assert isinstance(e.value, ValueError)
    assert str(e.value).startswith(message), str(e.value)


@pytest.mark.parametrize(
    "kw, message",
    [
        (dict(max_basins=0), "max_basins = 0 must be at least 1"),
        (dict(dv=-1.0), "dv = -1 must be a positive number"),
        (dict(persistence=float("nan")), "persistence = NaN must be a non-negative number"),
        (dict(backend="bogus"), "unknown backend 'bogus' (auto, cpu, gpu or reference)"),
    ],
)
def test_analyze_errors(kw, message):
    with pytest.raises(formcage.Error, match=re.escape(message)):
        formcage.analyze([[0, 0], [1, 0], [0, 1]], [-1, 1, -1, 1], nx=32, ntheta=32, **kw)


@pytest.mark.parametrize(
    "kw, message",
    [
        (dict(starts=0), "starts = 0 must be at least 1"),
        (dict(basins=-1), "basins = -1 must be at least 1"),
        (dict(basins=0), "basins = 0 must be at least 1"),
        (dict(max_basins=0), "max_basins = 0 must be at least 1"),
        (dict(backend="bogus"), "unknown backend 'bogus' (auto, cpu, gpu or reference)"),
    ],
)
def test_verify_errors(kw, message):
    with pytest.raises(formcage.Error, match=re.escape(message)):
        formcage.verify([[0, 0], [1, 0], [0, 1]], [-1, 1, -1, 1], nx=32, ntheta=32, **kw)


def test_verify_bad_gripper_raises_the_cli_message(tmp_path):
    tri = str(part_file("triangle"))
    expected = cli_error("verify", "--object", tri, "--fingers=-10,10,-10,10",
                         "--finger-radius=-1", "--out", str(tmp_path / "o"))
    with pytest.raises(formcage.Error) as e:
        formcage.verify(formcage.load_part(tri), [-10, 10, -10, 10], finger_radius=-1.0)
    assert isinstance(e.value, ValueError)
    assert str(e.value) == expected


def test_part_checks_and_warnings(tmp_path):
    with pytest.raises(formcage.Error, match="origin 'middle' must be 'centroid' or 'file'"):
        formcage.Part([[0, 0], [1, 0], [0, 1]], origin="middle")
    path = tmp_path / "dup.json"
    path.write_text(json.dumps({"name": "dup", "units": "in",
                                "vertices": [[0, 0], [2, 0], [2, 0], [0, 2]]}))
    with pytest.warns(UserWarning, match="dup.json: vertex 2 repeats vertex 1 and was dropped"):
        part = formcage.load_part(path)
    assert (part.name, part.units, part.reversed) == ("dup", "in", False)
    assert part.warnings == ["vertex 2 repeats vertex 1 and was dropped"]
    assert part.vertices.shape == (3, 2) and part.vertices.dtype == np.float64
    assert np.allclose(part.vertices.mean(axis=0), 0)  # a triangle's centroid: the origin
    cw = formcage.Part([[0, 0], [0, 2], [2, 0]], name="cw")
    assert cw.reversed and repr(cw) == 'Part(name="cw", units="mm", 3 vertices)'


# --- arrays without copies, the GIL released --------------------------------------------


def test_surface_array_is_handed_over_without_a_copy():
    G, axes = formcage.surface([[0, 0], [4, 0], [0, 3]], [-2, 2, -2, 2], nx=40, ntheta=30,
                               backend="cpu")
    assert G.shape == (30, 40) and G.dtype == np.float32
    # The data is the Rust Vec's: numpy does not own it; its base (the Rust container, not
    # another array) does.
    assert not G.flags.owndata
    assert G.base is not None and not isinstance(G.base, np.ndarray)
    assert G.flags.c_contiguous and G.flags.writeable
    G[0, 0] = 7.0  # writeable, as documented
    assert G[0, 0] == 7.0
    assert axes["nx"] == 40 and axes["ntheta"] == 30
    assert axes["dtheta"] == 2 * np.pi / 30


def test_gil_is_released_while_computing():
    # A Python thread ticks while the main thread computes; with the GIL held for the whole
    # call it could not tick until the call returned.
    part = formcage.load_part(part_file("convex39"))
    fingers = gripper("convex39")["fingers"]
    nx = 256
    while True:
        t0 = time.perf_counter()
        formcage.surface(part, fingers, nx=nx, ntheta=720, backend="reference")
        if time.perf_counter() - t0 >= 0.4 or nx >= 1 << 16:
            break
        nx *= 2
    ticks, done = [], threading.Event()

    def tick():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.002)

    t = threading.Thread(target=tick)
    t.start()
    time.sleep(0.05)
    start = time.perf_counter()
    formcage.surface(part, fingers, nx=nx, ntheta=720, backend="reference")
    end = time.perf_counter()
    done.set()
    t.join()
    during = [s for s in ticks if start <= s <= end]
    gaps = np.diff([start, *during, end])
    assert end - start >= 0.3
    assert gaps.max() < 0.5 * (end - start), (gaps.max(), end - start)


# --- the README's Python examples --------------------------------------------------------


def readme_python_blocks() -> list[str]:
    text = (REPO / "README.md").read_text()
    section = text.split("\n## Python\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, re.S)


def test_readme_plot_example_runs(tmp_path):
    pytest.importorskip("matplotlib")
    block = readme_python_blocks()[0]
    assert len(block.strip().splitlines()) == 5, "the README promises five lines"
    (tmp_path / "assets").symlink_to(REPO / "assets")
    r = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, capture_output=True,
                       text=True, env={**os.environ, "MPLBACKEND": "Agg"}, timeout=300)
    assert r.returncode == 0, r.stderr
    png = tmp_path / "concave.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_readme_shard_example_covers_every_part_once(tmp_path):
    block = readme_python_blocks()[1]
    (tmp_path / "parts").mkdir()
    for name in PARTS:
        shutil.copy(part_file(name), tmp_path / "parts")
    written = {}
    for i in range(2):
        env = {**os.environ, "SLURM_ARRAY_TASK_ID": str(i), "SLURM_ARRAY_TASK_COUNT": "2"}
        before = set((tmp_path / "out").glob("*.json")) if (tmp_path / "out").exists() else set()
        r = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, capture_output=True,
                           text=True, env=env, timeout=600)
        assert r.returncode == 0, r.stderr
        written[i] = set((tmp_path / "out").glob("*.json")) - before
    # Shard i took the sorted parts k with k mod 2 = i, the rule of `batch --shard I/N`.
    names = sorted(f"{n}.json" for n in PARTS)
    for i in range(2):
        assert sorted(p.name for p in written[i]) == names[i::2]
    # Each report is the part's analysis.
    one = json.loads((tmp_path / "out" / "triangle.json").read_text())
    assert one["part"]["name"] == "triangle" and one["schema_version"] == 2


@pytest.mark.parametrize("starts", [10**12, 2**63 - 1])
def test_verify_starts_beyond_memory_raise_formcage_error(starts):
    # A triangle in a V-bottom between fingers at -0.3, 0.3: there is a basin to verify.
    with pytest.raises(formcage.Error, match="MiB are available"):
        formcage.verify([[-1, -0.6], [1, -0.6], [0.1, 1]], [-0.3, 0.3, -0.3, 0.3],
                        nx=64, ntheta=72, starts=starts)


# --- plan: from an image in memory ------------------------------------------------------

PLAN_PX_MM = 0.25


def render_polygon(poly, w, h, fg=40.0, bg=210.0, sub=8):
    """`poly` (pixel u, v) filled even-odd, anti-aliased over sub x sub samples a pixel,
    as a (h, w) uint8 image."""
    us = (np.arange(w * sub) + 0.5) / sub
    vs = (np.arange(h * sub) + 0.5) / sub
    u, v = np.meshgrid(us, vs)
    inside = np.zeros(u.shape, bool)
    for k in range(len(poly)):
        (x0, y0), (x1, y1) = poly[k], poly[(k + 1) % len(poly)]
        if y0 == y1:
            continue
        cross = (y0 <= v) != (y1 <= v)
        xi = x0 + (v - y0) / (y1 - y0) * (x1 - x0)
        inside ^= cross & (u < xi)
    cover = inside.reshape(h, sub, w, sub).mean(axis=(1, 3))
    return np.round(bg + (fg - bg) * cover).astype(np.uint8)


def write_png(path: Path, img: np.ndarray) -> None:
    """A grey 8-bit PNG, without an imaging library."""
    import struct
    import zlib

    h, w = img.shape
    raw = b"".join(b"\x00" + img[r].tobytes() for r in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(tag + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", crc)

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )


def triangle_image() -> np.ndarray:
    """The bundled triangle at 25 degrees, 4 px per mm, dark on light."""
    part = formcage.load_part(REPO / "assets" / "parts" / "triangle.json")
    verts = part.vertices
    diameter = max(np.hypot(*(a - b)) for a in verts for b in verts)
    side = int(np.ceil(diameter / PLAN_PX_MM * 1.4)) + 20
    a = np.radians(25.0)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    world = verts @ rot.T + [side / 2 * PLAN_PX_MM, -side / 2 * PLAN_PX_MM]
    px = np.column_stack([world[:, 0] / PLAN_PX_MM, -world[:, 1] / PLAN_PX_MM])
    return render_polygon(px.tolist(), side, side)


PLAN_KW = {"fingers": [-10, 10, -10, 10], "nx": 128, "ntheta": 180, "backend": "cpu"}


def test_plan_equals_cli_plan_json(tmp_path):
    img = triangle_image()
    write_png(tmp_path / "tri.png", img)
    r = cli("plan", "--image", str(tmp_path / "tri.png"), "--px-mm", str(PLAN_PX_MM),
            "--fingers", "-10,10,-10,10", "--nx", "128", "--ntheta", "180",
            "--backend", "cpu", "--out", str(tmp_path / "out"))
    assert r.returncode == 0, r.stderr
    want = json.loads((tmp_path / "out" / "plan.json").read_text())
    got = formcage.plan(img, px_mm=PLAN_PX_MM, name=str(tmp_path / "tri.png"), **PLAN_KW)
    assert got["grasp"] is not None
    assert got == want


def test_plan_reads_every_layout_alike():
    img = triangle_image()
    base = formcage.plan(img, px_mm=PLAN_PX_MM, **PLAN_KW)
    rgb = np.stack([img] * 3, axis=-1)
    rgba = np.concatenate([rgb, np.full(img.shape + (1,), 255, np.uint8)], axis=-1)
    for layout in [
        np.asfortranarray(img),
        img.astype(np.uint16) * 257,
        img.astype(np.float32) / 255,
        img.astype(np.float64) / 255,
        rgb,
        rgb[:, :, ::-1],
        rgba,
        np.pad(img, 1)[1:-1, 1:-1],
    ]:
        p = formcage.plan(layout, px_mm=PLAN_PX_MM, **PLAN_KW)
        assert p["grasp"]["basin"] == base["grasp"]["basin"]
        for k in ("x", "theta", "g"):
            assert p["grasp"][k] == pytest.approx(base["grasp"][k], abs=1e-3), layout.dtype
        assert p["gripper"]["x_mm"] == pytest.approx(base["gripper"]["x_mm"], abs=1e-2)


def test_plan_verify_squeezes_into_the_grasp():
    p = formcage.plan(triangle_image(), px_mm=PLAN_PX_MM, verify=4, **PLAN_KW)
    assert p["verify"]["squeezes"] == 5
    assert p["verify"]["ok"] == 5, p["verify"]
    assert p["verify"]["start_ok"]


@pytest.mark.parametrize(
    "image, kw, message",
    [
        (np.zeros((64, 64), np.complex64), {}, "complex numbers are not pixels"),
        (np.full((64, 64), 200.0), {}, "float images are read on 0..1"),
        (np.zeros((64, 64, 2), np.uint8), {}, "shape"),
        (np.zeros((64, 64), np.int64), {}, "dtype"),
        ([[0, 1], [1, 0]], {}, "numpy array"),
        (np.full((64, 64), 200, np.uint8), {"homography": np.eye(3)}, "exactly one"),
        (np.full((64, 64), 200, np.uint8), {"threshold": 300}, "threshold = 300"),
        (np.full((64, 64), 200, np.uint8), {"channels": "hsv"}, "channels"),
        (np.full((64, 64), 200, np.uint8), {}, "part"),
    ],
)
def test_plan_errors_raise_formcage_error(image, kw, message):
    args = {"px_mm": PLAN_PX_MM, **PLAN_KW, **kw}
    with pytest.raises(formcage.Error, match=re.escape(message)):
        formcage.plan(image, **args)


def test_plan_without_fingers_raises_formcage_error():
    with pytest.raises(formcage.Error, match="give the fingers"):
        formcage.plan(triangle_image(), px_mm=PLAN_PX_MM)


def test_complex_vertices_raise_formcage_error():
    with pytest.raises(formcage.Error, match="complex numbers are not coordinates"):
        formcage.Part(np.array([[0, 0], [1, 0], [0, 1j]]))
