#!/usr/bin/env python3
"""Generates assets/muscles/muscles.json from the OpenSim tables in the repository's data/ folder.

Run from the repository root: python3 scripts/gen_muscles.py [DATA_DIR]

Every path point is rewritten as an offset (m, in the source model's size) from a landmark of
our model, expressed in our world axes (+X forward, +Y left, +Z up) for the right side in the
reference posture q = 0 (standing, arms at the sides, palms to the thighs). The muscle crate
scales each offset by the ratio of our segment length to the source's and mirrors it for the
left side. Frame conventions of the sources:

* OpenSim models (gait2392, arm26): body axes X anterior, Y superior, Z right; a body's origin
  is its proximal joint centre. Ours: (x, y, z)_osim -> (x, -z, y).
* DAS4 (Delft convention, Klein Breteler et al. 1999 / Blana et al.): x lateral (right),
  y superior, z dorsal; thorax origin at the incisura jugularis. Ours: (x, y, z) -> (-z, -x, y).
  The lateral and medial epicondyle origins of the forearm muscles (ECRB, ECU at x > 0;
  FCR, FCU, PL, PT at x ~ -0.037) confirm that x is medio-lateral in the humerus frame.
* The forearm: arm26 is in full supination (palm forward) and our q = 0 is mid pronation,
  so arm26's biceps insertion (radial tuberosity) is turned 90 degrees of pronation about our
  pronation axis (vertical through the elbow; for the right arm +Z, lateral -> anterior).
  DAS4's radius and palm frames at PS_y = 0 are those of the mid-prone forearm (x dorsal,
  z ulnar: ECRL/ECU at x > 0 on the distal radius, FCR/PL at x < 0; ECRL at z < 0, ECU at
  z > 0), so they map with the humerus's axes and no turn.
* Our upper arm and forearm hang straight; the source segments are tilted a few degrees, so
  their points are turned about the proximal joint by the rotation that takes the source's
  joint-to-joint axis onto ours.
* Conditional path points are kept when active at the source's zero coordinates; moving path
  points are fixed at their value at zero, except the quadriceps' (below).
* Wrap surfaces: arm26's elbow cylinder TRI (on the humerus), over which the three triceps heads
  and brachialis wrap, read from data/opensim/arm26.osim (opensim-core's copy of the same
  model): centre, axis and reference x axis mapped like humerus points and directions; its
  radius and length in the source's size. arm26 lets every path wrap either way ("all");
  ours hold brachialis to the cylinder's anterior half (+x) and the triceps to its posterior
  half (-x), where the muscles pass the elbow: our elbow axis is not arm26's, and at full
  extension brachialis's insertion lies 4 mm behind the cylinder's axis, where "all" would
  send the shorter path round the back and make brachialis an extensor. arm26's shoulder
  ellipsoids and glenoid cylinder are not transferred (our shoulder lines are DAS4's, below).
* Knee: two choices, both keeping r = -dL/dq exact (the muscle crate differentiates moving
  points and wraps exactly).
  - Quadriceps (rect_fem, vas_med, vas_int, vas_lat): gait2392 models the patella by moving
    the insertion on the tibia with knee_angle_r (MovingPathPoint splines) and by a knee that
    translates the tibia (the femoral rollback, translation splines of knee_r). The insertion is
    a moving point of ours: its place relative to the femur is gait2392's, p(a) + Rz(a)^T
    (T(a) - T(0)) in the tibia's axes (our knee is a hinge about T(0)), splined again over
    -120..+10 deg (moving_gait; data/osim_joint_translations.csv from
    scripts/osim_knee_shoulder_tables.py). gait2392's femoral via points of deep flexion
    (conditional points active beyond 69-110 deg, which would make the length jump) are replaced
    by Rajagopal2016's cylinder KnExt_at_fem_r over which its quadriceps wrap, placed from the
    knee centre (Rajagopal2016 and gait2392 share the femur's axes and origin; the knee centres
    differ by 12 mm). This keeps gait2392's moment arms, which the choice of Rajagopal2016's
    whole quadriceps would not: those insert on a patella body coupled to the knee.
  - Gastrocnemius (med_gas, lat_gas): gait2392's via point behind the condyles is a
    conditional point (active over 0-45 deg of flexion); Rajagopal2016's path (origins on the
    femur, insertion on the calcaneus) wraps its shank cylinder GasMed/GasLat_at_shank_r and
    then the condylar cylinder Gastroc_at_condyles_r (that order, its PathWrapSet's; quadrants
    as in Rajagopal2016). Our gastrocnemius lines take that path and those surfaces (femur and
    tibia points placed from Rajagopal2016's knee centre, its calcaneus as gait2392's) with
    gait2392's muscle parameters.
* Shoulder wraps (DAS4, data/osim_wrap_objects.csv): the humeral-head spheres 'deltoid'
  (scapular and clavicular deltoid) and 'inf_sup_sub' (supraspinatus, subscapularis), the
  humerus cylinders infra_cyl (infraspinatus, quadrant -x), ter_min_cyl (teres minor, -x) and
  ter_lat_pec (teres major, latissimus dorsi, both parts of pectoralis major), mapped like
  humerus points and directions and carried by our upper arm; the thorax ellipsoid serr_ant
  (serratus anterior) mapped like thorax points and carried by our thorax. DAS4 wraps it by
  OpenSim's "hybrid" plane, whose turn with the end points the tangent points do not carry (its
  moment arms are not -dL/dq); the muscle crate wraps our ellipsoids over the plane section of
  least length through the end points instead, with the exact gradient of the length. DAS4's
  scapula has no DOF of its own here (its points move with our clavicle DOF) and none of the
  transferred surfaces is on it. Coracobrachialis, trapezius, rhomboids, levator scapulae and
  pectoralis minor have no wrap in DAS4 and stay straight.
* Shoulder girdle (DAS4): the clavicle and scapula frames are placed in DAS4's thorax by the
  model's own joints (data/osim_joint_frames.csv: the sternoclavicular joint sc1-sc3 in the
  thorax, the acromioclavicular joint ac1-ac3 in the clavicle, the glenohumeral centre gh1 in
  the scapula) at the coordinates' default values (osim_joint_coordinates.csv), which are our
  clavicle's q = 0 (crates/skeleton/src/body.rs). The lines from the thorax to the scapula or
  the clavicle (trapezius, levator scapulae, rhomboids, serratus anterior, pectoralis minor)
  keep DAS4's geometry from the incisura jugularis (our 'sternum' point); the clavicular
  deltoid and pectoralis keep it from the glenohumeral centre (our shoulder joint centre),
  like the scapulohumeral elements: each line keeps its DAS4 length and direction at q = 0.
  Their girdle points move with our clavicle DOF. With the arm hanging the clavicular deltoid
  passes close to the shoulder's flexion axis (moment arms -2 to 7 mm).
* Back and abdomen (gait2392 ercspn, intobl, extobl): gait2392's torso frame has its origin
  at the lumbar joint ('back', in the pelvis at BACK_IN_PELVIS) and the pelvis's axes at zero
  lumbar angles, so a torso point is BACK_IN_PELVIS + p in the pelvis and is placed from the
  hip joint centre like the pelvis points. The torso points lie 0.26-0.31 m above the hip
  (source size), at 0.69-0.72 of stature on our body, above our T12/L1 joint (0.655); they
  are carried by our l4l5 segment, so the lines span our L4/L5 joint only, which stands for
  gait2392's one lumbar joint (gait2392's torso is rigid above it). Spanning T12/L1 as well
  would leave six equations (flexion, lateral bending, rotation at two joints) for the six
  lines, generally without a solution in [0, 1].
"""
import csv
import json
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

