#!/usr/bin/env python3
"""Shoulder-abduction moment arms of DAS4's scapulohumeral elements, computed by OpenSim itself
in the humerus-in-scapula pose our lines have: data/opensim/opensim_das4_shoulder_moment_arms.csv,
which crates/muscle/tests/it/shoulder.rs compares ours with.

Run from the repository root with a Python that has the `opensim` package (4.6):
    python scripts/opensim_das4_shoulder_moment_arms.py DAS4_V4_OSIM

with das4_v4.osim of github.com/AbdnBiomechEng/arm-model commit 9fa4615.

Our scapulohumeral lines keep DAS4's geometry in the humerus-in-scapula pose that
scripts/gen_muscles.py fits (rotation R(w), humerus origin t in the scapula; DAS4 gives no
glenohumeral pose for the hanging arm), and our shoulder abducts about a fixed axis of the
clavicle (carrying the scapula) through the shoulder centre. DAS4 is set to the same pose: its
glenohumeral joint (gh1-gh3: GH_y about y, GH_z about z, GH_yy about y, at gh1 in the scapula)
gets the rotation Rot(a, theta) R(w), with a our abduction axis in the scapula frame, for theta
= 0, 15, ..., 90 deg, every other coordinate at its default; the moment arm is
-dL/dtheta by central differences of OpenSim's path length (+-0.25 deg). DAS4's glenohumeral
centre gh1 lies 13 mm from the fitted t, the one difference of geometry left.
"""
import math
import sys
from pathlib import Path

import opensim as osim

OUT = Path("data/opensim/opensim_das4_shoulder_moment_arms.csv")
GROUPS = ("delt_scap", "supra_", "infra_", "ter_min_", "subscap")
ANGLES_DEG = list(range(0, 91, 15))


def gen_muscles():
    """scripts/gen_muscles.py's functions and constants, without writing the asset."""
    path = Path(__file__).resolve().parent / "gen_muscles.py"
    src = path.read_text().replace("\nmain()\n", "\n")
    g = {"__name__": "gen_muscles", "__file__": str(path)}
    old_argv = sys.argv
    sys.argv = [str(path)]
    exec(compile(src, str(path), "exec"), g)
    sys.argv = old_argv
    return g


def matrix(f):
    """Rows of the linear map f."""
    cols = [f(e) for e in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))]
    return [[cols[j][i] for j in range(3)] for i in range(3)]


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def axis_angle(a, t):
    x, y, z = a
    c, s = math.cos(t), math.sin(t)
    C = 1.0 - c
    return [[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C]]


def yzy(r):
    """(a, b, c) with Ry(a) Rz(b) Ry(c) = r, b in [0, pi]."""
    b = math.acos(max(-1.0, min(1.0, r[1][1])))
    a = math.atan2(r[2][1], -r[0][1])
    c = math.atan2(r[1][2], r[1][0])
    return a, b, c


def main():
    g = gen_muscles()
    muscles = {(r["model"], r["muscle"]): r for r in g["rows"]("osim_muscles.csv")}
    points = {}
    for r in g["rows"]("osim_muscle_path_points.csv"):
        points.setdefault((r["model"], r["muscle"]), []).append(r)
    w, t, rms, count = g["fit_glenohumeral"](muscles, points)
    r_w = matrix(lambda e: g["rotvec"](w, e))
    # Our right abduction axis is -X (crates/skeleton/src/body.rs: +X on the left); our
    # humerus points are R_UPPER_ARM das(p) of DAS4's, das(x, y, z) = (-z, -x, y).
    ours = g["rot"]([list(row) for row in zip(*g["R_UPPER_ARM"])], (-1.0, 0.0, 0.0))
    axis_h = (-ours[1], ours[2], -ours[0])
    axis_s = g["rot"](r_w, axis_h)
    model = osim.Model(sys.argv[1])
    state = model.initSystem()
    cs = model.getCoordinateSet()
    gh = [cs.get(n) for n in ("GH_y", "GH_z", "GH_yy")]
    names = [model.getMuscles().get(i).getName() for i in range(model.getMuscles().getSize())]
    lines = [n for n in names if n.startswith(GROUPS)]

    def lengths(theta):
        for c, v in zip(gh, yzy(mul(axis_angle(axis_s, theta), r_w))):
            c.setValue(state, v, False)
        model.realizePosition(state)
        return {n: model.getMuscles().get(n).getLength(state) for n in lines}

    h = math.radians(0.25)
    rows = []
    for deg in ANGLES_DEG:
        th = math.radians(deg)
        lp, lm = lengths(th + h), lengths(th - h)
        for n in lines:
            rows.append(f"{n},{deg},{-(lp[n] - lm[n]) / (2.0 * h):.6f}")
    header = [
        f"# source: OpenSim {osim.GetVersionAndDate()} (Python package `opensim`), computed by scripts/opensim_das4_shoulder_moment_arms.py",
        "# model: das4_v4.osim, github.com/AbdnBiomechEng/arm-model commit 9fa4615 (MIT)",
        "# method: every coordinate at its default except GH_y, GH_z, GH_yy, set to the humerus-in-scapula rotation Rot(a, theta) R(w) (R(w): the pose scripts/gen_muscles.py fits, w = (%.4f, %.4f, %.4f) rad; a: our right shoulder's abduction axis in the scapula frame); moment_arm_abduction_m = -dL/dtheta by central differences (+-0.25 deg) of GeometryPath lengths" % tuple(w),
        "muscle,abduction_deg,moment_arm_abduction_m",
    ]
    OUT.write_text("\n".join(header + rows) + "\n")
    print(f"{len(rows)} rows -> {OUT}")


main()
