"""Type stubs of the formcage package (the native module formcage._native).

Every optional parameter also takes None, meaning its default (the value shown), hence the
Optional[...] hints. A bad argument (a wrong type included) raises formcage.Error, which is
both a ValueError and a TypeError."""

import os
from typing import Any, Literal, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: str
HAS_GPU: bool
"""Whether this build has the GPU backend (backend="gpu"); without it "auto" computes on
the CPU path and "gpu" raises Error."""

class Error(ValueError, TypeError):
    """Anything formcage refuses or fails at, a bad argument's type, range or choice
    included (the message names the parameter); otherwise the CLI's one-line error."""

class Part:
    """A validated polygon as formcage uses it: counter-clockwise, repeats dropped, in the
    object frame (centroid at the origin unless origin="file")."""

    def __init__(
        self,
        vertices: npt.ArrayLike,
        name: Optional[str] = "part",
        units: Optional[str] = "mm",
        origin: Optional[Literal["centroid", "file"]] = "centroid",
    ) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def units(self) -> str: ...
    @property
    def vertices(self) -> npt.NDArray[np.float64]:
        """A new (N, 2) float64 array of the vertices as used."""
    @property
    def origin_shift(self) -> Tuple[float, float]: ...
    @property
    def reversed(self) -> bool: ...
    @property
    def warnings(self) -> list[str]: ...
    def to_dict(self) -> dict[str, Any]:
        """surface.json's "object" record: name, units, vertices, origin_shift, reversed."""

class Axes(TypedDict):
    """surface.json's "axes" with its "dx" and "dtheta"."""

    x_min: float
    x_max: float
    nx: int
    theta_0: float
    ntheta: int
    dx: float
    dtheta: float

Backend = Literal["auto", "cpu", "gpu", "reference"]
Stroke = Union[None, str, Tuple[float], Tuple[float, Optional[float]], Sequence[Optional[float]]]

def load_part(
    path: Union[str, "os.PathLike[str]"],
    origin: Optional[Literal["centroid", "file"]] = "centroid",
    layer: Optional[str] = None,
    loop: Union[None, int, str] = None,
    chord_tol: Optional[float] = None,
    units: Optional[str] = None,
) -> Part:
    """Reads and validates a part file or a DXF or SVG drawing (as --object does, with
    --layer, --loop, --chord-tol and --units)."""

def surface(
    vertices: Union[Part, npt.ArrayLike],
    fingers: npt.ArrayLike,
    finger_radius: Optional[float] = 0.0,
    stroke: Stroke = None,
    x_range: Optional[Tuple[float, float]] = None,
    nx: Optional[int] = 512,
    ntheta: Optional[int] = 720,
    backend: Optional[Backend] = "auto",
) -> Tuple[npt.NDArray[np.float32], Axes]:
    """G(x, theta) as a (ntheta, nx) float32 array (no copy; +inf = escape) and its axes."""

def analyze(
    vertices: Union[Part, npt.ArrayLike],
    fingers: npt.ArrayLike,
    finger_radius: Optional[float] = 0.0,
    stroke: Stroke = None,
    x_range: Optional[Tuple[float, float]] = None,
    nx: Optional[int] = 512,
    ntheta: Optional[int] = 720,
    backend: Optional[Backend] = "auto",
    dv: Optional[float] = None,
    persistence: Optional[float] = None,
    max_basins: Optional[int] = 100,
) -> dict[str, Any]:
    """report.json's content: part, gripper, grid, basins, notes..."""

def verify(
    vertices: Union[Part, npt.ArrayLike],
    fingers: npt.ArrayLike,
    finger_radius: Optional[float] = 0.0,
    stroke: Stroke = None,
    x_range: Optional[Tuple[float, float]] = None,
    nx: Optional[int] = 512,
    ntheta: Optional[int] = 720,
    backend: Optional[Backend] = "auto",
    dv: Optional[float] = None,
    persistence: Optional[float] = None,
    max_basins: Optional[int] = 100,
    starts: Optional[int] = 10,
    seed: Optional[int] = 1,
    basins: Optional[int] = None,
) -> Tuple[dict[str, Any], dict[str, Any]]:
    """`analyze`, then the rigid-body squeezes of `formcage verify`: `starts` per basin
    (half in its funnel, half in its cage outside it) from `seed`, for the `basins`
    deepest basins (None: all). Returns (report, verification): report.json's content
    with the summary under "verification", and verify.json's (schema_version, engine,
    squeezes, summary). The same seed gives the same result."""

def plan(
    image: npt.NDArray[Any],
    px_mm: Optional[float] = None,
    homography: Optional[npt.ArrayLike] = None,
    fingers: Optional[npt.ArrayLike] = None,
    finger_radius: Optional[float] = None,
    stroke: Stroke = None,
    gripper: Union[None, str, "os.PathLike[str]"] = None,
    part: Union[None, Part, str, "os.PathLike[str]"] = None,
    threshold: Optional[float] = None,
    polarity: Optional[Literal["auto", "dark", "light"]] = None,
    simplify_px: Optional[float] = 0.25,
    fit_px: Optional[float] = 2.0,
    nx: Optional[int] = 512,
    ntheta: Optional[int] = 720,
    backend: Optional[Backend] = "auto",
    verify: Optional[int] = None,
    seed: Optional[int] = 1,
    channels: Optional[Literal["rgb", "bgr"]] = "rgb",
    name: Optional[str] = "image",
    layer: Optional[str] = None,
    loop: Union[None, int, str] = None,
    chord_tol: Optional[float] = None,
    units: Optional[str] = None,
) -> dict[str, Any]:
    """`formcage plan` on an image in memory: plan.json's content (no files written).
    `image`: (H, W), (H, W, 3) or (H, W, 4), uint8, uint16, or float32/float64 on 0..1
    (floats outside 0..1 are refused), read in place; colour in `channels` order (OpenCV:
    "bgr"). Exactly one of `px_mm` and `homography` (3 x 3, (u, v, 1) to table mm); the
    gripper from `fingers` (+ `finger_radius`, default 0, `stroke`) and/or a `gripper`
    file; `part`: a CAD outline to register, a Part or a path read as load_part reads it
    with `layer`, `loop`, `chord_tol` and `units` (those four apply to a path only).
    `verify=N`: squeeze from the start and N poses
    around it (the "verify" field)."""