DATA = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent / "data"
OUT = Path("assets/muscles/muscles.json")


def rows(name):
    with open(DATA / name) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def osim(p):
    return (p[0], -p[2], p[1])


def das(p):
    return (-p[2], -p[0], p[1])


def add(a, b):
    return tuple(x + y for x, y in zip(a, b))


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def pronate90(p):
    # Rz(+90 deg) in our axes: (x, y) -> (-y, x).
    return (-p[1], p[0], p[2])


def norm(p):
    return math.sqrt(sum(x * x for x in p))


def align(a, b):
    """The rotation (3x3, rows) that takes the direction of a to that of b (Rodrigues)."""
    a = tuple(x / norm(a) for x in a)
    b = tuple(x / norm(b) for x in b)
    v = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    c = sum(x * y for x, y in zip(a, b))
    k = 1.0 / (1.0 + c)
    vx = ((0, -v[2], v[1]), (v[2], 0, -v[0]), (-v[1], v[0], 0))
    vx2 = [[sum(vx[i][m] * vx[m][j] for m in range(3)) for j in range(3)] for i in range(3)]
    return [[(1.0 if i == j else 0.0) + vx[i][j] + k * vx2[i][j] for j in range(3)] for i in range(3)]


def rot(r, p):
    return tuple(sum(r[i][j] * p[j] for j in range(3)) for i in range(3))


# Joint centres in the source bodies (m). gait2392_thelen2003muscle.osim: hip_r in pelvis,
# knee at 0 deg (tibia origin in femur), subtalar in talus, mtp in calcn. arm26.osim: the
# shoulder in the base (thorax) frame, the elbow in the humerus. MoBL-ARMS (Holzbaur et al.
# 2005, the lineage of arm26 and of DAS4's forearm and hand): radius origin in the ulna, the
# wrist (proximal row) in the radius and the hand in the proximal row.
HIP_IN_PELVIS = (-0.0707, -0.0661, 0.0835)
KNEE_IN_FEMUR = (-0.0045, -0.3958, 0.0)
ANKLE_IN_TIBIA = (0.0, -0.43, 0.0)
SUBTALAR_IN_TALUS = (-0.04877, -0.04195, 0.00792)
MTP_IN_CALCN = (0.1788, -0.002, 0.00108)
GH_IN_BASE = (-0.017545, -0.007, 0.17)
ELBOW_IN_HUMERUS = (0.0061, -0.2904, -0.0123)
RADIUS_IN_ULNA = (0.0004, -0.011503, 0.019999)
WRIST_IN_RADIUS = (0.018, -0.242, 0.025)
HAND_IN_WRIST = (0.003992, -0.015054, 0.002327)

# Our upper arm and forearm hang straight down at q = 0; the source segments are tilted a few
# degrees (the carrying angle of the forearm), so the points of each are turned by the rotation
# that takes the source's joint-to-joint axis onto ours, about the proximal joint.
DOWN = (0.0, 0.0, -1.0)
R_UPPER_ARM = align(osim(ELBOW_IN_HUMERUS), DOWN)
R_FOREARM = align(osim(add(RADIUS_IN_ULNA, WRIST_IN_RADIUS)), DOWN)
# Known limitation: our pronation axis is the elbow-to-wrist line, not the source's radial
# head to ulnar head line, so the pronation moment arms of the pronator quadratus (which wraps
# the distal ulna) and of the humeral head of pronator teres come out near zero.


def joint_frames():
    return {(r["model"], r["joint"]): r for r in rows("osim_joint_frames.csv")}


def coordinate_defaults(model):
    return {r["coordinate"]: float(r["default_value"]) for r in rows("osim_joint_coordinates.csv")
            if r["model"] == model}


def axis_rotation(axis, t):
    c, s_ = math.cos(t), math.sin(t)
    return {"x": ((1, 0, 0), (0, c, -s_), (0, s_, c)),
            "y": ((c, 0, s_), (0, 1, 0), (-s_, 0, c)),
            "z": ((c, -s_, 0), (s_, c, 0), (0, 0, 1))}[axis]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def chain_pose(model, joints):
    """Pose (rotation rows, origin) of the child body of the last of `joints` in the parent
    body of the first, at the coordinates' default values (osim_joint_frames.csv; every
    rotation body-fixed, in the order of the file)."""
    frames, defaults = joint_frames(), coordinate_defaults(model)
    r, o = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], (0.0, 0.0, 0.0)
    for j in joints:
        f = frames[(model, j)]
        if any(float(f[k]) != 0.0 for k in ("parent_rx_rad", "parent_ry_rad", "parent_rz_rad", "child_tx_m",
                                            "child_ty_m", "child_tz_m", "child_rx_rad", "child_ry_rad",
                                            "child_rz_rad")):
            raise ValueError(f"{model} {j}: only a parent translation is handled")
        o = add(o, rot(r, tuple(float(f[k]) for k in ("parent_tx_m", "parent_ty_m", "parent_tz_m"))))
        for spec in f["rotations"].split(";"):
            _, coordinate, axis = spec.split(":")
            r = matmul(r, axis_rotation(axis, defaults[coordinate]))
    return r, o


SC_TO_CLAVICLE = ["sc1", "sc2", "sc3"]
CLAVICLE_IN_THORAX = chain_pose("das4", SC_TO_CLAVICLE)
SCAPULA_IN_THORAX = chain_pose("das4", SC_TO_CLAVICLE + ["ac1", "ac2", "ac3"])
GH_IN_THORAX = chain_pose("das4", SC_TO_CLAVICLE + ["ac1", "ac2", "ac3", "gh1"])[1]
_back = joint_frames()[("gait2392", "back")]
BACK_IN_PELVIS = tuple(float(_back[k]) for k in ("parent_tx_m", "parent_ty_m", "parent_tz_m"))


