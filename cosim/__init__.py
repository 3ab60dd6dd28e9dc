"""Coupled fluid–rigid scenes: scenes, the effect plan, the run loop, output.

The only package that imports both :mod:`fluid` and :mod:`rigid`.
"""

__version__ = "0.1.0"

from .cases import case  # noqa: E402
from .output import open_run  # noqa: E402
from .plan import make_plan  # noqa: E402
from .run import RunError, RunStopped, run, run_or_resume  # noqa: E402
from .scene import Scene, SceneError, load_scene, override  # noqa: E402
from .simulation import Simulation  # noqa: E402

__all__ = ["RunError", "RunStopped", "Scene", "SceneError", "Simulation", "case", "load_scene",
           "make_plan", "open_run", "override", "run", "run_or_resume"]
