#!/usr/bin/env python3
"""OpenSim 4.6 reference values for the arm26 model (moment arms, lengths, SO capacities).

How to run (needs the `opensim` wheel from PyPI, which is OpenSim 4.6; nothing else):

    python3 -m venv /tmp/osim-venv
    /tmp/osim-venv/bin/pip install opensim          # -> opensim 4.6
    /tmp/osim-venv/bin/python bench/opensim_arm26_reference.py

Inputs (read-only): data/opensim/arm26.osim and arm26_InverseKinematics.mot
(opensim-core Applications/Analyze/tests/resources, commit 0435b081dc38, Apache-2.0).
Override the folder with OSIM_REF_DIR=/path.  Set OSIM_OUT_DIR to write the CSVs
elsewhere (default: data/opensim/ of this repository).

Writes:
  data/opensim/opensim_arm26_moment_arms.csv   elbow sweep: path length and moment arms
  data/opensim/opensim_arm26_muscle_states.csv 5 motion frames: length, moment arms, fiber
                                       lengths, calcInextensibleTendonActiveFiberForce(s, 1)
  /tmp/arm26_v4.osim                   model.printToXML of the loaded (OpenSim-4 format) model
  /tmp/osim-facts.txt                  joints, wrap objects, path wraps, loader messages, checks

OpenSim 4.6 rejects arm26.osim as shipped under Thelen2003Muscle (minimum_activation 0);
the script loads a temporary copy (in /tmp) with the muscle elements renamed to
Thelen2003Muscle_Deprecated, the muscle model OpenSim's testStaticOptimization reference
std_Thelen2003Muscle_Deprecated_* was produced with.
"""

import math
import os
import sys
import tempfile

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
REF_DIR = os.environ.get("OSIM_REF_DIR", os.path.join(REPO, "data", "opensim"))
OUT_DIR = os.environ.get("OSIM_OUT_DIR", os.path.join(REPO, "data", "opensim"))
FACTS_PATH = "/tmp/osim-facts.txt"
V4_PATH = "/tmp/arm26_v4.osim"

MUSCLES = ["TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA"]
ELBOW_DEG = [0, 15, 30, 45, 60, 75, 90, 105, 120, 130]
FRAME_TIMES = [0.25, 0.4, 0.5, 0.6, 0.75]
SOURCE = (
    "arm26.osim of opensim-core Applications/Analyze/tests/resources, commit 0435b081dc38 "
    "(Apache License 2.0)"
)