def forearm(p_ours):
    return rot(R_FOREARM, p_ours)


# MoBL offsets relabelled to the Delft axes (x = z_osim, y = y_osim, z = -x_osim).
def osim_to_das(p):
    return (p[2], p[1], -p[0])


ATTACHMENTS = {
    "pelvis": dict(frame="segment:pelvis", landmark="{s}_hip", scale=["l_hip", "r_hip"],
                   source_length_m=2 * HIP_IN_PELVIS[2],
                   note="gait2392 pelvis; scale: hip joint spacing"),
    "thigh": dict(frame="segment:{s}_thigh", landmark="{s}_hip", scale=["{s}_hip", "{s}_knee"],
                  source_length_m=norm(KNEE_IN_FEMUR), note="gait2392 femur"),
    "shank": dict(frame="segment:{s}_shank", landmark="{s}_knee", scale=["{s}_knee", "{s}_ankle"],
                  source_length_m=norm(ANKLE_IN_TIBIA), note="gait2392 tibia"),
    "talus": dict(frame="dof:{s}_ankle_dorsiflexion", landmark="{s}_ankle",
                  scale=["{s}_ankle", "{s}_ball"],
                  source_length_m=norm(add(SUBTALAR_IN_TALUS, MTP_IN_CALCN)),
                  note="gait2392 talus; scale: ankle to metatarsophalangeal joint"),
    "foot": dict(frame="segment:{s}_foot", landmark="{s}_ankle", scale=["{s}_ankle", "{s}_ball"],
                 source_length_m=norm(add(SUBTALAR_IN_TALUS, MTP_IN_CALCN)),
                 note="gait2392 calcn (and talus below the subtalar joint)"),
    "toes": dict(frame="segment:{s}_toes", landmark="{s}_ankle", scale=["{s}_ankle", "{s}_ball"],
                 source_length_m=norm(add(SUBTALAR_IN_TALUS, MTP_IN_CALCN)), note="gait2392 toes"),
    "thorax": dict(frame="point:sternum", landmark="sternum", scale=["{s}_shoulder", "{s}_elbow"],
                   source_length_m=norm(ELBOW_IN_HUMERUS),
                   note="DAS4 thorax (origin at the incisura jugularis); scale: upper arm"),
    "shoulder_girdle": dict(frame="segment:{s}_clavicle", landmark="{s}_shoulder",
                            scale=["{s}_shoulder", "{s}_elbow"], source_length_m=norm(ELBOW_IN_HUMERUS),
                            note="arm26 base (scapula origins of biceps and triceps long head), DAS4 scapula_r of the scapulohumeral elements and clavicle_r of the clavicular deltoid and pectoralis, placed from the shoulder joint centre; they move with our clavicle DOF"),
    "girdle": dict(frame="segment:{s}_clavicle", landmark="sternum", scale=["{s}_shoulder", "{s}_elbow"],
                   source_length_m=norm(ELBOW_IN_HUMERUS),
                   note="DAS4 clavicle_r and scapula_r points of the thorax-to-girdle muscles, placed in DAS4's thorax by its SC and AC joints at their default coordinates and from our 'sternum' point like the thorax points; they move with our clavicle DOF. Scale: upper arm"),
    "torso": dict(frame="segment:l4l5_segment", landmark="{s}_hip", scale=["l_hip", "r_hip"],
                  source_length_m=2 * HIP_IN_PELVIS[2],
                  note="gait2392 torso (origin at its lumbar joint, placed from the hip joint centre through the pelvis); carried by our l4l5 segment, so the lines span the l4l5 joint, gait2392's one lumbar joint; scale: hip joint spacing"),
    "upper_arm": dict(frame="segment:{s}_upper_arm", landmark="{s}_shoulder",
                      scale=["{s}_shoulder", "{s}_elbow"], source_length_m=norm(ELBOW_IN_HUMERUS),
                      note="arm26 r_humerus, DAS4 humerus_r"),
    "ulna": dict(frame="dof:{s}_elbow_flexion", landmark="{s}_elbow", scale=["{s}_elbow", "{s}_wrist"],
                 source_length_m=norm(add(RADIUS_IN_ULNA, WRIST_IN_RADIUS)),
                 note="arm26 r_ulna_radius_hand (ulna part), DAS4 ulna_r: does not pronate"),
    "radius": dict(frame="segment:{s}_forearm", landmark="{s}_elbow", scale=["{s}_elbow", "{s}_wrist"],
                   source_length_m=norm(add(RADIUS_IN_ULNA, WRIST_IN_RADIUS)),
                   note="arm26 radial tuberosity, DAS4 radius_r: pronates"),
    "hand": dict(frame="segment:{s}_hand", landmark="{s}_wrist", scale=["{s}_elbow", "{s}_wrist"],
                 source_length_m=norm(add(RADIUS_IN_ULNA, WRIST_IN_RADIUS)),
                 note="DAS4 palm; scale: forearm"),
}

LEG = ["glut_med1", "glut_med2", "glut_med3", "glut_min1", "glut_min2", "glut_min3", "semimem",
       "semiten", "bifemlh", "bifemsh", "sar", "add_long", "add_brev", "add_mag1", "add_mag2",
       "add_mag3", "tfl", "pect", "grac", "glut_max1", "glut_max2", "glut_max3", "iliacus", "psoas",
       "quad_fem", "gem", "peri", "rect_fem", "vas_med", "vas_int", "vas_lat", "med_gas", "lat_gas",
       "soleus", "tib_post", "flex_dig", "flex_hal", "tib_ant", "per_brev", "per_long", "per_tert",
       "ext_dig", "ext_hal"]
ARM26 = {"BRA": "brachialis", "BIClong": "biceps_long", "BICshort": "biceps_short",
         "TRIlat": "triceps_lateral", "TRIlong": "triceps_long", "TRImed": "triceps_medial"}
DAS4 = {"delt_scap": "deltoid_scapular", "supra_": "supraspinatus", "infra_": "infraspinatus",
        "ter_min_": "teres_minor", "ter_maj_": "teres_major", "subscap": "subscapularis",
        "coracobr_": "coracobrachialis", "brachiorad_": "brachioradialis", "pron_teres_": "pronator_teres", "supinator_": "supinator",
        "anconeus_": "anconeus", "lat_dorsi_": "latissimus_dorsi", "pect_maj_t_": "pectoralis_major_thoracic"}
DAS4_SINGLE = {"ECRL": "extensor_carpi_radialis_longus", "ECRB": "extensor_carpi_radialis_brevis",
               "ECU": "extensor_carpi_ulnaris", "FCR": "flexor_carpi_radialis",
               "FCU": "flexor_carpi_ulnaris", "PL": "palmaris_longus", "PQ": "pronator_quadratus"}


