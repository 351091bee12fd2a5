"""formcage: form-closure caging grasps of polygons with a four-finger parallel-jaw gripper.

The attractive function G(x, theta) of a part squeezed by the gripper, computed by the
formcage library (the same code as the ``formcage`` command line), as numpy arrays, and
its analysis (basins, bottoms, form closure, cages) as report.json's dict, its
rigid-body verification (``verify``) as verify.json's, and the gripper placement planned
from a camera image held in a numpy array (``plan``) as plan.json's.

    >>> import formcage
    >>> part = formcage.load_part("assets/parts/triangle.json")   # doctest: +SKIP
    >>> G, axes = formcage.surface(part, fingers=[-10, 10, -10, 10], backend="cpu")  # doctest: +SKIP

Every error formcage reports raises :class:`formcage.Error` (a ``ValueError``) with the
command line's one-line message; the GIL is released while computing.
"""

import os as _os

# Mesa's Vulkan device-select layer prints XDG_RUNTIME_DIR noise when the GPU adapters are
# listed on a headless machine (backend "auto"); it adds nothing here (the CLI sets the same).
_os.environ.setdefault("NODEVICE_SELECT", "1")

from ._native import Error, Part, __version__, analyze, load_part, plan, surface, verify

__all__ = ["Error", "Part", "__version__", "analyze", "load_part", "plan", "surface", "verify"]
