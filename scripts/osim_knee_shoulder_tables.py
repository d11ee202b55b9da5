#!/usr/bin/env python3
"""Writes two tables that scripts/gen_muscles.py reads, values verbatim from OpenSim model files:
data/osim_wrap_objects.csv, the wrap surfaces our muscle lines use, and
data/osim_joint_translations.csv, the translation functions of gait2392's knee (its tibia's
origin in its femur as a function of knee_angle_r, the femoral rollback).

Run from the repository root:
    python3 scripts/osim_knee_shoulder_tables.py GAIT2392_OSIM RAJAGOPAL2016_OSIM DAS4_V4_OSIM

with Models/Gait2392_Simbody/gait2392_thelen2003muscle.osim and Models/Rajagopal/Rajagopal2016.osim
of github.com/opensim-org/opensim-models (commit 20a888b) and das4_v4.osim of
github.com/AbdnBiomechEng/arm-model (commit 9fa4615), the commits the other OpenSim tables in
data/ cite. One row per wrap object: its body, type, rotation
(body-fixed x-y-z Euler angles, rad), translation (m), sizes (m), quadrant, and the muscles that
wrap over it with their point ranges (1-based, -1: first or last) in the order of each muscle's
PathWrapSet.
"""
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

OUT = Path("data/osim_wrap_objects.csv")
OUT_TRANSLATIONS = Path("data/osim_joint_translations.csv")
# The surfaces our lines need: Rajagopal2016's femoral condyles (knee extensors and
# gastrocnemius) and shank cylinders (gastrocnemius) and DAS4's shoulder (humeral head, humerus cylinders, thorax).
WANTED = {
    "rajagopal2016": ["KnExt_at_fem_r", "Gastroc_at_condyles_r", "GasMed_at_shank_r", "GasLat_at_shank_r"],
    "das4": ["serr_ant", "deltoid", "inf_sup_sub", "infra_cyl", "ter_min_cyl", "ter_lat_pec"],
}


def text(e, tag):
    t = e.find(tag)
    return " ".join(t.text.split()) if t is not None and t.text else ""


def rows(model, path):
    root = ET.parse(path).getroot()
    users = {}
    for m in root.iter():
        gp = m.find("GeometryPath")
        if gp is None or not m.get("name"):
            continue
        for k, pw in enumerate(gp.iter("PathWrap")):
            rng = text(pw, "range") or "-1 -1"
            users.setdefault(text(pw, "wrap_object"), []).append(f"{m.get('name')}[{rng}]@{k + 1}")
    out = []
    for body in root.iter("Body"):
        for ws in body.iter("WrapObjectSet"):
            objects = ws.find("objects")
            for w in objects if objects is not None else []:
                if w.get("name") not in WANTED[model]:
                    continue
                size = text(w, "radius") if w.tag in ("WrapCylinder", "WrapSphere") else text(w, "dimensions")
                out.append([model, body.get("name"), w.get("name"), w.tag, text(w, "xyz_body_rotation"),
                            text(w, "translation"), size, text(w, "length"), text(w, "quadrant"),
                            text(w, "active"), ";".join(users.get(w.get("name"), []))])
    missing = set(WANTED[model]) - {r[2] for r in out}
    if missing:
        raise SystemExit(f"{path}: no wrap object {sorted(missing)}")
    return out


def knee_translations(path):
    """The SimmSpline translations of gait2392's knee_r: (axis, coordinate, x knots, y values)."""
    root = ET.parse(path).getroot()
    joint = next(j for j in root.iter("CustomJoint") if j.get("name") == "knee_r")
    for off in joint.iter("PhysicalOffsetFrame"):
        if text(off, "translation") != "0 0 0" or text(off, "orientation") != "0 0 0":
            raise SystemExit("knee_r: offset frames are not at the body origins")
    out = []
    for ta in joint.iter("TransformAxis"):
        if not ta.get("name").startswith("translation") or not text(ta, "coordinates"):
            continue
        spline = ta.find("SimmSpline")
        if spline is None:
            raise SystemExit(f"knee_r {ta.get('name')}: not a SimmSpline")
        out.append(["gait2392", "knee_r", ta.get("name"), text(ta, "axis"), text(ta, "coordinates"),
                    "SimmSpline", text(spline, "x"), text(spline, "y")])
    return out


def main():
    gait2392, raj, das4 = sys.argv[1], sys.argv[2], sys.argv[3]
    header = [
        "# Source: OpenSim model file Models/Gait2392_Simbody/gait2392_thelen2003muscle.osim of github.com/opensim-org/opensim-models commit 20a888b (Delp et al. 1990; CC BY 3.0 per file <credits>), values verbatim by XML parsing",
        "# Written by scripts/osim_knee_shoulder_tables.py: the knee_r CustomJoint's translation axes (the tibia origin in the femur frame, both offset frames at the body origins), functions of knee_angle_r (rad, positive in extension)",
        "# x: the SimmSpline's knots (rad); y: its values (m)",
        "model,joint,transform_axis,axis,coordinate,function,x,y",
    ]
    lines = header + [",".join(r) for r in knee_translations(gait2392)]
    OUT_TRANSLATIONS.write_text("\n".join(lines) + "\n")
    print(f"{len(lines) - len(header)} translation axes -> {OUT_TRANSLATIONS}")
    header = [
        "# Source: OpenSim model files, values verbatim by XML parsing: rajagopal2016 = Models/Rajagopal/Rajagopal2016.osim of github.com/opensim-org/opensim-models commit 20a888b (Rajagopal et al. 2016, IEEE TBME, doi:10.1109/TBME.2016.2586891; licence not stated in the file, original at simtk.org/projects/full_body), das4 = das4_v4.osim of github.com/AbdnBiomechEng/arm-model commit 9fa4615 (MIT)",
        "# Written by scripts/osim_knee_shoulder_tables.py; only the wrap objects scripts/gen_muscles.py transfers",
        "# rotation_rad: xyz_body_rotation (body-fixed x-y-z Euler angles); translation_m: in the body frame; size_m: radius (WrapCylinder, WrapSphere) or semi-axes (WrapEllipsoid dimensions); length_m: cylinder length",
        "# used_by: muscle[range]@k for each muscle whose PathWrapSet names the object (range: 1-based path points, -1 -1: all; k: its place in the muscle's PathWrapSet)",
        "model,body,wrap,type,rotation_rad,translation_m,size_m,length_m,quadrant,active,used_by",
    ]
    lines = header + [",".join(r) for r in rows("rajagopal2016", raj) + rows("das4", das4)]
    OUT.write_text("\n".join(lines) + "\n")
    print(f"{len(lines) - len(header)} wrap objects -> {OUT}")


main()