TRUNK = ["ercspn", "intobl", "extobl"]
# DAS4 shoulder-girdle elements: from the thorax to the scapula or clavicle, and from the
# clavicle to the humerus.
GIRDLE_THORAX = {"trap_scap": "trapezius_scapular", "trap_clav_": "trapezius_clavicular",
                 "lev_scap_": "levator_scapulae", "rhomboid_": "rhomboids",
                 "serr_ant": "serratus_anterior", "pect_min_": "pectoralis_minor"}
GIRDLE_HUMERUS = {"delt_clav_": "deltoid_clavicular", "pect_maj_c_": "pectoralis_major_clavicular"}


SCAPULOHUMERAL = ("delt_scap", "supra_", "infra_", "ter_min_", "ter_maj_", "subscap", "coracobr_")


def roty(t, p):
    c, s_ = math.cos(t), math.sin(t)
    return (c * p[0] + s_ * p[2], p[1], -s_ * p[0] + c * p[2])


def rotvec(w, p):
    """Rotation of p by the rotation vector w (Rodrigues)."""
    th = norm(w)
    if th < 1e-15:
        return p
    k = tuple(x / th for x in w)
    c, s_ = math.cos(th), math.sin(th)
    kxp = (k[1] * p[2] - k[2] * p[1], k[2] * p[0] - k[0] * p[2], k[0] * p[1] - k[1] * p[0])
    kdp = sum(x * y for x, y in zip(k, p))
    return tuple(p[i] * c + kxp[i] * s_ + k[i] * kdp * (1 - c) for i in range(3))


def solve_linear(a, b):
    n = len(b)
    m = [row[:] + [b[i]] for i, row in enumerate(a)]
    for c in range(n):
        piv = max(range(c, n), key=lambda r: abs(m[r][c]))
        m[c], m[piv] = m[piv], m[c]
        for r in range(n):
            if r != c:
                f = m[r][c] / m[c][c]
                m[r] = [x - f * y for x, y in zip(m[r], m[c])]
    return [m[i][n] / m[i][i] for i in range(n)]


def fit_glenohumeral(muscles, points):
    """Pose of DAS4's humerus frame in its scapula frame at the reference posture, which the
    tables do not give: the rotation (rotation vector w) and the offset t of the humerus
    origin (the GH centre), fitted by Gauss-Newton so that every scapulohumeral element has
    the musculotendon length l_opt cos(pennation) + l_ts (muscles near their optimal length
    with the arm hanging: an assumption). The start is DAS4's default: the arm hanging
    (GH_z = 0) with its two axial rotations nearly cancelling (GH_y + GH_yy = 0.1607 rad
    about y). Returns (w, t, rms residual in m, number of elements).
    """
    cases = []
    for (model, name), pts in points.items():
        if model != "das4" or not name.startswith(SCAPULOHUMERAL):
            continue
        m = muscles[(model, name)]
        target = float(m["optimal_fiber_length_m"]) * math.cos(float(m["pennation_at_optimal_rad"])) + float(m["tendon_slack_length_m"])
        pts = sorted(pts, key=lambda r: int(r["point_index"]))
        path = [(r["body_frame"], point(r)) for r in pts]
        if any(b not in ("scapula_r", "humerus_r") for b, _ in path):
            continue
        cases.append((path, target))

    def residuals(x):
        w, t = x[:3], x[3:]
        out = []
        for path, target in cases:
            ps = [p if b == "scapula_r" else add(rotvec(w, p), t) for b, p in path]
            out.append(sum(norm(sub(ps[k + 1], ps[k])) for k in range(len(ps) - 1)) - target)
        return out

    x = [0.0, 0.7655775 - 0.6049077, 0.0, 0.0, -0.03, -0.03]
    for _ in range(100):
        r0 = residuals(x)
        jac = []
        for k in range(6):
            xp = list(x)
            xp[k] += 1e-7
            jac.append([(a - b) / 1e-7 for a, b in zip(residuals(xp), r0)])
        a = [[sum(jac[i][q] * jac[j][q] for q in range(len(r0))) + (1e-9 if i == j else 0.0) for j in range(6)] for i in range(6)]
        g = [sum(jac[i][q] * r0[q] for q in range(len(r0))) for i in range(6)]
        step = solve_linear(a, g)
        x = [u - v for u, v in zip(x, step)]
        if max(abs(v) for v in step) < 1e-11:
            break
    r = residuals(x)
    return tuple(x[:3]), tuple(x[3:]), math.sqrt(sum(v * v for v in r) / len(r)), len(r)


def moving_at_zero(note):
    # "x(q): q=[...] -> x=[...] | y(q): ..." : linear interpolation at q = 0.
    out = []
    for part in note.split("|"):
        part = part.split(":", 1)[1] if part.strip().startswith("moving") else part
        qs = [float(v) for v in part.split("q=[")[1].split("]")[0].split()]
        vs = [float(v) for v in part.split("-> ")[1].split("=[")[1].split("]")[0].split()]
        for k in range(len(qs) - 1):
            if qs[k] <= 0.0 <= qs[k + 1]:
                t = (0.0 - qs[k]) / (qs[k + 1] - qs[k])
                out.append(vs[k] + t * (vs[k + 1] - vs[k]))
                break
        else:
            raise ValueError(note)
    return tuple(out)


def active_at_zero(note):
    lo, hi = note.split("[")[1].split("]")[0].split()
    return float(lo) <= 0.0 <= float(hi)


def point(r):
    if r["point_type"] == "MovingPathPoint":
        note = r["note"]
        note = note[note.index("x(q)"):]
        return moving_at_zero(note)
    return (float(r["x_m"]), float(r["y_m"]), float(r["z_m"]))


