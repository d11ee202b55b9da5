"""mannequin: an optimization-based digital human.

The engine of the mannequin application (its model, scene files, posing session, posture
solve, analyses and export) as a Python package: the same Rust code the command line and the
app run, so a scene gives the same posture in Python as in ``mannequin solve``.

>>> import mannequin
>>> scene = mannequin.Scene.load("assets/scenes/reach-one-hand.json")
>>> result = mannequin.solve(scene)
>>> result["status"]
'Converged'

Arrays are NumPy ``float64`` arrays; errors raise :class:`MannequinError` with the engine's
message. Population studies are in :mod:`mannequin.study`.
"""

from ._mannequin import (
    Study,
    MannequinError,
    Model,
    MotionSession,
    Scene,
    Session,
    __version__,
    ergonomics,
    export,
    grasp,
    motion,
    opensim_static_optimization,
    solve,
)

__all__ = [
    "MannequinError",
    "Model",
    "MotionSession",
    "Scene",
    "Session",
    "Study",
    "__version__",
    "ergonomics",
    "export",
    "grasp",
    "motion",
    "opensim_static_optimization",
    "solve",
]
