"""formcage: form-closure caging grasps of polygons with a four-finger parallel-jaw gripper.

The attractive function G(x, theta) of a part squeezed by the gripper, computed by the
formcage library (the same code as the ``formcage`` command line), as numpy arrays, and
its analysis (basins, bottoms, form closure, cages) as report.json's dict, its
rigid-body verification (``verify``) as verify.json's, and the gripper placement planned
from a camera image held in a numpy array (``plan``) as plan.json's.

    >>> import formcage
    >>> part = formcage.load_part("assets/parts/triangle.json")   # doctest: +SKIP
    >>> G, axes = formcage.surface(part, fingers=[-10, 10, -10, 10], backend="cpu")  # doctest: +SKIP

Every error formcage reports, a bad argument's included, raises :class:`formcage.Error`,
a subclass of both ``ValueError`` and ``TypeError``: a bad argument (its type, range or
choice, or a file that cannot be opened) names the parameter, other faults give the
command line's one-line message. Every optional parameter may be given as None for its
default. ``HAS_GPU`` says whether this build has the GPU backend (``backend="gpu"``; a
source install leaves it out unless asked for, see the README). The GIL is released while computing, and Ctrl-C raises KeyboardInterrupt within a
fraction of a second.
"""

import os as _os

# Mesa's Vulkan device-select layer prints XDG_RUNTIME_DIR noise when the GPU adapters are
# listed on a headless machine (backend "auto"); it adds nothing here (the CLI sets the same).
_os.environ.setdefault("NODEVICE_SELECT", "1")


def _not_built(error):
    """The ImportError for a formcage without its native module: this source folder
    (python/formcage), on sys.path ahead of (or instead of) an installed package."""
    import importlib.machinery
    import sys

    here = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
    others = [p for p in sys.path if _os.path.abspath(p or _os.curdir) != here]
    installed = importlib.machinery.PathFinder.find_spec(__name__, others)
    where = (
        f" An installed formcage is at {_os.path.dirname(installed.origin)}, but this "
        f"source folder {here} shadows it: run Python from another folder (for example "
        "the repository root) to import the installed one."
        if installed is not None and installed.origin
        else ""
    )
    return ImportError(
        "formcage's native module (formcage._native) is not built: this is the package's "
        f"source folder {_os.path.join(here, 'formcage')}.{where} To install formcage, run "
        "`pip install ./python` from the repository root (it builds the native module: "
        "a Rust toolchain, a few minutes of CPU) or `pip install` a built wheel; see the "
        "README's Python section.",
        name=__name__,
    )


try:
    from ._native import (
        HAS_GPU,
        Error,
        Part,
        __version__,
        analyze,
        load_part,
        plan,
        surface,
        verify,
    )
except ImportError as _e:
    if _e.name != __name__ + "._native":
        raise
    raise _not_built(_e) from _e

__all__ = [
    "HAS_GPU",
    "Error",
    "Part",
    "__version__",
    "analyze",
    "load_part",
    "plan",
    "surface",
    "verify",
]