def fmm_spline(x, y):
    """Coefficients (b, c, d) of the cubic spline through (x, y) with Forsythe, Malcolm and
    Moler's end conditions (their `spline`; OpenSim's SimmSpline): y_i + b_i t + c_i t^2 + d_i t^3
    on [x_i, x_i+1). Two knots give the straight line."""
    n = len(x)
    b, c, d = [0.0] * n, [0.0] * n, [0.0] * n
    if n == 2:
        b[0] = b[1] = (y[1] - y[0]) / (x[1] - x[0])
        return b, c, d
    if n < 4:
        raise ValueError("three-knot splines are not used here")
    nm1 = n - 1
    d[0] = x[1] - x[0]
    c[1] = (y[1] - y[0]) / d[0]
    for i in range(1, nm1):
        d[i] = x[i + 1] - x[i]
        b[i] = 2.0 * (d[i - 1] + d[i])
        c[i + 1] = (y[i + 1] - y[i]) / d[i]
        c[i] = c[i + 1] - c[i]
    b[0], b[nm1] = -d[0], -d[n - 2]
    c[0] = c[2] / (x[3] - x[1]) - c[1] / (x[2] - x[0])
    c[nm1] = c[n - 2] / (x[nm1] - x[n - 3]) - c[n - 3] / (x[n - 2] - x[n - 4])
    c[0] = c[0] * d[0] * d[0] / (x[3] - x[0])
    c[nm1] = -c[nm1] * d[n - 2] * d[n - 2] / (x[nm1] - x[n - 4])
    for i in range(1, n):
        t = d[i - 1] / b[i - 1]
        b[i] -= t * d[i - 1]
        c[i] -= t * c[i - 1]
    c[nm1] /= b[nm1]
    for i in range(nm1 - 1, -1, -1):
        c[i] = (c[i] - d[i] * c[i + 1]) / b[i]
    b[nm1] = (y[nm1] - y[n - 2]) / d[n - 2] + d[n - 2] * (c[n - 2] + 2.0 * c[nm1])
    for i in range(nm1):
        b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i])
        d[i] = (c[i + 1] - c[i]) / d[i]
        c[i] *= 3.0
    c[nm1] *= 3.0
    d[nm1] = d[n - 2]
    return b, c, d


def moving_functions(note):
    """{'x': (q, v), 'y': ..., 'z': ...} of a moving point's note (its knot lists)."""
    out = {}
    for part in note[note.index("x(q)"):].split("|"):
        axis = part.strip()[0]
        qs = [float(v) for v in part.split("q=[")[1].split("]")[0].split()]
        vs = [float(v) for v in part.split("-> ")[1].split("=[")[1].split("]")[0].split()]
        out[axis] = (qs, vs)
    return out


def spline_value(x, y, coefficients, t):
    """Value at t (within the knots) of the spline fmm_spline(x, y) = coefficients."""
    b, c, d = coefficients
    k = max(i for i in range(len(x)) if x[i] <= t) if t > x[0] else 0
    k = min(k, len(x) - 2)
    h = t - x[k]
    return y[k] + h * (b[k] + h * (c[k] + h * d[k]))


def knee_translation():
    """gait2392's tibia origin in its femur as a function of knee_angle_r: (x(a), y(a)) from
    data/osim_joint_translations.csv (SimmSplines; z stays 0)."""
    fs = {}
    for r in rows("osim_joint_translations.csv"):
        if (r["model"], r["joint"], r["coordinate"]) != ("gait2392", "knee_r", "knee_angle_r"):
            continue
        x = [float(v) for v in r["x"].split()]
        y = [float(v) for v in r["y"].split()]
        fs[r["axis"]] = (x, y, fmm_spline(x, y))
    fx, fy = fs["1 0 0"], fs["0 1 0"]
    return lambda a: (spline_value(fx[0], fx[1], fx[2], a), spline_value(fy[0], fy[1], fy[2], a), 0.0)


# The knots of our quadriceps insertions' splines: knee_angle_r from -120 deg (gait2392's
# flexion limit; ours is 140, beyond which the points stay put) to +10 deg (its extension
# limit, so that our straight knee lies inside), every 2.5 deg.
KNEE_KNOTS = [round(math.radians(-120.0 + 2.5 * k), 9) for k in range(53)]


def moving_gait(r):
    """A gait2392 tibia moving point (the quadriceps' insertion: the patellar ligament's, where
    gait2392 moves the point instead of modelling the patella) as the asset's moving offsets.

    gait2392's knee also translates the tibia (its origin at T(a) in the femur, the femoral
    rollback: 12 mm lower at 70 deg of flexion), and our knee is a hinge about T(0), so the
    point in our shank is p(a) + Rz(a)^T (T(a) - T(0)) in the tibia's axes: where gait2392 puts
    it relative to the femur. That function is sampled at KNEE_KNOTS and splined (FMM) again,
    each of our axes (x, -z, y) of the tibia's; an axis that is constant stays a constant
    offset (null). The coordinate is knee_angle_r = -(our knee flexion)."""
    if not r["note"].startswith("moving point, function of knee_angle_r") or r["body_frame"] != "tibia_r":
        raise ValueError(r["note"][:60])
    f = {k: (q, v, fmm_spline(q, v)) for k, (q, v) in moving_functions(r["note"]).items()}
    translation = knee_translation()
    t0 = translation(0.0)

    def in_tibia(a):
        p = tuple(spline_value(*f[k], a) for k in "xyz")
        dt = sub(translation(a), t0)
        c, s_ = math.cos(a), math.sin(a)
        # Rz(a)^T dt
        return add(p, (c * dt[0] + s_ * dt[1], -s_ * dt[0] + c * dt[1], dt[2]))

    samples = [osim(in_tibia(a)) for a in KNEE_KNOTS]
    out = []
    for axis in range(3):
        vs = [round(p[axis], 9) for p in samples]
        if all(v == vs[0] for v in vs):
            out.append(None)
            continue
        b, c, d = fmm_spline(KNEE_KNOTS, vs)
        out.append({"x": KNEE_KNOTS, "y": vs, "b": b, "c": c, "d": d})
    return {"dof": "{s}_knee_flexion", "source_per_rad": -1.0, "offset_m": out}


def map_gait(body, p):
    if body == "pelvis":
        return "pelvis", osim(sub(p, HIP_IN_PELVIS))
    if body == "torso":
        return "torso", osim(sub(add(p, BACK_IN_PELVIS), HIP_IN_PELVIS))
    if body == "femur_r":
        return "thigh", osim(p)
    if body == "tibia_r":
        return "shank", osim(p)
    if body == "talus_r":
        return "talus", osim(p)
    if body == "calcn_r":
        return "foot", osim(add(p, SUBTALAR_IN_TALUS))
    if body == "toes_r":
        return "toes", osim(add(add(p, MTP_IN_CALCN), SUBTALAR_IN_TALUS))
    raise ValueError(body)


def map_arm26(muscle, body, p, last):
    if body == "base":
        return "shoulder_girdle", osim(sub(p, GH_IN_BASE))
    if body == "r_humerus":
        return "upper_arm", rot(R_UPPER_ARM, osim(p))
    if body == "r_ulna_radius_hand":
        if muscle.startswith("BIC") and last:
            # The biceps inserts on the radial tuberosity: it turns with the radius (arm26's
            # forearm is in full supination).
            return "radius", pronate90(forearm(osim(p)))
        return "ulna", forearm(osim(p))
    raise ValueError(body)


GH_FIT = None


