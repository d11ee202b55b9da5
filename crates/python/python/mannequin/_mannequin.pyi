"""Type stubs of the native module ``mannequin._mannequin``."""

from os import PathLike
from typing import Any, Optional, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, PathLike[str]]
_Vec = npt.NDArray[np.float64]

class MannequinError(Exception):
    """An error of the engine; the message names the field or the file."""

class Model:
    """The human model: a preset (``Model("P50M")``) or a custom body."""

    def __init__(
        self,
        preset: Optional[str] = None,
        *,
        stature_m: Optional[float] = None,
        mass_kg: Optional[float] = None,
        sex: Optional[str] = None,
        hand_length_m: Optional[float] = None,
        hand_breadth_m: Optional[float] = None,
    ) -> None: ...
    @property
    def nv(self) -> int: ...
    @property
    def dof_names(self) -> list[str]: ...
    @property
    def point_names(self) -> list[str]: ...
    @property
    def segment_names(self) -> list[str]: ...
    @property
    def lower(self) -> _Vec: ...
    @property
    def upper(self) -> _Vec: ...
    @property
    def neutral(self) -> _Vec: ...
    @property
    def mass_kg(self) -> float: ...
    @property
    def stature_m(self) -> float: ...
    def dof_index(self, name: str) -> int: ...
    def forward_kinematics(self, q: _Vec) -> npt.NDArray[np.float64]:
        """``(nv, 4, 4)`` world transforms of the joint frames."""
    def point_position(self, name: str, q: _Vec) -> _Vec: ...
    def point_jacobian(self, name: str, q: _Vec) -> npt.NDArray[np.float64]:
        """``(3, nv)``."""
    def center_of_mass(self, q: _Vec) -> _Vec: ...
    def rnea(self, q: _Vec, qd: _Vec, qdd: _Vec) -> _Vec: ...
    def crba(self, q: _Vec) -> npt.NDArray[np.float64]:
        """``(nv, nv)``."""
    def static_torques(self, q: _Vec) -> _Vec: ...
    def export_urdf(self, path: _Path) -> None: ...

class Scene:
    """A scene file of the JSON format (``docs/scene-format.md``)."""

    @staticmethod
    def load(path: _Path) -> Scene: ...
    @staticmethod
    def from_json(text: str) -> Scene: ...
    @staticmethod
    def from_dict(d: dict[str, Any]) -> Scene: ...
    def to_json(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...
    def save(self, path: _Path) -> None: ...
    def with_body(self, body: Union[str, dict[str, Any]]) -> Scene: ...

def solve(scene: Scene, hanging: bool = False) -> dict[str, Any]:
    """The cold solve of ``mannequin solve``: the report, with the ``q`` and ``tau`` arrays."""

def ergonomics(scene: Scene, solve: bool = True) -> dict[str, Any]:
    """The assessment of ``mannequin ergo``."""

def export(scene: Scene, path: _Path, rig: str = "segment") -> list[str]:
    """The solved posture as ``.glb``, ``.gltf`` or ``.bvh`` on the rig ``rig`` (``"segment"``:
    a bone per body segment, conventional names, world-aligned rest pose; ``"dof"``: a bone
    per DOF); the files written."""

def motion(scene: Union[str, dict[str, Any]]) -> dict[str, Any]:
    """The motion of a motion scene (``mannequin motion``): ``times_s`` ``(frames,)`` and
    ``q``, ``qd``, ``qdd``, ``torques_nm`` ``(frames, nv)`` arrays, ``dof_names``, ``status``,
    ``iterations``, ``energy_j``, ``objective``, ``max_violation``."""

class MotionSession:
    """A motion scene being edited and re-planned: the first ``solve`` is cold (as
    ``motion``), later ones warm from the last motion after ``move_via`` or ``move_end``."""

    def __init__(self, scene: Union[str, dict[str, Any]]) -> None: ...
    def solve(self) -> dict[str, Any]:
        """The motion (the dict of ``motion``, with ``objective``, the smoothed energy
        minimised)."""
    def move_via(self, index: int, target: tuple[float, float, float]) -> None:
        """Moves via point ``index`` to ``target`` (world, m)."""
    def move_end(self, end: str, target: tuple[float, float, float]) -> None:
        """Moves the hand target of ``end`` (``"initial"`` or ``"final"``); its posture is
        predicted again."""
    def scene(self) -> str:
        """The edited scene (JSON of ``mannequin motion``)."""

def opensim_static_optimization(
    model: _Path,
    coordinates: _Path,
    t0: Optional[float] = None,
    t1: Optional[float] = None,
    physiology: bool = False,
    lowpass_hz: Optional[float] = None,
    thelen_deprecated: bool = False,
) -> dict[str, Any]:
    """Static optimization of an OpenSim model over a motion (``mannequin muscle --osim``):
    ``muscles``, ``coordinates``, ``times_s`` ``(rows,)``, ``activations`` and ``forces_n``
    ``(rows, muscles)``, ``torques`` and ``residuals`` ``(rows, coordinates)``,
    ``infeasible_times_s``."""

def grasp(path: _Path, diameter_mm: Optional[float] = None) -> dict[str, Any]:
    """The grasp study of a scene file (``mannequin grasp --json``): ``study`` and ``hands``."""

class Session:
    """A posing session: hot points, the app's per-frame solve, the cold solve, analyses."""

    def __init__(self, scene: Scene) -> None: ...
    @property
    def q(self) -> _Vec: ...
    @property
    def posture(self) -> dict[str, float]: ...
    @property
    def hot_points(self) -> list[dict[str, Any]]: ...
    def set_target(self, name: str, target: tuple[float, float, float]) -> None: ...
    def pin(self, name: str, pinned: bool) -> None: ...
    def solve_frame(self, budget_us: int = 4000) -> dict[str, Any]: ...
    def solve(self, hanging: bool = False) -> dict[str, Any]: ...
    def analyses(self) -> dict[str, Any]: ...
    def muscles(self, physiology: bool = False) -> dict[str, Any]:
        """``status``, ``activations`` and ``capacity_n`` (N) by muscle name, ``over_capacity``
        by DOF name (N m); ``physiology=True``: Hill-type capacities instead of ``F_max``."""
    def scene(self) -> Scene: ...
    def export(self, path: _Path, rig: str = "segment") -> list[str]: ...

class Study:
    """A population study (the spec of ``mannequin study``)."""

    def __init__(self, spec: Union[str, dict[str, Any]], base: Optional[_Path] = None) -> None: ...
    @staticmethod
    def load(path: _Path) -> Study: ...
    @property
    def cases(self) -> int: ...
    @property
    def design_points(self) -> int: ...
    @property
    def bodies(self) -> int: ...
    @property
    def variables(self) -> list[str]: ...
    def design(self, point: int) -> list[float]: ...
    def resolved_json(self) -> str: ...
    def run_cases(self, start: int, end: int) -> list[dict[str, Any]]: ...
    def columns(self) -> list[str]: ...
