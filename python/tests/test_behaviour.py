"""The package as a Python user meets it: Ctrl-C stops a long call within 0.5 s, every bad
argument raises formcage.Error naming the parameter, messages advise this package's
keywords (not the command line's flags), and importing from the source folder says what
to do.
"""

import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import formcage

REPO = Path(__file__).resolve().parents[2]
PUBLIC = REPO / "tests" / "fixtures" / "cad" / "public"
TRI = [[0, 0], [4, 0], [1, 3]]
FINGERS = [-1, 1, -1, 1]

# --- Ctrl-C ---------------------------------------------------------------------------

# The child starts a call that runs for seconds, reports when it began, and reports the
# KeyboardInterrupt with the monotonic clock (one clock for every process on Linux), then
# checks that the package still works.
CHILD = textwrap.dedent(
    """
    import os, signal, sys, time
    import formcage
    # Python's own Ctrl-C handler, also where the child was started with SIGINT ignored
    # (a background job of a non-interactive shell).
    signal.signal(signal.SIGINT, signal.default_int_handler)
    kw = eval(sys.argv[1])
    part = formcage.load_part({part!r})
    fingers = [-15, 15, -15, 15]
    formcage.surface(part, fingers, nx=16, ntheta=16, backend="cpu")  # warm up
    print("started", time.monotonic(), flush=True)
    t0 = time.monotonic()
    try:
        formcage.analyze(part, fingers, **kw)
        print("finished", time.monotonic() - t0, flush=True)
    except KeyboardInterrupt:
        print("interrupted", time.monotonic(), flush=True)
    G, _ = formcage.surface(part, fingers, nx=16, ntheta=16, backend="cpu")
    print("again", G.shape, sorted(os.listdir(".")), flush=True)
    """
).format(part=str(REPO / "assets" / "parts" / "convex39.json"))


def interrupt_after(tmp_path, kw, delay=1.0):
    """Runs the child's analyze(**kw), sends SIGINT `delay` s after it began; returns the
    latency from the signal to the KeyboardInterrupt, in seconds, and the child's output."""
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    work = tmp_path / "work"
    work.mkdir()
    child = subprocess.Popen(
        [sys.executable, str(script), repr(kw)], cwd=work, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
    )
    try:
        line = child.stdout.readline().split()
        assert line and line[0] == "started", (line, child.stderr.read())
        time.sleep(max(0.0, float(line[1]) + delay - time.monotonic()))
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=120)
    finally:
        child.kill()
    lines = out.splitlines()
    assert child.returncode == 0, (out, err)
    assert lines[0].split()[0] == "interrupted", f"the call ended before the signal: {out}"
    latency = float(lines[0].split()[1]) - sent
    # The package works after the interrupt, and the call wrote nothing.
    assert lines[1] == "again (16, 16) []", out
    return latency


@pytest.mark.parametrize(
    "where, delay, kw",
    [
        # The reference evaluator: 1-2 M cells/s on this part, so the call takes seconds
        # and the signal lands in the surface's rows.
        ("surface rows", 1.0, dict(nx=2048, ntheta=2048, backend="reference")),
        # The CPU path evaluates this grid in about a second, the analysis takes seconds
        # more: the signal lands in the analysis.
        ("analysis", 1.5, dict(nx=6144, ntheta=6144, backend="cpu")),
    ],
)
def test_ctrl_c_raises_keyboard_interrupt_within_half_a_second(tmp_path, where, delay, kw):
    latency = interrupt_after(tmp_path, kw, delay)
    print(f"Ctrl-C latency ({where}): {latency * 1000:.0f} ms")
    assert latency < 0.5, f"{where}: KeyboardInterrupt {latency:.3f} s after SIGINT"


# --- argument errors name the parameter -----------------------------------------------


@pytest.mark.parametrize(
    "kw, message",
    [
        (dict(seed=-1), "seed = -1 must be an integer from 0 to 18446744073709551615"),
        (dict(seed=2**64), "seed = 18446744073709551616 must be an integer from 0"),
        (dict(seed=1.5), "seed must be an integer, got float 1.5"),
        (dict(nx=-5), "nx = -5 must be a positive integer"),
        (dict(ntheta=0), "ntheta = 0 must be a positive integer"),
        (dict(nx=2.5), "nx must be an integer, got float 2.5"),
        (dict(nx="64"), "nx must be an integer, got str '64'"),
        (dict(nx=True), "nx must be an integer, got a bool"),
        (dict(nx=2**70), "nx = 1180591620717411303424 is too large"),
        (dict(nx=2**200), "nx = 1606938044258990275541962092341162602522202993782792835301376 is out of range"),
        (dict(starts=-1), "starts = -1 must be at least 1"),
        (dict(starts=2**70), "starts = 1180591620717411303424 is too large"),
        (dict(basins=-1), "basins = -1 must be at least 1"),
        (dict(max_basins=-2), "max_basins = -2 must be at least 1"),
        (dict(max_basins=np.float64(3)), "max_basins must be an integer, got float64"),
    ],
)
def test_integer_arguments_raise_formcage_error_naming_them(kw, message):
    with pytest.raises(formcage.Error) as e:
        formcage.verify(TRI, FINGERS, **{"nx": 32, "ntheta": 32, "backend": "cpu", **kw})
    assert str(e.value).startswith(message), str(e.value)


def test_numpy_integers_are_integers():
    G, axes = formcage.surface(TRI, FINGERS, nx=np.int64(24), ntheta=np.uint16(20),
                               backend="cpu")
    assert G.shape == (20, 24)


@pytest.mark.parametrize(
    "kw, message",
    [
        (dict(seed=-1), "seed = -1 must be an integer from 0"),
        (dict(verify=-1), "verify = -1 must be a non-negative integer"),
        (dict(nx=-5), "nx = -5 must be a positive integer"),
        (dict(ntheta=1.0), "ntheta must be an integer, got float 1.0"),
    ],
)
def test_plan_integer_arguments(kw, message):
    with pytest.raises(formcage.Error, match="^" + message):
        formcage.plan(np.zeros((8, 8)), px_mm=1.0, fingers=FINGERS, **kw)


# --- messages in this package's words ----------------------------------------------------


def test_errors_advise_keywords_not_flags():
    with pytest.raises(formcage.Error) as e:
        formcage.load_part(PUBLIC / "ezdxf_custom_blocks.dxf")
    message = str(e.value)
    assert "8 disjoint outer loops" in message, message
    assert 'loop="largest", loop=N or loop="HANDLE"' in message, message
    assert "--" not in message, message


def test_warnings_advise_keywords_not_flags():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        formcage.load_part(PUBLIC / "ezdxf_cc_dxflib.dxf")
    texts = [str(w.message) for w in caught]
    units = [t for t in texts if "no units" in t]
    assert units and "load_part(..., units=...)" in units[0], texts
    assert not any("--" in t for t in texts), texts


# --- the source folder ---------------------------------------------------------------


def test_import_from_the_source_folder_says_what_to_do():
    r = subprocess.run([sys.executable, "-c", "import formcage"], cwd=REPO / "python",
                       capture_output=True, text=True, timeout=60)
    assert r.returncode != 0
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: formcage's native module"), r.stderr
    assert "pip install ./python" in last, last
    # This test runs against an installed formcage, which the source folder shadows there.
    assert "shadows it" in last and os.path.dirname(formcage.__file__) in last, last