def body_fixed_xyz(a):
    """Rows of Rx(a0) Ry(a1) Rz(a2)."""
    cx, sx, cy, sy, cz, sz = (math.cos(a[0]), math.sin(a[0]), math.cos(a[1]), math.sin(a[1]),
                              math.cos(a[2]), math.sin(a[2]))
    rx = ((1, 0, 0), (0, cx, -sx), (0, sx, cx))
    ry = ((cy, 0, sy), (0, 1, 0), (-sy, 0, cy))
    rz = ((cz, -sz, 0), (sz, cz, 0), (0, 0, 1))
    mul = lambda a, b: tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)) for i in range(3))
    return mul(mul(rx, ry), rz)


def arm26_wraps():
    """{muscle: [wrap dict]} for the humerus cylinders of data/opensim/arm26.osim."""
    root = ET.parse(DATA / "opensim" / "arm26.osim").getroot()
    cylinders = {}
    for body in root.iter("Body"):
        for w in body.iter("WrapCylinder"):
            nums = lambda tag: [float(v) for v in w.find(tag).text.split()]
            cylinders[w.get("name")] = dict(body=body.get("name"), rotation=nums("xyz_body_rotation"),
                                            translation=nums("translation"), radius=nums("radius")[0],
                                            length=nums("length")[0], quadrant=w.find("quadrant").text.strip())
    out = {}
    for m in root.iter("Thelen2003Muscle"):
        for pw in m.iter("PathWrap"):
            c = cylinders.get(pw.find("wrap_object").text.strip())
            if c is None or c["body"] != "r_humerus":
                continue
            r = body_fixed_xyz(c["rotation"])
            column = lambda j: tuple(r[i][j] for i in range(3))
            att, centre = map_arm26(m.get("name"), "r_humerus", tuple(c["translation"]), False)
            rng = [int(v) for v in pw.find("range").text.split()]
            out.setdefault(m.get("name"), []).append({
                "name": pw.find("wrap_object").text.strip(),
                "shape": "cylinder",
                "attachment": att,
                "offset_m": [round(v, 6) for v in centre],
                "axis": [round(v, 6) for v in rot(R_UPPER_ARM, osim(column(2)))],
                "x_axis": [round(v, 6) for v in rot(R_UPPER_ARM, osim(column(0)))],
                "radius_m": c["radius"],
                "length_m": c["length"],
                # Anterior (+x) for brachialis, posterior (-x) for the triceps (see the
                # module docstring).
                "quadrant": "x" if m.get("name") == "BRA" else "-x",
                "range": rng,
            })
    return out


# Rajagopal2016's knee centre in its femur and in its tibia (walker_knee_r's parent and child
# offset frames, of equal orientation): its femur and tibia frames have gait2392's axes, so its
# condylar and shank surfaces and its gastrocnemius origins are placed from the knee centre: a
# femur point t is KNEE_IN_FEMUR + (t - KNEE_IN_FEMUR_RAJAGOPAL) in gait2392's femur, a tibia
# point t - KNEE_IN_TIBIA_RAJAGOPAL in gait2392's tibia (origin at the knee centre).
KNEE_IN_FEMUR_RAJAGOPAL = (-0.00809, -0.40796, -0.00275)
KNEE_IN_TIBIA_RAJAGOPAL = (-0.00808954, -0.0035348, -0.00148474)
# Rajagopal2016's knee lines and the gait2392 lines of ours that take their surfaces.
RAJAGOPAL_TO_GAIT = {"recfem_r": "rect_fem_r", "vasmed_r": "vas_med_r", "vasint_r": "vas_int_r",
                     "vaslat_r": "vas_lat_r", "gasmed_r": "med_gas_r", "gaslat_r": "lat_gas_r"}
GASTROCNEMIUS = {"med_gas_r": "gasmed_r", "lat_gas_r": "gaslat_r"}
SHAPES = {"WrapCylinder": "cylinder", "WrapSphere": "sphere", "WrapEllipsoid": "ellipsoid"}


def map_rajagopal(body, p):
    if body == "femur_r":
        return map_gait("femur_r", add(KNEE_IN_FEMUR, sub(p, KNEE_IN_FEMUR_RAJAGOPAL)))
    if body == "tibia_r":
        return map_gait("tibia_r", sub(p, KNEE_IN_TIBIA_RAJAGOPAL))
    if body == "calcn_r":
        return map_gait("calcn_r", p)
    raise ValueError(body)


def transferred_wraps():
    """{(source model, muscle): [wrap dict]} for the surfaces of data/osim_wrap_objects.csv:
    Rajagopal2016's femoral condyles and shank cylinders for gait2392's knee lines, DAS4's
    humeral head, humerus and thorax surfaces for its shoulder lines, each muscle's in the
    order of the source's PathWrapSet (see the module docstring)."""
    out = {}
    for w in rows("osim_wrap_objects.csv"):
        if w["active"] != "true":
            raise ValueError(w["wrap"])
        r = body_fixed_xyz([float(v) for v in w["rotation_rad"].split()])
        column = lambda j: tuple(r[i][j] for i in range(3))
        t = tuple(float(v) for v in w["translation_m"].split())
        if w["model"] == "rajagopal2016":
            att, centre = map_rajagopal(w["body"], t)
            linear = osim
            model, rename = "gait2392", RAJAGOPAL_TO_GAIT
        elif w["model"] == "das4" and w["body"] in ("thorax", "humerus_r"):
            att, centre = map_das(w["body"], t)
            linear = das if w["body"] == "thorax" else (lambda v: rot(R_UPPER_ARM, das(v)))
            model, rename = "das4", None
        else:
            raise ValueError(f"{w['model']} {w['body']}")
        sizes = [float(v) for v in w["size_m"].split()]
        shape = SHAPES[w["type"]]
        entry = {"name": w["wrap"], "shape": shape, "attachment": att,
                 "offset_m": [round(v, 6) for v in centre],
                 "axis": [round(v, 6) for v in linear(column(2))],
                 "x_axis": [round(v, 6) for v in linear(column(0))]}
        if shape == "ellipsoid":
            entry["radii_m"] = sizes
        else:
            entry["radius_m"] = sizes[0]
        if shape == "cylinder":
            entry["length_m"] = float(w["length_m"])
        entry["quadrant"] = w["quadrant"]
        for u in w["used_by"].split(";"):
            name, rest = u.split("[")
            rng, order = rest.split("]@")
            name = rename[name] if rename else name
            out.setdefault((model, name), []).append((int(order), dict(entry, range=[int(v) for v in rng.split()])))
    return {k: [e for _, e in sorted(v, key=lambda oe: oe[0])] for k, v in out.items()}


def map_das(body, p):
    if body == "scapula_r":
        w, t, _, _ = GH_FIT
        # Into the humerus frame at the reference pose, then as a humerus point.
        return "shoulder_girdle", rot(R_UPPER_ARM, das(rotvec(tuple(-v for v in w), sub(p, t))))
    if body == "thorax":
        return "thorax", das(p)
    if body == "humerus_r":
        return "upper_arm", rot(R_UPPER_ARM, das(p))
    if body == "ulna_r":
        return "ulna", forearm(das(p))
    if body == "radius_r":
        return "radius", forearm(das(add(p, osim_to_das(RADIUS_IN_ULNA))))
    if body == "palm":
        return "hand", rot(R_FOREARM, das(add(p, osim_to_das(HAND_IN_WRIST))))
    raise ValueError(body)