def capture_fd_output(func):
    """Run func() while capturing the process-level stdout/stderr (C++ log lines)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 1)
        os.dup2(tmp.fileno(), 2)
        err = None
        try:
            result = func()
        except Exception as exc:  # noqa: BLE001 - recorded, re-raised by caller if needed
            result, err = None, exc
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
        tmp.seek(0)
        text = tmp.read().decode("utf-8", "replace")
    return result, err, text


def summarize_log(text):
    """Collapse the many "Couldn't find file 'x.vtp'" display-mesh warnings into one line."""
    lines = text.strip().splitlines()
    missing = [l for l in lines if "Couldn't find file" in l]
    kept = [l for l in lines if "Couldn't find file" not in l]
    if missing:
        kept.insert(min(2, len(kept)), f"[warning] Couldn't find file ... x{len(missing)} "
                    "(display meshes .vtp, not shipped; harmless)")
    return kept


def read_mot(path):
    with open(path) as f:
        lines = f.read().splitlines()
    header_end = next(i for i, l in enumerate(lines) if l.strip().lower() == "endheader")
    header = lines[:header_end]
    cols = lines[header_end + 1].split("\t")
    cols = [c.strip() for c in cols]
    rows = [[float(x) for x in l.split()] for l in lines[header_end + 2 :] if l.strip()]
    return header, cols, rows


def deprecated_copy(src):
    with open(src) as f:
        text = f.read()
    n_open = text.count("<Thelen2003Muscle ")
    text = text.replace("<Thelen2003Muscle ", "<Thelen2003Muscle_Deprecated ")
    text = text.replace("</Thelen2003Muscle>", "</Thelen2003Muscle_Deprecated>")
    d = tempfile.mkdtemp(prefix="osim-arm26-")
    dst = os.path.join(d, "arm26_Thelen2003Muscle_Deprecated.osim")
    with open(dst, "w") as f:
        f.write(text)
    return dst, n_open


def set_pose(model, state, values_rad):
    cs = model.getCoordinateSet()
    for i in range(cs.getSize()):
        c = cs.get(i)
        if c.getName() in values_rad:
            c.setValue(state, values_rad[c.getName()], False)
        c.setSpeedValue(state, 0.0)
    model.realizeVelocity(state)


def fmt(x):
    return repr(float(x))


def main():
    facts = []
    version = osim.GetVersionAndDate()
    facts.append(f"opensim Python package: osim.GetVersion()={osim.GetVersion()!r}; "
                 f"GetVersionAndDate()={version!r}")

    src = os.path.join(REF_DIR, "arm26.osim")
    mot_path = os.path.join(REF_DIR, "arm26_InverseKinematics.mot")

    # 0. The model as shipped (current Thelen2003Muscle) -- record what happens.
    def load_shipped():
        m = osim.Model(src)
        m.initSystem()
        return m

    _, err, log = capture_fd_output(load_shipped)
    facts.append("Loading arm26.osim as shipped (Thelen2003Muscle) + initSystem(): "
                 + ("OK" if err is None else f"FAILS: {str(err).strip()}"))
    if log.strip():
        facts.append("  log lines:\n    " + "\n    ".join(summarize_log(log)))

    # 1. Load the Thelen2003Muscle_Deprecated copy.
    dep_path, n_renamed = deprecated_copy(src)
    facts.append(f"Temporary copy with {n_renamed} muscle elements renamed to "
                 f"Thelen2003Muscle_Deprecated: {dep_path}")

    def load_dep():
        m = osim.Model(dep_path)
        s = m.initSystem()
        return m, s

    res, err, log = capture_fd_output(load_dep)
    if err is not None:
        raise err
    model, state = res
    facts.append("Loader / initSystem messages for the deprecated copy:")
    facts.append("    " + "\n    ".join(summarize_log(log)) if log.strip() else "    (none)")

    model.printToXML(V4_PATH)
    with open(V4_PATH) as f:
        doc_tag = next(l.strip() for l in f if "<OpenSimDocument" in l)
    facts.append(f"model.printToXML written to {V4_PATH} (OpenSim-4 format, {doc_tag}; "
                 f"model.getDocumentFileVersion() = {model.getDocumentFileVersion()})")

    g = model.getGravity()
    facts.append(f"gravity: ({g.get(0)!r}, {g.get(1)!r}, {g.get(2)!r}) m/s^2")

    # Joints
    facts.append("Joints after conversion to OpenSim 4 (name: type, parent -> child, coordinates):")
    js = model.getJointSet()
    for i in range(js.getSize()):
        j = js.get(i)
        coords = [j.get_coordinates(k).getName() for k in range(j.numCoordinates())]
        facts.append(f"  {j.getName()}: {j.getConcreteClassName()}, "
                     f"{j.getParentFrame().getName()} -> {j.getChildFrame().getName()}, "
                     f"coords={coords}")
    cs = model.getCoordinateSet()
    facts.append("Coordinates (default value rad, range rad, clamped, locked):")
    for i in range(cs.getSize()):
        c = cs.get(i)
        facts.append(f"  {c.getName()}: default={c.getDefaultValue()!r}, "
                     f"range=[{c.getRangeMin()!r}, {c.getRangeMax()!r}], "
                     f"clamped={c.getDefaultClamped()}, locked={c.getDefaultLocked()}")

    # Wrap objects
    facts.append("Wrap objects (frame, type, dims, quadrant, active, translation, xyz_body_rotation):")
    frames = [model.getGround()] + [model.getBodySet().get(i)
                                    for i in range(model.getBodySet().getSize())]
    for fr in frames:
        wos = fr.getWrapObjectSet()
        for k in range(wos.getSize()):
            w = wos.get(k)
            t = w.getConcreteClassName()
            if t == "WrapCylinder":
                wc = osim.WrapCylinder.safeDownCast(w)
                dims = f"radius={wc.get_radius()!r} length={wc.get_length()!r}"
            elif t == "WrapEllipsoid":
                we = osim.WrapEllipsoid.safeDownCast(w)
                d = we.get_dimensions()
                dims = f"dimensions=({d.get(0)!r}, {d.get(1)!r}, {d.get(2)!r})"
            elif t == "WrapSphere":
                dims = f"radius={osim.WrapSphere.safeDownCast(w).get_radius()!r}"
            else:
                dims = w.getDimensionsString()
            tr = w.get_translation()
            rot = w.get_xyz_body_rotation()
            facts.append(
                f"  {w.getName()}: frame={fr.getName()}, {t}, {dims}, "
                f"quadrant={w.get_quadrant()!r}, active={w.get_active()}, "
                f"translation=({tr.get(0)!r}, {tr.get(1)!r}, {tr.get(2)!r}), "
                f"xyz_body_rotation=({rot.get(0)!r}, {rot.get(1)!r}, {rot.get(2)!r})")

    # Muscles: parameters and path wraps
    ms = model.getMuscles()
    facts.append("Muscles (concrete class, Fmax, Lopt, Lts, alpha0, vmax; path points; path wraps "
                 "in order with method and range):")
    for name in MUSCLES:
        m = ms.get(name)
        gp = m.getGeometryPath()
        pps = gp.getPathPointSet()
        pts = []
        for k in range(pps.getSize()):
            p = pps.get(k)
            pts.append(f"{p.getName()}[{p.getParentFrame().getName()},{p.getConcreteClassName()}]")
        ws = gp.getWrapSet()
        wraps = []
        for k in range(ws.getSize()):
            pw = ws.get(k)
            r = pw.get_range(0), pw.get_range(1)
            wraps.append(f"{pw.getWrapObjectName()}(method={pw.getMethodName()}, range={r[0]},{r[1]})")
        facts.append(
            f"  {name}: {m.getConcreteClassName()}, Fmax={m.getMaxIsometricForce()!r}, "
            f"Lopt={m.getOptimalFiberLength()!r}, Lts={m.getTendonSlackLength()!r}, "
            f"alpha0={m.getPennationAngleAtOptimalFiberLength()!r}, "
            f"vmax={m.getMaxContractionVelocity()!r}")
        facts.append(f"      points: {', '.join(pts)}")
        facts.append(f"      wraps:  {', '.join(wraps) if wraps else '(none)'}")

    elbow = cs.get("r_elbow_flex")
    shoulder = cs.get("r_shoulder_elev")
    defaults = {cs.get(i).getName(): cs.get(i).getDefaultValue() for i in range(cs.getSize())}

    # 2. Elbow sweep
    os.makedirs(OUT_DIR, exist_ok=True)
    sweep_path = os.path.join(OUT_DIR, "opensim_arm26_moment_arms.csv")
    fd_checks = []
    with open(sweep_path, "w") as f:
        f.write(
            f"# source: OpenSim {osim.GetVersion()} (Python package `opensim` {osim.GetVersion()} "
            f"from PyPI; GetVersionAndDate: {version})\n"
            f"# model: {SOURCE}; loaded from a temporary copy with the 6 <Thelen2003Muscle> "
            "elements renamed to <Thelen2003Muscle_Deprecated> (4.6 rejects minimum_activation 0 "
            "under Thelen2003Muscle); the renaming does not touch geometry\n"
            "# method: model = osim.Model(copy); state = model.initSystem(); all coordinates at "
            "their defaults except r_shoulder_elev = 0 rad and r_elbow_flex = radians(elbow_flex_deg) "
            "(Coordinate.setValue(state, q, enforceConstraints=False)), all speeds 0, "
            "model.realizeVelocity(state)\n"
            "# length_m = muscle.getGeometryPath().getLength(state)\n"
            "# moment_arm_elbow_m = muscle.computeMomentArm(state, r_elbow_flex coordinate); "
            "moment_arm_shoulder_m = muscle.computeMomentArm(state, r_shoulder_elev coordinate) "
            "(OpenSim's MomentArmSolver: generalized force of a unit path tension; sign: "
            "positive when shortening with increasing q)\n"
            "# neg_dLdq_elbow_m, neg_dLdq_shoulder_m (extra columns): -(L(q+h)-L(q-h))/(2h) with "
            "h = 1e-5 rad from getLength at the same pose -- NOT an OpenSim moment-arm call. Where a "
            "path wraps, OpenSim's computeMomentArm and -dL/dq differ (up to 2.6e-4 m: BIClong about "
            "r_shoulder_elev, ellipsoid BIClonghh; up to 1.5e-4 m: BRA about r_elbow_flex near 0 deg, "
            "cylinder TRI); elsewhere they agree to ~1e-10 m\n"
            "# units: degrees for elbow_flex_deg, metres for lengths and moment arms; values are "
            "Python repr of the doubles OpenSim returned\n"
            "# generated by bench/opensim_arm26_reference.py\n"
        )
        f.write("elbow_flex_deg,muscle,length_m,moment_arm_elbow_m,moment_arm_shoulder_m,"
                "neg_dLdq_elbow_m,neg_dLdq_shoulder_m\n")
        for deg in ELBOW_DEG:
            pose = dict(defaults)
            pose["r_shoulder_elev"] = 0.0
            pose["r_elbow_flex"] = math.radians(deg)
            set_pose(model, state, pose)
            h = 1e-5  # central difference step, rad
            lens = {}
            for cname in ("r_elbow_flex", "r_shoulder_elev"):
                for sgn in (1, -1):
                    p2 = dict(pose)
                    p2[cname] += sgn * h
                    set_pose(model, state, p2)
                    lens[(cname, sgn)] = [ms.get(n).getGeometryPath().getLength(state)
                                          for n in MUSCLES]
            set_pose(model, state, pose)
            for k, name in enumerate(MUSCLES):
                m = ms.get(name)
                L = m.getGeometryPath().getLength(state)
                ma_e = m.computeMomentArm(state, elbow)
                ma_s = m.computeMomentArm(state, shoulder)
                fd_e = -(lens[("r_elbow_flex", 1)][k] - lens[("r_elbow_flex", -1)][k]) / (2 * h)
                fd_s = -(lens[("r_shoulder_elev", 1)][k]
                         - lens[("r_shoulder_elev", -1)][k]) / (2 * h)
                fd_checks.append((deg, name, "r_elbow_flex", ma_e - fd_e))
                fd_checks.append((deg, name, "r_shoulder_elev", ma_s - fd_s))
                f.write(f"{deg},{name},{fmt(L)},{fmt(ma_e)},{fmt(ma_s)},{fmt(fd_e)},{fmt(fd_s)}\n")
    facts.append("Check: computeMomentArm minus central difference -dL/dq (h=1e-5 rad, both from "
                 "GeometryPath.getLength) over the elbow sweep, |diff| > 1e-8 m:")
    big = [c for c in fd_checks if abs(c[3]) > 1e-8]
    for deg, name, cname, d in big:
        facts.append(f"  elbow {deg:>3} deg, {name:8s} about {cname}: {d:+.3e} m")
    if not big:
        facts.append("  (none)")

    # 4. Motion frames
    header, cols, rows = read_mot(mot_path)
    ti = cols.index("time")
    qi = {c: cols.index(c) for c in ("r_shoulder_elev", "r_elbow_flex")}
    states_path = os.path.join(OUT_DIR, "opensim_arm26_muscle_states.csv")
    capacity = {}
    tendon_checks = []
    with open(states_path, "w") as f:
        f.write(
            f"# source: OpenSim {osim.GetVersion()} (Python package `opensim` {osim.GetVersion()} "
            f"from PyPI; GetVersionAndDate: {version})\n"
            f"# model: {SOURCE}; muscles loaded as Thelen2003Muscle_Deprecated (temporary renamed "
            "copy, see opensim_arm26_moment_arms.csv)\n"
            "# pose: r_shoulder_elev and r_elbow_flex from the row of arm26_InverseKinematics.mot "
            "at that time (degrees in the file, converted with math.radians; rows exist at these "
            "times exactly), all speeds 0 (not the motion's speeds), realizeVelocity\n"
            "# length_m = muscle.getGeometryPath().getLength(state); moment arms = "
            "muscle.computeMomentArm(state, coordinate)\n"
            "# fiber_length_rigid_tendon_m: NOT an OpenSim call -- Thelen2003Muscle_Deprecated has "
            "no inextensible-tendon mode (ignore_tendon_compliance throws) and the Python bindings "
            "do not wrap Thelen2003Muscle_Deprecated, so no downcast exists; this column is "
            "computed by this script from OpenSim's length and the muscle's own parameters as "
            "sqrt((length - tendon_slack_length)^2 + (optimal_fiber_length*sin(pennation_angle_at_optimal))^2) "
            "(constant-width pennation, tendon at slack length)\n"
            "# active_fiber_force_a1_N = muscle.calcInextensibleTendonActiveFiberForce(state, 1.0), "
            "called through the Muscle binding (virtual dispatch reaches "
            "ActivationFiberLengthMuscle_Deprecated's override). For this muscle class OpenSim "
            "implements it as computeIsometricForce(state, 1.0) -- the COMPLIANT-tendon static "
            "equilibrium tendon force INCLUDING passive fiber force, iterated to 0.01 N -- times "
            "evaluateForceLengthVelocityCurve(1, 1, v_norm) = 1.8 - 1.8/(1+exp((0.04 - v_norm)/0.18)) "
            "with v_norm = -cos(alpha0)*lengthening_speed/(vmax*Lopt); at zero speed that factor is "
            f"{1.8 - 1.8 / (1 + math.exp(0.04 / 0.18))!r}. This is the per-unit-activation capacity "
            "OpenSim's StaticOptimization uses (use_muscle_physiology true).\n"
            "# fiber_length_equilibrium_m = muscle.getFiberLength(state) read after that call "
            "(computeIsometricForce stores its equilibrium fiber length in the fiber_length state); "
            "tendon_length_equilibrium_m = muscle.getTendonLength(state) after the same call\n"
            "# units: seconds, degrees for the coordinates, metres, newtons; values are Python repr "
            "of the doubles OpenSim returned\n"
            "# generated by bench/opensim_arm26_reference.py\n"
        )
        f.write(
            "time_s,r_shoulder_elev_deg,r_elbow_flex_deg,muscle,length_m,moment_arm_elbow_m,"
            "moment_arm_shoulder_m,fiber_length_rigid_tendon_m,active_fiber_force_a1_N,"
            "fiber_length_equilibrium_m,tendon_length_equilibrium_m\n"
        )
        for t in FRAME_TIMES:
            row = min(rows, key=lambda r: abs(r[ti] - t))
            assert abs(row[ti] - t) < 1e-6, (t, row[ti])
            sh_deg, el_deg = row[qi["r_shoulder_elev"]], row[qi["r_elbow_flex"]]
            pose = dict(defaults)
            pose["r_shoulder_elev"] = math.radians(sh_deg)
            pose["r_elbow_flex"] = math.radians(el_deg)
            for name in MUSCLES:
                set_pose(model, state, pose)
                m = ms.get(name)
                L = m.getGeometryPath().getLength(state)
                ma_e = m.computeMomentArm(state, elbow)
                ma_s = m.computeMomentArm(state, shoulder)
                lts = m.getTendonSlackLength()
                w = m.getOptimalFiberLength() * math.sin(m.getPennationAngleAtOptimalFiberLength())
                lf_rigid = math.sqrt((L - lts) ** 2 + w ** 2)
                F = m.calcInextensibleTendonActiveFiberForce(state, 1.0)
                lf_eq = m.getFiberLength(state)
                model.realizeVelocity(state)
                lt_eq = m.getTendonLength(state)
                capacity[(t, name)] = F
                wl = w / lf_eq
                tendon_checks.append(abs(lt_eq - (L - lf_eq * math.sqrt(1 - wl * wl))))
                f.write(
                    f"{t!r},{sh_deg!r},{el_deg!r},{name},{fmt(L)},{fmt(ma_e)},{fmt(ma_s)},"
                    f"{fmt(lf_rigid)},{fmt(F)},{fmt(lf_eq)},{fmt(lt_eq)}\n"
                )

    facts.append(
        "Check: tendon_length_equilibrium_m vs length - Lf*cos(asin(Lopt*sin(alpha0)/Lf)) with "
        f"Lf = fiber_length_equilibrium_m: max |diff| = {max(tendon_checks):.3e} m")

    # Capacities with the motion's speeds (central differences of the .mot rows), to compare
    # with OpenSim's own SO output below.
    cap_moving = {}
    for t in FRAME_TIMES:
        i = min(range(len(rows)), key=lambda k: abs(rows[k][ti] - t))
        dt = rows[i + 1][ti] - rows[i - 1][ti]
        for name in MUSCLES:
            pose = dict(defaults)
            for c in qi:
                pose[c] = math.radians(rows[i][qi[c]])
            set_pose(model, state, pose)
            for c in qi:
                cs.get(c).setSpeedValue(
                    state, math.radians(rows[i + 1][qi[c]] - rows[i - 1][qi[c]]) / dt)
            model.realizeVelocity(state)
            cap_moving[(t, name)] = ms.get(name).calcInextensibleTendonActiveFiberForce(state, 1.0)

    # Cross-check with OpenSim's own SO reference: force/activation at the same times
    try:
        def read_sto(p):
            _, c, r = read_mot(p)
            return c, r
        fc, fr = read_sto(os.path.join(
            REF_DIR, "std_Thelen2003Muscle_Deprecated_arm26_StaticOptimization_force.sto"))
        ac, ar = read_sto(os.path.join(
            REF_DIR, "std_Thelen2003Muscle_Deprecated_arm26_StaticOptimization_activation.sto"))
        facts.append("Check vs std_Thelen2003Muscle_Deprecated SO files (force/activation at the "
                     "nearest SO frame) vs this script's capacity at zero speed (CSV) and with the motion's "
                     "speeds from central differences of the .mot rows:")
        for t in FRAME_TIMES:
            i = min(range(len(fr)), key=lambda k: abs(fr[k][0] - t))
            parts = []
            for name in MUSCLES:
                a = ar[i][ac.index(name)]
                F = fr[i][fc.index(name)]
                ratio = F / a if a > 1e-9 else float("nan")
                parts.append(f"{name}: F/a={ratio:.3f} | v=0 {capacity[(t, name)]:.3f}"
                             f" | v=mot {cap_moving[(t, name)]:.3f}")
            facts.append(f"  t={fr[i][0]:.6f}: " + "; ".join(parts))
    except Exception as exc:  # noqa: BLE001
        facts.append(f"SO cross-check skipped: {exc}")

    with open(FACTS_PATH, "w") as f:
        f.write("\n".join(facts) + "\n")
    print(f"wrote {sweep_path}\nwrote {states_path}\nwrote {FACTS_PATH}\nwrote {V4_PATH}")


if __name__ == "__main__":
    main()
