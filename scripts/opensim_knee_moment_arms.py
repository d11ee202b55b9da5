#!/usr/bin/env python3
"""Knee moment arms of the source models of our knee lines, computed by OpenSim itself:
data/opensim/opensim_knee_moment_arms.csv, which crates/muscle/tests/it/knee.rs compares ours
with.

Run from the repository root with a Python that has the `opensim` package (4.6):
    python scripts/opensim_knee_moment_arms.py GAIT2392_OSIM RAJAGOPAL2016_OSIM

with Models/Gait2392_Simbody/gait2392_thelen2003muscle.osim and Models/Rajagopal/Rajagopal2016.osim
of github.com/opensim-org/opensim-models commit 20a888b. Our quadriceps follow gait2392 (its
moving insertions and knee translation) up to the femoral cylinder of Rajagopal2016, and our
gastrocnemius Rajagopal2016's path, so the quadriceps are computed on both models and
gastrocnemius on Rajagopal2016: every coordinate at 0 except the right knee, at 0, 10, ..., 100 deg
of flexion (gait2392's knee_angle_r = -flexion, Rajagopal2016's = +flexion), speeds 0.
"""
import math
import sys
from pathlib import Path

import opensim as osim

OUT = Path("data/opensim/opensim_knee_moment_arms.csv")
LINES = [
    # (model key, file argument, muscle in the model, our line, knee_angle_r per flexion)
    ("gait2392", 1, "rect_fem_r", "r_rect_fem", -1.0),
    ("gait2392", 1, "vas_med_r", "r_vas_med", -1.0),
    ("gait2392", 1, "vas_int_r", "r_vas_int", -1.0),
    ("gait2392", 1, "vas_lat_r", "r_vas_lat", -1.0),
    ("rajagopal2016", 2, "recfem_r", "r_rect_fem", 1.0),
    ("rajagopal2016", 2, "vasmed_r", "r_vas_med", 1.0),
    ("rajagopal2016", 2, "vasint_r", "r_vas_int", 1.0),
    ("rajagopal2016", 2, "vaslat_r", "r_vas_lat", 1.0),
    ("rajagopal2016", 2, "gasmed_r", "r_med_gas", 1.0),
    ("rajagopal2016", 2, "gaslat_r", "r_lat_gas", 1.0),
]
ANGLES_DEG = list(range(0, 101, 10))


def main():
    rows = []
    models = {}
    for key, arg, muscle, ours, per_flexion in LINES:
        if key not in models:
            m = osim.Model(sys.argv[arg])
            models[key] = (m, m.initSystem())
        m, s = models[key]
        cs = m.getCoordinateSet()
        knee = cs.get("knee_angle_r")
        mus = m.getMuscles().get(muscle)
        for deg in ANGLES_DEG:
            for i in range(cs.getSize()):
                c = cs.get(i)
                if not c.isDependent(s):
                    c.setValue(s, 0.0, False)
            knee.setValue(s, per_flexion * math.radians(deg), False)
            m.assemble(s)
            m.realizeVelocity(s)
            # OpenSim's moment arm is positive when the path shortens with increasing
            # coordinate; ours is about our flexion: r_flexion = per_flexion * r_knee_angle.
            r = per_flexion * mus.computeMomentArm(s, knee)
            rows.append(f"{key},{muscle},{ours},{deg},{r:.6f},{mus.getGeometryPath().getLength(s):.6f}")
    header = [
        f"# source: OpenSim {osim.GetVersionAndDate()} (Python package `opensim`), computed by scripts/opensim_knee_moment_arms.py",
        "# models: gait2392 = Models/Gait2392_Simbody/gait2392_thelen2003muscle.osim, rajagopal2016 = Models/Rajagopal/Rajagopal2016.osim, github.com/opensim-org/opensim-models commit 20a888b",
        "# method: every independent coordinate 0 except knee_angle_r = -flexion (gait2392) or +flexion (rajagopal2016), constraints assembled (Rajagopal2016's patella), speeds 0; moment_arm_flexion_m = Muscle.computeMomentArm about knee_angle_r, signed about knee flexion (positive: the muscle flexes the knee); length_m = GeometryPath.getLength",
        "model,muscle,ours,knee_flexion_deg,moment_arm_flexion_m,length_m",
    ]
    OUT.write_text("\n".join(header + rows) + "\n")
    print(f"{len(rows)} rows -> {OUT}")


main()