def das_in_thorax(body, p):
    """A DAS4 clavicle, scapula or thorax point in DAS4's thorax at the default coordinates."""
    if body == "thorax":
        return p
    r, o = {"clavicle_r": CLAVICLE_IN_THORAX, "scapula_r": SCAPULA_IN_THORAX}[body]
    return add(o, rot(r, p))


def map_girdle_thorax(body, p):
    if body == "thorax":
        return "thorax", das(p)
    return "girdle", das(das_in_thorax(body, p))


def map_girdle_humerus(body, p):
    if body == "clavicle_r":
        return "shoulder_girdle", das(sub(das_in_thorax(body, p), GH_IN_THORAX))
    if body == "humerus_r":
        return map_das(body, p)
    raise ValueError(body)


def das_elements(names, prefix):
    return [n for n in names if n.startswith(prefix) or n.startswith(prefix.rstrip("_")) and n[len(prefix) - 1:].isdigit()]


def main():
    global GH_FIT
    muscles = {(r["model"], r["muscle"]): r for r in rows("osim_muscles.csv")}
    points = {}
    for r in rows("osim_muscle_path_points.csv"):
        points.setdefault((r["model"], r["muscle"]), []).append(r)
    GH_FIT = fit_glenohumeral(muscles, points)
    global CHAIN_NOTE
    r_scap, _ = SCAPULA_IN_THORAX
    w, _t, _, _ = GH_FIT
    # The fitted humerus orientation in DAS4's thorax against the thorax axes (ours hang the
    # humerus along them): the angle of R_scapula R(w).
    hum = [rot(r_scap, rotvec(w, e)) for e in ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
    trace = sum(hum[i][i] for i in range(3))
    angle = math.degrees(math.acos(max(-1.0, min(1.0, (trace - 1.0) / 2.0))))
    sc = tuple(float(joint_frames()[("das4", "sc1")][k]) for k in ("parent_tx_m", "parent_ty_m", "parent_tz_m"))
    CHAIN_NOTE = (sc, GH_IN_THORAX, angle)
    print("DAS4 humerus in scapula: w = (%.4f, %.4f, %.4f) rad, t = (%.4f, %.4f, %.4f) m, rms %.4f m over %d elements" % (*GH_FIT[0], *GH_FIT[1], GH_FIT[2], GH_FIT[3]))
    out = []

    wraps = arm26_wraps()
    transferred = transferred_wraps()

    def emit(model, name, group, mapper):
        m = muscles[(model, name)]
        pts = sorted(points[(model, name)], key=lambda r: int(r["point_index"]))
        path = []
        own_wraps = wraps.get(name, []) if model == "arm26" else transferred.get((model, name), [])
        if model == "gait2392" and name in GASTROCNEMIUS:
            # Rajagopal2016's path, whose surfaces it wraps (see the module docstring).
            pts = sorted(points[("rajagopal2016", GASTROCNEMIUS[name])], key=lambda r: int(r["point_index"]))
            mapper = lambda b, p, _l: map_rajagopal(b, p)
        for k, r in enumerate(pts):
            if r["point_type"] == "ConditionalPathPoint" and not active_at_zero(r["note"]):
                continue
            att, off = mapper(r["body_frame"], point(r), k == len(pts) - 1)
            entry = {"attachment": att, "offset_m": [round(v, 6) for v in off]}
            if model == "gait2392" and r["point_type"] == "MovingPathPoint":
                entry["moving"] = moving_gait(r)
            path.append(entry)
        fmax = float(m["max_isometric_force_N"])
        out.append({
            "name": name.removesuffix("_r"),
            "muscle": group,
            "source": model,
            "pcsa_cm2": round(fmax / 60.0, 4),
            "optimal_fibre_length_m": float(m["optimal_fiber_length_m"]),
            "tendon_slack_length_m": float(m["tendon_slack_length_m"]),
            "pennation_rad": float(m["pennation_at_optimal_rad"]),
            "path": path,
            **({"wraps": own_wraps} if own_wraps else {}),
        })

    for name in LEG:
        emit("gait2392", name + "_r", name, lambda b, p, _l: map_gait(b, p))
    for name, group in ARM26.items():
        emit("arm26", name, group, lambda b, p, l, n=name: map_arm26(n, b, p, l))
    das_names = [r["muscle"] for r in rows("osim_muscles.csv") if r["model"] == "das4"]
    for prefix, group in DAS4.items():
        for name in das_names:
            if name.startswith(prefix) or name.startswith(prefix.rstrip("_")) and name[len(prefix) - 1:].isdigit():
                emit("das4", name, group, lambda b, p, _l: map_das(b, p))
    for name, group in DAS4_SINGLE.items():
        emit("das4", name, group, lambda b, p, _l: map_das(b, p))
    for prefix, group in GIRDLE_THORAX.items():
        for name in das_elements(das_names, prefix):
            emit("das4", name, group, lambda b, p, _l: map_girdle_thorax(b, p))
    for prefix, group in GIRDLE_HUMERUS.items():
        for name in das_elements(das_names, prefix):
            emit("das4", name, group, lambda b, p, _l: map_girdle_humerus(b, p))
    for name in TRUNK:
        emit("gait2392", name + "_r", name, lambda b, p, _l: map_gait(b, p))
    doc = {
        "about": "Muscle paths of the right side, as offsets (m, source size) from our landmarks in our world axes at q = 0; generated by scripts/gen_muscles.py from data/ (osim_muscles.csv, osim_muscle_path_points.csv; joint frames from osim_joint_frames.csv and default coordinates from osim_joint_coordinates.csv). pcsa_cm2 = Fmax / 60 N/cm^2, so that 600 kPa x PCSA (founding paper eq. 4) gives back the source's Fmax.",
        "sources": {
            "gait2392": "OpenSim gait2392_thelen2003muscle.osim (opensim-models commit 20a888b): Delp et al. 1990, Anderson & Pandy 1999; CC BY 3.0",
            "arm26": "OpenSim arm26.osim (opensim-models commit 20a888b): Holzbaur, Murray & Delp 2005; CC BY 3.0",
            "das4": "das4_v4.osim, github.com/AbdnBiomechEng/arm-model commit 9fa4615 (MIT): elements from Klein Breteler et al. 1999; wrist muscles from the Murray/MoBL-ARMS hand model",
        },
        "notes": [
            "Frames: OpenSim bodies (x anterior, y up, z right) map to ours as (x, -z, y); DAS4 bodies (x lateral, y up, z dorsal; its forearm and palm frames are those of the mid-prone forearm) as (-z, -x, y). Upper-arm and forearm points are turned about the proximal joint so that the source's joint-to-joint axis hangs straight down like ours.",
            "Joint centres in the source bodies: gait2392 hip, knee (at 0 deg), ankle, subtalar and mtp locations; arm26 shoulder (in the base frame) and elbow; MoBL-ARMS radius-in-ulna, wrist and hand offsets (see scripts/gen_muscles.py).",
            "DAS4 gives no glenohumeral position in its scapula frame: the humerus pose there (rotation vector w, offset t) was fitted to the lengths of the %d scapulohumeral elements (l_opt cos(pennation) + l_ts with the arm hanging): w = (%.4f, %.4f, %.4f) rad, t = (%.4f, %.4f, %.4f) m, rms length error %.4f m. Scapula points move with our clavicle DOF." % (GH_FIT[3], *GH_FIT[0], *GH_FIT[1], GH_FIT[2]),
            "DAS4 thorax points are placed from our 'sternum' point (DAS4's thorax origin is the incisura jugularis) and scaled by the upper-arm length ratio (the tables give no thorax size).",
            "Conditional path points are kept when active at the source's zero coordinates and moving points are fixed at their value there, except the quadriceps' insertions. Paths are piecewise straight through fixed points, except over wrap surfaces (each muscle's obstacle set, in order; r = -dL/dq stays exact): arm26's elbow cylinder TRI (from opensim-core's arm26.osim, data/opensim) for the triceps and brachialis; DAS4's humeral-head spheres, humerus cylinders and thorax ellipsoid (wrapped over its least-length plane section, where DAS4 uses OpenSim's hybrid plane, so that r = -dL/dq holds) for its deltoids, rotator cuff, teres, latissimus, pectoralis major and serratus anterior; Rajagopal2016's femoral cylinder KnExt_at_fem_r for the quadriceps and its shank and condylar cylinders for the gastrocnemius (data/osim_wrap_objects.csv).",
            "Knee: the quadriceps insertions move with the knee angle as gait2392 moves them relative to the femur (its MovingPathPoint splines and the tibia's translation, the femoral rollback, data/osim_joint_translations.csv), splined over -120..+10 deg of gait2392's knee_angle_r; gait2392's deep-flexion femoral via points are replaced by Rajagopal2016's KnExt_at_fem_r cylinder. The gastrocnemius lines take Rajagopal2016's path (origins, insertion) and its GasMed/GasLat_at_shank_r and Gastroc_at_condyles_r cylinders, with gait2392's muscle parameters; Rajagopal2016's femur and tibia points are placed from its knee centre.",
            "Shoulder girdle (DAS4): the clavicle and scapula frames are placed in DAS4's thorax by the model's own joints (data/osim_joint_frames.csv, from das4_v4.osim: SC joint sc1-sc3 at (%.4f, %.4f, %.4f) m in the thorax, rotations SC_y, SC_z, SC_x; AC joint ac1-ac3 at (0.2077, -0.0001, 0.0282) m in the clavicle, rotations AC_y, AC_z, AC_x; GH centre gh1 at (0.002, -0.023, -0.0439) m in the scapula) at the default coordinates, which are our clavicle DOF's zero (SC_z 5 deg, SC_y -33.5 deg). The GH centre is then at (%.4f, %.4f, %.4f) m in DAS4's thorax. Trapezius (scapular and clavicular parts), levator scapulae, rhomboids, serratus anterior and pectoralis minor keep DAS4's geometry from the incisura jugularis (our 'sternum' point, attachment 'girdle'); the clavicular deltoid and pectoralis keep it from the GH centre (our shoulder joint centre, attachment 'shoulder_girdle'), so every line has its DAS4 length at q = 0. DAS4's thorax carries the cervical origins of levator scapulae and the clavicular trapezius, so on our body they are fixed to the thorax and do not span the neck DOF. The scapulohumeral elements keep the fitted humerus-in-scapula pose above, which is %.0f deg from the pose the DAS4 joints give at their defaults with the humerus hanging along the thorax axes: the two placements of the scapula differ." % (*CHAIN_NOTE[0], *CHAIN_NOTE[1], CHAIN_NOTE[2]),
            "Back and abdomen (gait2392 ercspn, intobl, extobl): torso points are offsets from gait2392's lumbar joint, which lies at (%.4f, %.4f, %.4f) m in its pelvis (data/osim_joint_frames.csv, joint 'back'); they are placed from the hip joint centre through the pelvis (0.69-0.72 of stature on our body, above the T12/L1 joint) and carried by our l4l5 segment, so the lines span our L4/L5 joint, which stands for gait2392's single lumbar joint (its torso is rigid above it). Spanning T12/L1 as well would give six equations (flexion, lateral bending, rotation at two joints) for six lines, generally without a solution in [0, 1]; T12/L1 keeps torques without muscles. The thoracic joints t6t7 and t1t2 have no muscle data (gait2392's torso is one rigid body above the lumbar joint) and keep torques without muscles." % BACK_IN_PELVIS,
            "Not included: the neck (no muscle data: none of the source models in data/ - gait2392, arm26, Rajagopal2016, DAS4 - has neck muscles, so the neck and head DOF keep torques without muscles), the thoracic spine (see above), finger muscles, the rectus abdominis (not in gait2392). The pronation axis of our forearm is the elbow-to-wrist line, so pronator quadratus and the humeral head of pronator teres get near-zero pronation moment arms.",
            "Fibre and tendon lengths are scaled with the segments; Fmax (600 kPa x PCSA) is not scaled with body size.",
        ],
        # DOF of our body that no muscle here spans, by name prefix, and why (the muscle crate
        # reports these with the torques that stay without muscles).
        "without_muscles": [
            {"dof_prefixes": ["neck_", "head_"],
             "reason": "neck: no muscle data (none of gait2392, arm26, Rajagopal2016, DAS4 has neck muscles)"},
            {"dof_prefixes": ["t12l1_"],
             "reason": "T12/L1: no muscle data (gait2392 has one lumbar joint; its erector spinae and obliques span our L4/L5)"},
            {"dof_prefixes": ["t6t7_", "t1t2_"],
             "reason": "thoracic spine: no muscle data (gait2392's torso is rigid above its lumbar joint)"},
            {"dof_prefixes": ["{s}_thumb_", "{s}_index_", "{s}_middle_", "{s}_ring_", "{s}_little_"],
             "reason": "fingers: finger muscles not included"},
        ],
        "attachments": ATTACHMENTS,
        "muscles": out,
    }
    OUT.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"{len(out)} muscles -> {OUT}")


main()
