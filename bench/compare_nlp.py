#!/usr/bin/env python3
"""Compare the mannequin posture solver with reference NLP solvers.

The problem file (JSON, exported by the mannequin CLI) describes a kinematic
tree, joint bounds, a comfort/displacement objective and point targets; see
README.md in this folder for the schema.  This script rebuilds the same NLP
symbolically in CasADi (SX) and solves it from the file's start posture `q0`
with

  * IPOPT  (casadi.nlpsol, exact Hessian by CasADi AD), and
  * SLSQP  (scipy.optimize.minimize, gradients and Jacobians from CasADi),

then reports wall times (median of several solve calls, model construction
excluded), iterations, objective, constraint violation, and how each peer
compares with the mannequin result stored in the file under "ours".

Usage:
    python3 compare_nlp.py PROBLEM.json [--runs 7] [--json OUT.json]
    python3 compare_nlp.py --self-test [--json OUT.json]
    python3 compare_nlp.py --write-synthetic PROBLEM.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
import scipy
import scipy.optimize

# Relative objective tolerance for "same objective as ours".
OBJECTIVE_RTOL = 1e-4
# Two postures closer than this (max over revolute DOF) count as the same
# local optimum.  Prismatic DOF are compared separately, in metres.
SAME_POSTURE_DEG = 0.1
SAME_POSTURE_M = 1e-4
# A solution is feasible when no equality or bound is violated by more.
FEASIBILITY_TOL = 1e-6


# --------------------------------------------------------------------------
# Problem description
# --------------------------------------------------------------------------

@dataclass
class Problem:
    n: int
    parents: list[int]
    kinds: list[str]                # "revolute" | "prismatic"
    parent_from_joint_zero: np.ndarray  # (n, 4, 4)
    lower: np.ndarray               # joint ranges (the objective's normalisation)
    upper: np.ndarray
    neutral: np.ndarray
    dof_weights: np.ndarray
    weights: dict                   # measure weights (all five, 0 when absent)
    discomfort_g: float
    constraints: list[dict]         # each with "kind": target | plane | axis
    eq_rows: list[dict]             # owner of each equality row, in our order
    ineq_rows: list[dict]           # owner of each inequality row, in our order
    q0: np.ndarray
    bound_lower: np.ndarray         # variable bounds (frozen DOF pinned)
    bound_upper: np.ndarray
    variable: np.ndarray            # bool: a variable of our reduced problem
    mass_kg: np.ndarray | None = None
    com_in_joint: np.ndarray | None = None
    gravity: float = 9.81
    potential_energy: dict | None = None
    look_at: np.ndarray | None = None
    gaze: dict | None = None
    balance: dict | None = None
    spheres: list[dict] | None = None
    obstacles: list[dict] | None = None
    unsupported: list[str] | None = None
    ours: dict | None = None        # the mannequin result, if present
    source: dict | None = None

    @property
    def lbx(self) -> np.ndarray:
        """Bounds the peers solve with: DOF that are not variables held at q0."""
        return np.where(self.variable, self.bound_lower, self.q0)

    @property
    def ubx(self) -> np.ndarray:
        return np.where(self.variable, self.bound_upper, self.q0)

    @property
    def fixed(self) -> np.ndarray:
        """Mask of DOF the peers do not move (bounds pin them)."""
        return self.lbx == self.ubx

    @property
    def revolute(self) -> np.ndarray:
        return np.array([k == "revolute" for k in self.kinds])

    @property
    def targets(self) -> list[dict]:
        return [c for c in self.constraints if c["kind"] == "target"]

    def describe(self) -> str:
        kinds: dict[str, int] = {}
        for c in self.constraints:
            key = c["kind"] + (f" {c['side']}" if c["kind"] == "plane" else "")
            kinds[key] = kinds.get(key, 0) + 1
        parts = [f"{v} {k}" for k, v in sorted(kinds.items())]
        pairs = sum(r["owner"] == "self_collision" for r in self.ineq_rows)
        if pairs:
            parts.append(f"{pairs} self-collision pairs")
        near = sum(r["owner"] == "obstacle" for r in self.ineq_rows)
        if near:
            parts.append(f"{near} sphere-obstacle pairs")
        if self.balance:
            parts.append(f"balance ({len(self.balance['hull'])} edges)")
        if self.look_at is not None and self.weights["vision"] != 0:
            parts.append("vision")
        if self.weights["potential_energy"] != 0:
            parts.append("potential energy")
        return ", ".join(parts) or "no constraints"


def _default_rows(constraints: list[dict]) -> tuple[list[dict], list[dict]]:
    """Row owners in our order when the file does not list them."""
    eq, ineq = [], []
    for k, c in enumerate(constraints):
        n_eq, n_in = {"target": (3, 0), "axis": (2, 1)}.get(
            c["kind"], (1, 0) if c.get("side") == "on" else (0, 1))
        eq += [{"owner": "constraint", "index": k}] * n_eq
        ineq += [{"owner": "constraint", "index": k}] * n_in
    return eq, ineq


def parse_problem(data: dict) -> Problem:
    """Build a Problem from the JSON schema, checking shapes and invariants."""
    n = int(data["n"])

    def vec(key: str, default=None) -> np.ndarray:
        if key not in data and default is not None:
            return np.asarray(default, dtype=float)
        v = np.asarray(data[key], dtype=float)
        if v.shape != (n,):
            raise ValueError(f"'{key}' must have {n} entries, has {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"'{key}' has a non-finite entry")
        return v

    parents = [int(p) for p in data["parents"]]
    kinds = [str(k) for k in data["kinds"]]
    if len(parents) != n or len(kinds) != n:
        raise ValueError("'parents' and 'kinds' must have n entries")
    for i, p in enumerate(parents):
        if not (-1 <= p < i):
            raise ValueError(f"parents[{i}] = {p}: must be -1 or a lower index")
    for i, k in enumerate(kinds):
        if k not in ("revolute", "prismatic"):
            raise ValueError(f"kinds[{i}] = {k!r}: expected revolute or prismatic")

    t0 = np.asarray(data["parent_from_joint_zero"], dtype=float)
    if t0.shape != (n, 16):
        raise ValueError(f"'parent_from_joint_zero' must be {n} x 16, is {t0.shape}")
    t0 = t0.reshape(n, 4, 4)  # row-major 4x4 per joint

    lower, upper = vec("lower"), vec("upper")
    if np.any(lower > upper):
        raise ValueError("some lower bound exceeds its upper bound")

    if "constraints" in data:
        constraints = [dict(c) for c in data["constraints"]]
    else:  # the first schema: point targets only
        constraints = [{"kind": "target", **t} for t in data.get("targets", [])]
    for k, c in enumerate(constraints):
        if c["kind"] not in ("target", "plane", "axis"):
            raise ValueError(f"constraint {k}: unknown kind {c['kind']!r}")
        if not (0 <= int(c["joint"]) < n):
            raise ValueError(f"constraint {k}: joint {c['joint']} out of range")
        if c["kind"] == "plane" and c["side"] not in ("on", "above"):
            raise ValueError(f"constraint {k}: side {c['side']!r}")
    eq_rows, ineq_rows = _default_rows(constraints)
    eq_rows = data.get("eq_rows", eq_rows)
    ineq_rows = data.get("ineq_rows", ineq_rows)

    ours = data.get("ours")
    if ours is not None:
        for key in ("q", "objective", "solve_secs_median"):
            if key not in ours:
                raise ValueError(f"'ours' lacks '{key}'")
        if len(ours["q"]) != n:
            raise ValueError(f"'ours.q' must have {n} entries")

    w = data["weights"]
    weights = {k: float(w.get(k, 0.0)) for k in
               ("joint_displacement", "discomfort", "potential_energy", "vision", "head_tilt")}
    mass = data.get("mass_kg")
    com = data.get("com_in_joint")
    look_at = data.get("look_at")
    q0 = vec("q0")
    return Problem(
        n=n, parents=parents, kinds=kinds, parent_from_joint_zero=t0,
        lower=lower, upper=upper, neutral=vec("neutral"),
        dof_weights=vec("dof_weights"), weights=weights,
        discomfort_g=float(data["discomfort_g"]),
        constraints=constraints, eq_rows=eq_rows, ineq_rows=ineq_rows, q0=q0,
        bound_lower=vec("bound_lower", lower), bound_upper=vec("bound_upper", upper),
        variable=np.asarray(data.get("variable", [True] * n), dtype=bool),
        mass_kg=None if mass is None else vec("mass_kg"),
        com_in_joint=None if com is None else np.asarray(com, float).reshape(n, 3),
        gravity=float(data.get("gravity_mps2", 9.81)),
        potential_energy=data.get("potential_energy"),
        look_at=None if look_at is None else np.asarray(look_at, float),
        gaze=data.get("gaze"), balance=data.get("balance"),
        spheres=data.get("spheres"), obstacles=data.get("obstacles", []),
        unsupported=list(data.get("unsupported", [])),
        ours=ours, source=data.get("source"),
    )


def load_problem(path: Path) -> Problem:
    with open(path) as fh:
        data = json.load(fh)
    try:
        return parse_problem(data)
    except KeyError as err:
        raise ValueError(f"{path}: missing field {err}") from None
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


# --------------------------------------------------------------------------
# Model: forward kinematics, objective and constraints
# --------------------------------------------------------------------------
# Built once symbolically (CasADi SX).  Every formula is written once, over a
# small "backend" (CasADi or NumPy), so the self-test can evaluate the same
# schema with plain NumPy forward kinematics (numpy_world_transforms) and
# NumPy arithmetic; the NumPy reference of the first schema's objective
# (numpy_objective) is written separately, straight from the README.

def joint_motion(kind: str, qi, lib):
    """M_i(q_i): rotation about, or translation along, the local z axis."""
    if kind == "revolute":
        c, s = lib.cos(qi), lib.sin(qi)
        return [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    return [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, qi], [0, 0, 0, 1]]


def q_wall(x, lib=ca):
    """Q(x) = (0.5 sin(5x + 1.571) + 0.5)^100, the bound-proximity penalty."""
    return (0.5 * lib.sin(5 * x + 1.571) + 0.5) ** 100


class CasadiOps:
    """The operations the formulas need, on CasADi SX."""
    sin, cos, exp, sqrt, atan2 = ca.sin, ca.cos, ca.exp, ca.sqrt, ca.atan2
    fmin, fmax, fabs = ca.fmin, ca.fmax, ca.fabs

    @staticmethod
    def where(cond, a, b):
        return ca.if_else(cond, a, b)

    @staticmethod
    def vec(parts):
        return ca.vertcat(*parts)


class NumpyOps:
    """The same operations on floats (self-test reference)."""
    sin, cos, exp, sqrt = np.sin, np.cos, np.exp, np.sqrt
    atan2 = staticmethod(np.arctan2)
    fmin, fmax, fabs = np.minimum, np.maximum, np.abs

    @staticmethod
    def where(cond, a, b):
        return a if cond else b

    @staticmethod
    def vec(parts):
        return np.array([float(p) for p in parts])


def _to_sx(rows) -> ca.SX:
    """Convert a nested list of SX/float entries into an SX matrix."""
    return ca.vertcat(*[ca.horzcat(*row) for row in rows])


def needed_joints(prob: Problem) -> set[int]:
    """Joints whose world transform some term needs, with their ancestors."""
    seeds = [c["joint"] for c in prob.constraints]
    for r in prob.ineq_rows:
        if r["owner"] == "self_collision":
            seeds += [prob.spheres[s]["joint"] for s in r["spheres"]]
        elif r["owner"] == "obstacle":
            seeds.append(prob.spheres[r["sphere"]]["joint"])
    if prob.balance or prob.weights["potential_energy"] != 0:
        seeds += [i for i in range(prob.n) if prob.mass_kg[i] > 0]
    if prob.balance:
        seeds += [p["joint"] for p in prob.balance["hull"]]
        seeds += [p["joint"] for p in prob.balance["loads"]]
    if prob.look_at is not None and prob.gaze:
        seeds.append(prob.gaze["head_joint"])
    needed: set[int] = set()
    for j in seeds:
        while j >= 0 and j not in needed:
            needed.add(j)
            j = prob.parents[j]
    return needed


def world_transforms(prob: Problem, q):
    """world_from_joint (CasADi SX 4x4) of every joint some term needs."""
    world = {}
    for i in sorted(needed_joints(prob)):  # parents[i] < i, so parents come first
        local = ca.mtimes(ca.DM(prob.parent_from_joint_zero[i]),
                          _to_sx(joint_motion(prob.kinds[i], q[i], ca)))
        p = prob.parents[i]
        world[i] = local if p < 0 else ca.mtimes(world[p], local)
    return world


class Frames:
    """Points and directions of joint frames, over CasADi or NumPy transforms."""

    def __init__(self, world, lib):
        self.world, self.lib = world, lib

    def point(self, joint: int, p) -> list:
        w = self.world[joint]
        return [sum(w[r, c] * p[c] for c in range(3)) + w[r, 3] for r in range(3)]

    def direction(self, joint: int, v) -> list:
        w = self.world[joint]
        return [sum(w[r, c] * v[c] for c in range(3)) for r in range(3)]


def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _ease_beyond(x, lo: float, hi: float, e: float, lib):
    """The part of x beyond [-lo, hi], eased over e past either end (C2)."""
    def ease(t):
        s = t / e
        return lib.where(t >= e, t - 0.5 * e, e * (s ** 3 - 0.5 * s ** 4))
    return lib.where(x > hi, ease(x - hi), lib.where(x < -lo, -ease(-lo - x), 0 * x))


def objective_terms(prob: Problem, q, frames: Frames, lib) -> dict:
    """Each weighted part of the objective (weights applied), as in crates/optim."""
    span = prob.upper - prob.lower
    active = (prob.dof_weights > 0) & (span > 0)
    w = prob.weights
    displacement = 0
    discomfort = 0
    for i in np.flatnonzero(active):
        wi, r = prob.dof_weights[i], span[i]
        d = (q[i] - prob.neutral[i]) / r
        displacement += wi * d ** 2
        discomfort += (wi * d ** 2 / prob.discomfort_g
                       + q_wall((prob.upper[i] - q[i]) / r, lib)
                       + q_wall((q[i] - prob.lower[i]) / r, lib))
    terms = {"joint_displacement": w["joint_displacement"] * displacement,
             "discomfort": w["discomfort"] * discomfort}
    if w["potential_energy"] != 0:
        pe = prob.potential_energy
        total = float(prob.mass_kg.sum())
        com_z = sum(prob.mass_kg[i] * frames.point(i, prob.com_in_joint[i])[2]
                    for i in range(prob.n) if prob.mass_kg[i] > 0) / total
        v = total * prob.gravity * com_z
        terms["potential_energy"] = w["potential_energy"] * pe["scale"] * (v - pe["v_neutral_j"])
    if prob.look_at is not None and prob.gaze:
        terms["vision"] = w["vision"] * vision_objective(prob, frames, lib)
    return terms


def vision_objective(prob: Problem, frames: Frames, lib):
    """(1 - acuity) + fixation + head_tilt * tilt^2 of crates/optim/src/measures.rs."""
    g = prob.gaze
    j = g["head_joint"]
    eye = frames.point(j, g["eye_in_head"])
    s = frames.direction(j, g["sight_in_head"])
    lat = frames.direction(j, g["lateral_in_head"])
    up = _cross(s, lat)
    d = [prob.look_at[k] - eye[k] for k in range(3)]
    dist = lib.sqrt(_dot(d, d))
    u = [x / dist for x in d]
    f, l, v = _dot(u, s), _dot(u, lat), _dot(u, up)
    h = lib.sqrt(f * f + l * l)
    psi, phi = lib.atan2(l, f), lib.atan2(v, h)
    e = g["ease_rad"]
    psi_r = _ease_beyond(psi, g["eye_yaw_rad"], g["eye_yaw_rad"], e, lib)
    phi_r = _ease_beyond(phi, g["eye_down_rad"], g["eye_up_rad"], e, lib)
    one_minus = 1 - lib.cos(psi_r) * lib.cos(phi_r)
    acuity = lib.exp(-7 * one_minus ** 2)
    tilt = lat[2]
    return ((1 - acuity) + 2 * g["fixation_weight"] * one_minus
            + prob.weights["head_tilt"] * tilt ** 2)


def centre_of_pressure(prob: Problem, frames: Frames):
    """(x, y) of the centre of pressure of the body weight and the loads."""
    b = prob.balance
    total = float(prob.mass_kg.sum())
    wb = total * prob.gravity
    com = [0, 0]
    for i in range(prob.n):
        if prob.mass_kg[i] > 0:
            x = frames.point(i, prob.com_in_joint[i])
            com = [com[0] + prob.mass_kg[i] * x[0], com[1] + prob.mass_kg[i] * x[1]]
    num = [wb * com[0] / total, wb * com[1] / total]
    w = wb
    for load in b["loads"]:
        x = frames.point(load["joint"], load["point_in_joint"])
        f = load["force"]
        wk = -f[2]
        w += wk
        num = [num[k] + x[k] * wk + f[k] * (x[2] - b["floor_z"]) for k in range(2)]
    return [num[0] / w, num[1] / w]


def obstacle_distance(o: dict, x, lib):
    """Signed distance of x from a sphere or box obstacle (negative inside)."""
    c = o["center"]
    d = [x[k] - c[k] for k in range(3)]
    if o["shape"] == "sphere":
        return lib.sqrt(_dot(d, d)) - o["radius"]
    if o["shape"] != "box":
        raise ValueError(f"obstacle shape {o['shape']!r} is not modelled")
    rot = o["rotation"]                        # row-major, columns the box axes
    local = [sum(rot[r][k] * d[r] for r in range(3)) for k in range(3)]
    h = o["half_extents"]
    out = [local[k] - lib.fmin(lib.fmax(local[k], -h[k]), h[k]) for k in range(3)]
    outside = lib.sqrt(_dot(out, out))
    gaps = [h[k] - lib.fabs(local[k]) for k in range(3)]
    inside = -lib.fmin(gaps[0], lib.fmin(gaps[1], gaps[2]))
    return lib.where(outside > 0, outside, inside)


def constraint_rows(prob: Problem, q, frames: Frames, lib) -> tuple[list, list, list[int]]:
    """(equality rows, modelled inequality rows, index of each in our inequality rows).

    Rows follow the file's eq_rows / ineq_rows; an unused slot (always 1 in
    ours) is left out of the NLP.
    """
    per_eq: dict[int, list] = {}
    per_in: dict[int, list] = {}
    for k, c in enumerate(prob.constraints):
        if c["kind"] == "target":
            x = frames.point(c["joint"], c["point_in_joint"])
            per_eq[k] = [x[r] - c["target"][r] for r in range(3)]
        elif c["kind"] == "plane":
            x = frames.point(c["joint"], c["point_in_joint"])
            v = _dot(c["normal"], x) - c["offset"]
            (per_eq if c["side"] == "on" else per_in)[k] = [v]
        else:
            a = frames.direction(c["joint"], c["axis_in_joint"])
            u1, u2 = c["perpendicular"]
            # The Gibbs vector of the rotation from a to the direction, in the
            # perpendicular plane: 2 (a . u_k) / (1 + a . d), as ours (`optim::posture`,
            # `AxisRows`).
            cd = _dot(a, c["direction"])
            e = 2 / lib.fmax(1 + cd, 1e-3)
            per_eq[k] = [e * _dot(a, u1), e * _dot(a, u2)]
            per_in[k] = [cd]
    eq, used = [], {k: 0 for k in per_eq}
    for r in prob.eq_rows:
        if r["owner"] != "constraint":
            raise ValueError(f"equality row owned by {r['owner']!r}")
        k = r["index"]
        eq.append(per_eq[k][used[k]])
        used[k] += 1
    ineq, index = [], []
    used = {k: 0 for k in per_in}
    cop = None
    for row, r in enumerate(prob.ineq_rows):
        owner = r["owner"]
        if owner == "constraint":
            k = r["index"]
            ineq.append(per_in[k][used[k]])
            used[k] += 1
        elif owner == "balance":
            if cop is None:
                cop = centre_of_pressure(prob, frames)
            hull = prob.balance["hull"]
            k = r["edge"]
            pa, pb = hull[k], hull[(k + 1) % len(hull)]
            xa = frames.point(pa["joint"], pa["point_in_joint"])
            xb = frames.point(pb["joint"], pb["point_in_joint"])
            e = [xb[0] - xa[0], xb[1] - xa[1]]
            length = lib.sqrt(e[0] ** 2 + e[1] ** 2)
            nrm = [-e[1] / length, e[0] / length]   # the inward normal (perp of e)
            ineq.append(nrm[0] * (cop[0] - xa[0]) + nrm[1] * (cop[1] - xa[1])
                        - prob.balance["margin_m"])
        elif owner == "self_collision":
            sa, sb = (prob.spheres[s] for s in r["spheres"])
            xa = frames.point(sa["joint"], sa["center_in_joint"])
            xb = frames.point(sb["joint"], sb["center_in_joint"])
            d = [xa[k] - xb[k] for k in range(3)]
            ineq.append(_dot(d, d) - (sa["radius"] + sb["radius"]) ** 2)
        elif owner == "obstacle":
            sp = prob.spheres[r["sphere"]]
            x = frames.point(sp["joint"], sp["center_in_joint"])
            ineq.append(obstacle_distance(prob.obstacles[r["obstacle"]], x, lib) - sp["radius"])
        elif owner == "unused":
            continue
        else:
            raise ValueError(f"inequality row owned by {owner!r} is not modelled")
        index.append(row)
    return eq, ineq, index


@dataclass
class Model:
    """The symbolic NLP plus compiled evaluation functions (all over full q)."""
    q: ca.SX
    f: ca.SX
    g_eq: ca.SX
    g_in: ca.SX
    ineq_index: list[int]
    f_fun: ca.Function
    terms_fun: ca.Function
    eq_fun: ca.Function
    in_fun: ca.Function

    @property
    def g(self) -> ca.SX:
        return ca.vertcat(self.g_eq, self.g_in)

    @property
    def lbg(self) -> np.ndarray:
        return np.zeros(self.g_eq.shape[0] + self.g_in.shape[0])

    @property
    def ubg(self) -> np.ndarray:
        return np.concatenate([np.zeros(self.g_eq.shape[0]), np.full(self.g_in.shape[0], np.inf)])


def build_model(prob: Problem) -> Model:
    q = ca.SX.sym("q", prob.n)
    frames = Frames(world_transforms(prob, q), CasadiOps)
    terms = objective_terms(prob, q, frames, CasadiOps)
    f = sum(terms.values())
    eq, ineq, index = constraint_rows(prob, q, frames, CasadiOps)
    g_eq = ca.vertcat(*eq) if eq else ca.SX(0, 1)
    g_in = ca.vertcat(*ineq) if ineq else ca.SX(0, 1)
    names = list(terms)
    return Model(q, f, g_eq, g_in, index,
                 ca.Function("f", [q], [f]),
                 ca.Function("terms", [q], [ca.vertcat(*[terms[k] for k in names])]),
                 ca.Function("ceq", [q], [g_eq]), ca.Function("cin", [q], [g_in]))


def numpy_evaluate(prob: Problem, q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Objective, equality rows and modelled inequality rows with NumPy alone."""
    data = {"parents": prob.parents, "kinds": prob.kinds,
            "parent_from_joint_zero": prob.parent_from_joint_zero.reshape(prob.n, 16)}
    world = dict(enumerate(numpy_world_transforms(data, q)))
    frames = Frames(world, NumpyOps)
    terms = objective_terms(prob, q, frames, NumpyOps)
    eq, ineq, _ = constraint_rows(prob, q, frames, NumpyOps)
    return float(sum(terms.values())), np.array(eq, float), np.array(ineq, float)


def max_violation(prob: Problem, model: Model, q: np.ndarray) -> float:
    """Largest violation of a modelled equality, inequality or variable bound at q."""
    ce = np.asarray(model.eq_fun(q)).ravel()
    ci = np.asarray(model.in_fun(q)).ravel()
    worst = max(float(np.max(np.abs(ce))) if ce.size else 0.0,
                float(np.max(-ci)) if ci.size else 0.0, 0.0)
    free = prob.variable
    worst_b = float(max(np.max((prob.bound_lower - q)[free], initial=0.0),
                        np.max((q - prob.bound_upper)[free], initial=0.0), 0.0))
    return max(worst, worst_b)


# Our exported values at our q must be reproduced to this (relative, with a
# floor of 1 on the magnitude) before a scene is compared.
MODEL_CHECK_RTOL = 1e-9


def model_check(prob: Problem, model: Model) -> tuple[bool, str]:
    """Does this model give our exported objective and rows at our q?"""
    if prob.unsupported:
        return False, "not modelled: " + ", ".join(prob.unsupported)
    ours = prob.ours or {}
    ev = ours.get("evaluated")
    if ev is None:
        return True, "no exported values to check"
    q = np.asarray(ours["q"], float)
    f = float(model.f_fun(q))
    df = abs(f - ev["objective"]) / max(1.0, abs(ev["objective"]))
    ce = np.asarray(model.eq_fun(q)).ravel()
    ci = np.asarray(model.in_fun(q)).ravel()
    ref_eq = np.asarray(ev["c_eq"], float)
    ref_in = np.asarray(ev["c_ineq"], float)
    if ref_eq.shape != ce.shape or len(ref_in) != len(prob.ineq_rows):
        return False, "row counts differ from the file's"
    d_eq = float(np.max(np.abs(ce - ref_eq) / np.maximum(1, np.abs(ref_eq)), initial=0.0))
    mod = ref_in[model.ineq_index]
    d_in = float(np.max(np.abs(ci - mod) / np.maximum(1, np.abs(mod)), initial=0.0))
    unused = [k for k, r in enumerate(prob.ineq_rows) if r["owner"] == "unused"]
    d_unused = float(np.max(np.abs(ref_in[unused] - 1.0), initial=0.0))
    ok = max(df, d_eq, d_in, d_unused) <= MODEL_CHECK_RTOL
    return ok, (f"objective rel. diff. {df:.1e}, equality rows {d_eq:.1e}, "
                f"inequality rows {d_in:.1e}")


def model_rows(prob: Problem) -> list[dict]:
    """The inequality rows the NLP has (our unused slots left out)."""
    return [r for r in prob.ineq_rows if r["owner"] != "unused"]


# --------------------------------------------------------------------------
# Solvers
# --------------------------------------------------------------------------

@dataclass
class Result:
    solver: str
    status: str
    success: bool
    times: list[float]              # wall seconds of each timed solve call
    iterations: int
    objective: float
    max_violation: float
    q: np.ndarray

    @property
    def median_secs(self) -> float:
        return statistics.median(self.times)


IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "print_time": False,
    "ipopt.tol": 1e-8,
    "ipopt.sb": "yes",                        # no banner
    "ipopt.hessian_approximation": "exact",   # the default, stated explicitly
}


def solve_ipopt(prob: Problem, model: Model, runs: int, warm_up: bool = True) -> Result:
    """IPOPT through casadi.nlpsol; only the solver call is timed."""
    solver = ca.nlpsol("s", "ipopt", {"x": model.q, "f": model.f, "g": model.g},
                       IPOPT_OPTIONS)
    args = dict(x0=prob.q0, lbx=prob.lbx, ubx=prob.ubx, lbg=model.lbg, ubg=model.ubg)
    if warm_up:
        solver(**args)  # untimed warm-up (first-call allocations)
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        sol = solver(**args)
        times.append(time.perf_counter() - start)
    stats = solver.stats()
    q = np.asarray(sol["x"]).ravel()
    return Result(
        solver="IPOPT", status=str(stats["return_status"]),
        success=bool(stats["success"]), times=times,
        iterations=int(stats["iter_count"]), objective=float(sol["f"]),
        max_violation=max_violation(prob, model, q), q=q,
    )


def solve_slsqp(prob: Problem, model: Model, runs: int) -> Result:
    """SciPy SLSQP with exact first derivatives from CasADi.

    Fixed DOF (lower == upper) are substituted out so that SLSQP works on
    the free DOF only (IPOPT does the same by default).  The CasADi
    functions are built before timing; each timed run includes SciPy's own
    overhead and the Python callbacks, as a user of SLSQP would see it.
    """
    free = ~prob.fixed
    x = ca.SX.sym("x", int(free.sum()))
    # Full q as an expression of the free DOF: fixed entries are constants.
    q_full = []
    k = 0
    for i in range(prob.n):
        if free[i]:
            q_full.append(x[k])
            k += 1
        else:
            q_full.append(prob.lbx[i])
    q_full = ca.vertcat(*q_full)
    f = model.f_fun(q_full)
    fg = ca.Function("fg", [x], [f, ca.gradient(f, x)])

    def fun(v):
        fv, gv = fg(v)
        return float(fv), np.asarray(gv).ravel()

    constraints = []
    for kind, fun_g in (("eq", model.eq_fun), ("ineq", model.in_fun)):
        g = fun_g(q_full)
        if g.shape[0] == 0:
            continue
        gj = ca.Function("gj", [x], [g, ca.jacobian(g, x)])
        constraints.append({
            "type": kind,
            "fun": lambda v, gj=gj: np.asarray(gj(v)[0]).ravel(),
            "jac": lambda v, gj=gj: np.asarray(ca.densify(gj(v)[1])),
        })
    lo, hi = prob.lbx[free], prob.ubx[free]
    bounds = list(zip(lo, hi))
    # SLSQP expects a start inside the bounds; IPOPT pushes q0 inside itself.
    x0 = np.clip(prob.q0[free], lo, hi)

    def solve():
        return scipy.optimize.minimize(fun, x0, jac=True, method="SLSQP",
                                       bounds=bounds, constraints=constraints,
                                       options={"ftol": 1e-10, "maxiter": 500})

    solve()  # untimed warm-up, as for IPOPT
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        res = solve()
        times.append(time.perf_counter() - start)
    q = prob.lbx.copy()
    q[free] = res.x
    return Result(
        solver="SLSQP", status=str(res.message), success=bool(res.success),
        times=times, iterations=int(res.nit), objective=float(res.fun),
        max_violation=max_violation(prob, model, q), q=q,
    )


# --------------------------------------------------------------------------
# Comparison and reporting
# --------------------------------------------------------------------------

def relative_difference(a: float, b: float) -> float:
    """|a - b| relative to the larger magnitude (absolute floor 1e-12)."""
    return abs(a - b) / max(abs(a), abs(b), 1e-12)


def posture_difference(prob: Problem, qa: np.ndarray, qb: np.ndarray) -> tuple[float, float]:
    """(max |dq| over revolute DOF in degrees, over prismatic DOF in metres)."""
    dq = np.abs(qa - qb)
    rev = prob.revolute
    deg = float(np.degrees(dq[rev]).max()) if rev.any() else 0.0
    metres = float(dq[~rev].max()) if (~rev).any() else 0.0
    return deg, metres


def compare(prob: Problem, model: Model, results: list[Result]) -> list[dict]:
    """One row per solver (ours first, if the file has it), as plain data."""
    rows = []
    ours = prob.ours
    ours_q = np.asarray(ours["q"], float) if ours else None
    if ours:
        rows.append({
            "solver": "mannequin (ours)",
            "status": str(ours.get("status", "?")),
            "median_ms": 1e3 * float(ours["solve_secs_median"]),
            "iterations": ours.get("iterations"),
            "objective": float(ours["objective"]),
            "max_violation": ours.get("max_violation"),
            # Recomputed here, so a model mismatch between the exporter and
            # this script shows up as a disagreement with the file's numbers.
            "objective_recomputed": float(model.f_fun(ours_q)),
            "max_violation_recomputed": max_violation(prob, model, ours_q),
        })
    for r in results:
        row = {
            "solver": r.solver, "status": r.status, "success": r.success,
            "median_ms": 1e3 * r.median_secs,
            "times_ms": [1e3 * t for t in r.times],
            "iterations": r.iterations, "objective": r.objective,
            "max_violation": r.max_violation, "q": r.q.tolist(),
        }
        if ours:
            deg, metres = posture_difference(prob, r.q, ours_q)
            rel = relative_difference(r.objective, float(ours["objective"]))
            row.update({
                "time_ratio_to_ours": r.median_secs / float(ours["solve_secs_median"]),
                "objective_rel_diff": rel,
                "objective_agrees": rel <= OBJECTIVE_RTOL,
                "max_dq_deg": deg, "max_dq_m": metres,
                "same_optimum": deg <= SAME_POSTURE_DEG and metres <= SAME_POSTURE_M,
            })
        rows.append(row)
    return rows


def _clip(text: str, width: int) -> str:
    return text if len(text) <= width else text[:width - 3] + "..."


def _fmt(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def print_table(prob: Problem, rows: list[dict]) -> None:
    n_free = int((~prob.fixed).sum())
    print(f"problem: n = {prob.n} ({n_free} free), {prob.describe()}; "
          f"{len(prob.eq_rows)} equalities, {len(model_rows(prob))} inequalities")
    header = (f"{'solver':<18} {'status':<28} {'median ms':>10} {'iters':>6} "
              f"{'objective':>16} {'max viol':>9} {'t/ours':>7} "
              f"{'f agrees':>8} {'max dq deg':>10} {'max dq m':>9} {'same opt':>8}")
    print(header)
    print("-" * len(header))
    for row in rows:
        def yes_no(key):
            value = row.get(key)
            return "-" if value is None else ("yes" if value else "NO")

        print(f"{row['solver']:<18} {_clip(row['status'], 28):<28} "
              f"{row['median_ms']:>10.2f} {_fmt(row.get('iterations'), 'd'):>6} "
              f"{row['objective']:>16.10g} {_fmt(row.get('max_violation'), '.1e'):>9} "
              f"{_fmt(row.get('time_ratio_to_ours'), '.2f'):>7} "
              f"{yes_no('objective_agrees'):>8} "
              f"{_fmt(row.get('max_dq_deg'), '.3g'):>10} "
              f"{_fmt(row.get('max_dq_m'), '.2g'):>9} {yes_no('same_optimum'):>8}")
    ours = next((r for r in rows if r["solver"].startswith("mannequin")), None)
    if ours:
        rel = relative_difference(ours["objective"], ours["objective_recomputed"])
        print(f"ours recomputed here: objective {ours['objective_recomputed']:.10g} "
              f"(rel. diff. {rel:.1e} to the file), max violation "
              f"{ours['max_violation_recomputed']:.1e}")
    print(f"t/ours = peer median time / ours; f agrees: rel. diff. <= {OBJECTIVE_RTOL:g}; "
          f"same optimum when max dq <= {SAME_POSTURE_DEG:g} deg and {SAME_POSTURE_M:g} m")


def run_comparison(prob: Problem, runs: int) -> list[dict]:
    model = build_model(prob)
    results = [solve_ipopt(prob, model, runs), solve_slsqp(prob, model, runs)]
    return compare(prob, model, results)


def write_json(path: Path, prob: Problem, rows: list[dict], extra: dict | None = None) -> None:
    report = {
        "versions": {"casadi": ca.__version__, "scipy": scipy.__version__,
                     "numpy": np.__version__, "python": sys.version.split()[0]},
        "problem": {"n": prob.n, "n_free": int((~prob.fixed).sum()),
                    "n_targets": len(prob.targets), "content": prob.describe()},
        "objective_rtol": OBJECTIVE_RTOL,
        "rows": rows,
    }
    if extra:
        report.update(extra)
    with open(path, "w") as fh:
        json.dump(report, fh, indent=2)


# --------------------------------------------------------------------------
# Many problems: one row per scene and a summary
# --------------------------------------------------------------------------

# Ours counts as worse than IPOPT when f_ours > f_ipopt + WORSE_TOL (1 + |f_ipopt|).
WORSE_TOL = 1e-5


def compare_one(path: Path, runs: int) -> dict:
    """Check the model against our exported values, then solve with IPOPT."""
    prob = load_problem(path)
    row = {"file": str(path), "name": path.stem, "content": prob.describe()}
    if prob.source and prob.source.get("kind") == "scene":
        row["name"] = Path(prob.source["path"]).stem
    ours = prob.ours
    if ours is None:
        raise ValueError(f"{path}: no 'ours' block to compare")
    row.update({
        "ours_status": str(ours.get("status", "?")),
        "ours_objective": float(ours["objective"]),
        "ours_iterations": ours.get("iterations"),
        "ours_ms": 1e3 * float(ours["solve_secs_median"]),
    })
    if prob.unsupported:
        row.update({"model_ok": False, "model_check": "not modelled: " + ", ".join(prob.unsupported)})
        return row
    model = build_model(prob)
    ok, detail = model_check(prob, model)
    row.update({"model_ok": ok, "model_check": detail})
    if not ok:
        return row
    q_ours = np.asarray(ours["q"], float)
    row["ours_max_violation"] = max_violation(prob, model, q_ours)
    r = solve_ipopt(prob, model, runs, warm_up=False)
    f_i = r.objective
    gap = (row["ours_objective"] - f_i) / (1 + abs(f_i))
    deg, metres = posture_difference(prob, r.q, q_ours)
    row.update({
        "ipopt_status": r.status, "ipopt_success": r.success,
        "ipopt_objective": f_i, "ipopt_iterations": r.iterations,
        "ipopt_ms": 1e3 * r.median_secs, "ipopt_max_violation": r.max_violation,
        "gap": gap, "ours_worse": gap > WORSE_TOL,
        "ours_more_iterations": (ours.get("iterations") or 0) > r.iterations,
        "max_dq_deg": deg, "ipopt_q": r.q.tolist(),
    })
    return row


def print_batch(rows: list[dict]) -> dict:
    header = (f"{'scene':<22} {'ours status':<12} {'f ours':>12} {'f IPOPT':>12} "
              f"{'gap':>9} {'it ours':>7} {'it IP':>6} {'ms ours':>8} {'ms IP':>8} "
              f"{'viol ours':>9} {'viol IP':>9} {'IPOPT status':<22}")
    print(header)
    print("-" * len(header))
    for r in rows:
        if not r.get("model_ok"):
            print(f"{r['name']:<22} {r['ours_status'][:12]:<12} {r['ours_objective']:>12.6g} "
                  f"MODEL MISMATCH: {r['model_check']}")
            continue
        print(f"{r['name']:<22} {r['ours_status'][:12]:<12} {r['ours_objective']:>12.6g} "
              f"{r['ipopt_objective']:>12.6g} {r['gap']:>9.1e} "
              f"{_fmt(r['ours_iterations'], 'd'):>7} {r['ipopt_iterations']:>6d} "
              f"{r['ours_ms']:>8.2f} {r['ipopt_ms']:>8.2f} "
              f"{r['ours_max_violation']:>9.1e} {r['ipopt_max_violation']:>9.1e} "
              f"{_clip(r['ipopt_status'], 22):<22}")
    compared = [r for r in rows if r.get("model_ok")]
    feasible = lambda v: v <= FEASIBILITY_TOL  # noqa: E731
    summary = {
        "scenes": len(rows),
        "model_mismatch": len(rows) - len(compared),
        "compared": len(compared),
        "ours_worse": sum(r["ours_worse"] for r in compared),
        "ours_worse_ipopt_feasible": sum(r["ours_worse"] and feasible(r["ipopt_max_violation"])
                                         for r in compared),
        "ours_more_iterations": sum(r["ours_more_iterations"] for r in compared),
        "ours_infeasible": sum(not feasible(r["ours_max_violation"]) for r in compared),
        "ipopt_infeasible": sum(not feasible(r["ipopt_max_violation"]) for r in compared),
        "ipopt_not_converged": sum(not r["ipopt_success"] for r in compared),
        "ours_better": sum(r["gap"] < -WORSE_TOL for r in compared),
    }
    if compared:
        # Only with scenes compared: the JSON never carries null for a number.
        ours_ms = [r["ours_ms"] for r in compared]
        ipopt_ms = [r["ipopt_ms"] for r in compared]
        summary.update({
            "max_gap": max(r["gap"] for r in compared),
            "median_ms_ours": statistics.median(ours_ms),
            "median_ms_ipopt": statistics.median(ipopt_ms),
            "p99_ms_ours": percentile(ours_ms, 99),
            "p99_ms_ipopt": percentile(ipopt_ms, 99),
            "median_iterations_ours": statistics.median([r["ours_iterations"] or 0 for r in compared]),
            "median_iterations_ipopt": statistics.median([r["ipopt_iterations"] for r in compared]),
        })
    print()
    print(f"gap = (f_ours - f_IPOPT) / (1 + |f_IPOPT|); worse: gap > {WORSE_TOL:g}; "
          f"feasible: max violation <= {FEASIBILITY_TOL:g}")
    print(f"scenes {summary['scenes']}: compared {summary['compared']}, "
          f"model mismatch {summary['model_mismatch']}")
    if compared:
        print(f"ours worse than IPOPT's optimum: {summary['ours_worse']} "
              f"({summary['ours_worse_ipopt_feasible']} of them with IPOPT feasible); "
              f"ours better: {summary['ours_better']}; largest gap {summary['max_gap']:.2e}")
        print(f"ours needs more iterations: {summary['ours_more_iterations']}; "
              f"median iterations ours {summary['median_iterations_ours']}, "
              f"IPOPT {summary['median_iterations_ipopt']}")
        print(f"infeasible: ours {summary['ours_infeasible']}, IPOPT {summary['ipopt_infeasible']}; "
              f"IPOPT not converged {summary['ipopt_not_converged']}")
        print(f"median ms: ours {summary['median_ms_ours']:.2f}, IPOPT {summary['median_ms_ipopt']:.2f}; "
              f"p99 ms: ours {summary['p99_ms_ours']:.2f}, IPOPT {summary['p99_ms_ipopt']:.2f}")
    return summary


def percentile(values: list[float], p: float) -> float:
    """The p-th percentile by the nearest-rank method: the smallest value with at least p %
    of the values at or below it."""
    v = sorted(values)
    k = max(1, -(-len(v) * p // 100))        # ceil(n p / 100), at least 1
    return v[int(k) - 1]


def run_batch(paths: list[Path], runs: int, json_out: Path | None) -> int:
    rows = []
    for k, path in enumerate(paths, 1):
        try:
            rows.append(compare_one(path, runs))
        except ValueError as err:
            print(f"{path}: {err}", file=sys.stderr)
            return 2
        r = rows[-1]
        gap = f"gap {r['gap']:.1e}" if "gap" in r else "model mismatch"
        print(f"[{k}/{len(paths)}] {r['name']}: {gap}", file=sys.stderr, flush=True)
    summary = print_batch(rows)
    if json_out:
        report = {"versions": {"casadi": ca.__version__, "scipy": scipy.__version__,
                               "numpy": np.__version__, "python": sys.version.split()[0]},
                  "worse_tol": WORSE_TOL, "runs": runs, "summary": summary, "rows": rows}
        with open(json_out, "w") as fh:
            json.dump(report, fh, indent=1)
    return 0


# --------------------------------------------------------------------------
# Synthetic problem and self-test
# --------------------------------------------------------------------------

def _frame_z_along(axis, origin) -> np.ndarray:
    """A world frame at `origin` whose z axis points along `axis`."""
    z = np.asarray(axis, float) / np.linalg.norm(axis)
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    frame = np.eye(4)
    frame[:3, 0], frame[:3, 1], frame[:3, 2], frame[:3, 3] = x, y, z, origin
    return frame


def numpy_world_transforms(data: dict, q: np.ndarray) -> list[np.ndarray]:
    """Plain NumPy forward kinematics of every joint (self-test reference)."""
    world = []
    for i, p in enumerate(data["parents"]):
        motion = np.array(joint_motion(data["kinds"][i], q[i], np), dtype=float)
        local = np.asarray(data["parent_from_joint_zero"][i]).reshape(4, 4) @ motion
        world.append(local if p < 0 else world[p] @ local)
    return world


def synthetic_problem(seed: int = 1, chain: int = 7, step: float = 0.25,
                      yaw: float = 1.0, with_posture: bool = False):
    """A small spatial chain in the export schema, with reachable targets.

    Six root DOF as in the mannequin (translations x, y, z then rotations
    z, y, x), weight 0: the translations and two rotations are fixed by
    their bounds, the yaw is free within +-yaw.  Then `chain` revolute
    joints with axes cycling y, x, z and 0.25 m links straight up.  Two
    targets (the ends of a middle link and of the last link) are placed
    where a posture `step` radians (at most, per joint) from the start puts
    them, so the constraints are consistent; with 7 joints the chain keeps
    two redundant DOF for the objective to work on.  With `with_posture`
    it returns the target posture too: `(data, q_true)`.

    The problem is nonconvex (the bound walls Q, the kinematics), so two
    solvers can legitimately end in different local optima; seed 1 with
    the defaults is one where IPOPT and SLSQP find the same one.
    """
    rng = np.random.default_rng(seed)
    kinds, axes, origins = [], [], []
    for axis in np.eye(3):                 # root translations
        kinds.append("prismatic"); axes.append(axis); origins.append(np.zeros(3))
    for axis in np.eye(3)[::-1]:           # root rotations z, y, x
        kinds.append("revolute"); axes.append(axis); origins.append(np.zeros(3))
    link = 0.25
    chain_axes = [np.array(a, float) for a in ([0, 1, 0], [1, 0, 0], [0, 0, 1])]
    for k in range(chain):
        kinds.append("revolute")
        axes.append(chain_axes[k % 3])
        origins.append(np.array([0.0, 0.0, 1.0 + link * k]))
    n = len(kinds)
    parents = list(range(-1, n - 1))

    # parent_from_joint_zero = inv(world_zero[parent]) @ world_zero[i]
    world_zero = [_frame_z_along(a, o) for a, o in zip(axes, origins)]
    t0 = [world_zero[0]] + [np.linalg.inv(world_zero[i - 1]) @ world_zero[i]
                            for i in range(1, n)]

    lower = np.empty(n); upper = np.empty(n)
    root_fixed = np.array([0.1, -0.2, 0.0, 0.0, 0.05, -0.05])  # x y z, rz ry rx
    lower[:6] = upper[:6] = root_fixed
    lower[3], upper[3] = -yaw, yaw                               # free yaw
    lower[6:] = -rng.uniform(1.2, 2.4, chain)
    upper[6:] = rng.uniform(1.2, 2.4, chain)
    neutral = np.clip(np.zeros(n), lower, upper)
    neutral[:6] = root_fixed
    neutral[3] = 0.0
    weights = np.zeros(n)
    weights[6:] = rng.uniform(0.5, 2.0, chain)

    # Start away from neutral: at neutral the chain is straight, a
    # kinematic singularity where the linearised targets are inconsistent
    # and SLSQP's first QP step fails.  The targets come from a second
    # posture a moderate step from the start: from far-off starts (a metre
    # of violation) SLSQP's merit line search tends to stall, which would
    # test SLSQP's globalisation rather than this script.
    q0 = np.clip(neutral + np.where(weights > 0, rng.uniform(-0.4, 0.4, n), 0.0),
                 lower, upper)
    q_true = np.clip(q0 + np.where(weights > 0, rng.uniform(-step, step, n), 0.0),
                     lower + 0.2 * (upper - lower), upper - 0.2 * (upper - lower))
    q_true[:6] = root_fixed
    q_true[3] = 0.3 * yaw
    data = {
        "n": n, "parents": parents, "kinds": kinds,
        "parent_from_joint_zero": [m.reshape(16).tolist() for m in t0],
        "lower": lower.tolist(), "upper": upper.tolist(),
        "neutral": neutral.tolist(), "dof_weights": weights.tolist(),
        "weights": {"joint_displacement": 1.0, "discomfort": 0.5},
        "discomfort_g": 1e6,
        "targets": [],
        "q0": q0.tolist(),
    }
    world = numpy_world_transforms(data, q_true)
    for joint in (6 + chain // 2, n - 1):
        # The link's far end, link metres up from the joint in the zero
        # pose, in joint coordinates (the joint's z is its axis, so a point
        # on local z would not move with the joint).
        end = np.append(origins[joint] + [0.0, 0.0, link], 1.0)
        point = (np.linalg.inv(world_zero[joint]) @ end)[:3]
        data["targets"].append({"joint": joint, "point_in_joint": point.tolist(),
                                "target": (world[joint] @ np.append(point, 1.0))[:3].tolist()})
    return (data, q_true) if with_posture else data


def numpy_objective(data: dict, q: np.ndarray) -> float:
    """The objective written directly from the schema (self-test reference)."""
    lo, hi = np.asarray(data["lower"]), np.asarray(data["upper"])
    w, qn = np.asarray(data["dof_weights"]), np.asarray(data["neutral"])
    span = hi - lo
    m = (w > 0) & (span > 0)
    d = (q[m] - qn[m]) / span[m]

    def wall(x):
        return (0.5 * np.sin(5 * x + 1.571) + 0.5) ** 100

    wd = data["weights"]["joint_displacement"]
    wc = data["weights"]["discomfort"]
    return float(wd * np.sum(w[m] * d ** 2)
                 + wc * np.sum(w[m] * d ** 2 / data["discomfort_g"]
                               + wall((hi[m] - q[m]) / span[m])
                               + wall((q[m] - lo[m]) / span[m])))


def rich_synthetic_problem() -> tuple[dict, np.ndarray]:
    """The synthetic chain with every kind the exporter writes, and a posture meeting it.

    To the two targets it adds an elbow-like plane (on) and a plane above, an
    axis of the last link, a self-collision pair, masses with potential
    energy, a balance polygon on three points of the root with a load, and a
    look-at point with vision.  The planes and the axis are placed where the
    target posture q_true puts them, so q_true is feasible.
    """
    data, q_true = synthetic_problem(chain=10, with_posture=True)
    n = data["n"]
    rng = np.random.default_rng(3)
    world = numpy_world_transforms(data, q_true)
    mid, last = data["targets"][0]["joint"], data["targets"][1]["joint"]
    p_mid = np.asarray(data["targets"][0]["point_in_joint"])
    constraints = [{"kind": "target", **t, "priority": "soft"} for t in data.pop("targets")]
    x_mid = (world[mid - 1] @ np.append(p_mid, 1))[:3]
    constraints.append({"kind": "plane", "joint": mid - 1, "point_in_joint": p_mid.tolist(),
                        "normal": [0.0, 0.0, 1.0], "offset": float(x_mid[2]), "side": "on"})
    constraints.append({"kind": "plane", "joint": last, "point_in_joint": [0.0, 0.0, 0.0],
                        "normal": [1.0, 0.0, 0.0],
                        "offset": float(world[last][0, 3] - 0.2), "side": "above"})
    axis_in_joint = np.array([0.0, 0.0, 1.0])
    direction = world[last][:3, :3] @ axis_in_joint
    helper = np.array([1.0, 0, 0]) if abs(direction[0]) < 0.9 else np.array([0, 1.0, 0])
    u1 = np.cross(direction, helper)
    u1 /= np.linalg.norm(u1)
    u2 = np.cross(direction, u1)
    constraints.append({"kind": "axis", "joint": last, "axis_in_joint": axis_in_joint.tolist(),
                        "direction": direction.tolist(),
                        "perpendicular": [u1.tolist(), u2.tolist()]})
    data["constraints"] = constraints
    data["mass_kg"] = [0.0] * 6 + rng.uniform(1.0, 4.0, n - 6).tolist()
    data["mass_kg"][5] = 30.0   # a heavy root segment carries the centre of mass
    data["com_in_joint"] = rng.uniform(-0.05, 0.05, (n, 3)).tolist()
    data["gravity_mps2"] = 9.81
    data["stature_m"] = 1.75
    data["spheres"] = [{"joint": 7, "center_in_joint": [0.0, 0.0, 0.0], "radius": 0.05},
                       {"joint": n - 1, "center_in_joint": [0.0, 0.0, 0.1], "radius": 0.05}]
    data["balance"] = {
        # Counter-clockwise on the floor, given in the world and carried by the root.
        "hull": [{"joint": 0, "point_in_joint": (np.linalg.inv(world[0]) @ p)[:3].tolist()}
                 for p in ([1.0, -1.0, 0.0, 1.0], [1.0, 1.0, 0.0, 1.0], [-1.0, 0.0, 0.0, 1.0])],
        "margin_m": 0.01, "floor_z": 0.0,
        "loads": [{"joint": last, "point_in_joint": [0.0, 0.0, 0.0], "force": [5.0, 0.0, -40.0]}],
    }
    eye_in_head = np.array([0.05, 0.0, 0.0])
    data["gaze"] = {"head_joint": mid, "eye_in_head": eye_in_head.tolist(),
                    "sight_in_head": [1.0, 0.0, 0.0], "lateral_in_head": [0.0, 1.0, 0.0],
                    "eye_yaw_rad": np.radians(35.0), "eye_down_rad": np.radians(40.6),
                    "eye_up_rad": np.radians(15.0), "fixation_weight": 2.0,
                    "ease_rad": np.radians(3.0)}
    data["look_at"] = [1.5, 0.8, 1.4]
    data["weights"].update({"potential_energy": 0.5, "vision": 1.0, "head_tilt": 1.0})
    data["potential_energy"] = {"v_neutral_j": 300.0, "scale": 1.0 / (50.0 * 9.81 * 1.75)}
    eq, ineq = _default_rows(constraints)
    data["eq_rows"] = eq
    # A box turned 30 degrees about z and a ball, both away from the chain.
    c, s_ = np.cos(np.radians(30)), np.sin(np.radians(30))
    data["obstacles"] = [
        {"shape": "box", "center": [0.8, 0.5, 1.2], "half_extents": [0.1, 0.2, 0.3],
         "rotation": [[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]},
        {"shape": "sphere", "center": [-0.6, 0.4, 1.5], "radius": 0.1}]
    data["ineq_rows"] = ineq + [{"owner": "balance", "edge": k} for k in range(3)] + [
        {"owner": "self_collision", "spheres": [0, 1]}, {"owner": "unused"},
        {"owner": "obstacle", "sphere": 1, "obstacle": 0},
        {"owner": "obstacle", "sphere": 0, "obstacle": 1}]
    return data, q_true


def _with_unused(prob: Problem, modelled: np.ndarray) -> list[float]:
    """Our full inequality rows from the modelled ones: 1 in each unused slot."""
    it = iter(modelled.tolist())
    return [1.0 if r["owner"] == "unused" else next(it) for r in prob.ineq_rows]


def rich_self_checks(check) -> None:
    """Model checks of the kinds beyond point targets (no solver agreement asked)."""
    data, q_true = rich_synthetic_problem()
    prob = parse_problem(json.loads(json.dumps(data)))
    model = build_model(prob)
    rng = np.random.default_rng(11)
    err_f = err_g = 0.0
    for _ in range(20):
        q = prob.lower + (prob.upper - prob.lower) * rng.uniform(0, 1, prob.n)
        f_np, eq_np, in_np = numpy_evaluate(prob, q)
        err_f = max(err_f, relative_difference(float(model.f_fun(q)), f_np))
        g_np = np.concatenate([eq_np, in_np])
        err_g = max(err_g, float(np.max(np.abs(np.asarray(ca.vertcat(model.eq_fun(q), model.in_fun(q))).ravel() - g_np))))
    check("all kinds: CasADi model vs NumPy backend", err_f < 1e-12 and err_g < 1e-12,
          f"objective {err_f:.1e}, rows {err_g:.1e}")

    # Known answers at q_true, written without the model's helpers.
    world = numpy_world_transforms(data, q_true)
    ce = np.asarray(model.eq_fun(q_true)).ravel()
    check("all kinds: targets, plane on, axis equalities vanish at the posture that placed them",
          float(np.max(np.abs(ce))) < 1e-12, f"max |c_eq| {np.max(np.abs(ce)):.1e}")
    ci = np.asarray(model.in_fun(q_true)).ravel()
    last = data["constraints"][1]["joint"]
    want_above = 0.2
    want_axis = 1.0
    # Centre of pressure by hand: weights at the segment centres plus the load's tipping moment.
    m = np.asarray(data["mass_kg"])
    com = sum(m[i] * (world[i] @ np.append(data["com_in_joint"][i], 1))[:3] for i in range(prob.n)) / m.sum()
    wb = m.sum() * 9.81
    load = data["balance"]["loads"][0]
    xl = (world[load["joint"]] @ np.append(load["point_in_joint"], 1))[:3]
    fz = -load["force"][2]
    cop = (wb * com[:2] + fz * xl[:2] + np.asarray(load["force"][:2]) * xl[2]) / (wb + fz)
    hull = [(world[0] @ np.append(p["point_in_joint"], 1))[:2] for p in data["balance"]["hull"]]
    edge_rows = []
    for k in range(3):
        a, b = hull[k], hull[(k + 1) % 3]
        # Signed distance of cop left of a->b: the cross product over the edge length.
        cross = (b[0] - a[0]) * (cop[1] - a[1]) - (b[1] - a[1]) * (cop[0] - a[0])
        edge_rows.append(cross / np.linalg.norm(b - a) - 0.01)
    sa, sb = data["spheres"]
    xa = (world[sa["joint"]] @ np.append(sa["center_in_joint"], 1))[:3]
    xb = (world[sb["joint"]] @ np.append(sb["center_in_joint"], 1))[:3]
    box, ball = data["obstacles"]
    local = np.asarray(box["rotation"]).T @ (xb - box["center"])
    excess = np.maximum(np.abs(local) - box["half_extents"], 0.0)
    to_box = np.linalg.norm(excess) if excess.any() else -np.min(box["half_extents"] - np.abs(local))
    to_ball = np.linalg.norm(xa - ball["center"]) - ball["radius"]
    want = np.array([want_above, want_axis] + edge_rows + [np.sum((xa - xb) ** 2) - 0.1 ** 2,
                                                           to_box - 0.05, to_ball - 0.05])
    check("all kinds: plane above, axis along, balance edges, sphere pair, box and ball by hand",
          float(np.max(np.abs(ci - want))) < 1e-12 and world[last] is not None,
          f"max diff {np.max(np.abs(ci - want)):.1e}")

    # Vision: a look-at point on the eyes' line of sight costs only the head tilt; one
    # turned 10 degrees past the eyes' yaw range costs 1 - exp(-7 (1 - cos t)^2) + 4 (1 - cos t)
    # with t = 10 deg - 1.5 deg (the easing's offset) more.
    head = data["gaze"]["head_joint"]
    wh = world[head]
    eye = (wh @ np.append(data["gaze"]["eye_in_head"], 1))[:3]
    sight, lat = wh[:3, 0], wh[:3, 1]
    up = np.cross(sight, lat)
    tilt_term = lat[2] ** 2
    out = []
    for yaw in (0.0, np.radians(45.0)):
        d = 2.0 * (np.cos(yaw) * sight + np.sin(yaw) * lat)
        p = parse_problem(json.loads(json.dumps({**data, "look_at": (eye + d).tolist()})))
        frames = Frames(dict(enumerate(world)), NumpyOps)
        out.append(float(vision_objective(p, frames, NumpyOps)))
    t = np.radians(10.0) - 0.5 * np.radians(3.0)
    want_off = 1 - np.exp(-7 * (1 - np.cos(t)) ** 2) + 4 * (1 - np.cos(t)) + tilt_term
    check("all kinds: vision on the line of sight and 10 degrees past the eyes' range",
          abs(out[0] - tilt_term) < 1e-12 and abs(out[1] - want_off) < 1e-12 and up is not None,
          f"{out[0]:.3e} vs {tilt_term:.3e}, {out[1]:.6f} vs {want_off:.6f}")

    # IPOPT solves it, and a file whose values disagree is a model mismatch.
    r = solve_ipopt(prob, model, 1, warm_up=False)
    check("all kinds: IPOPT converges to a feasible point", r.success and r.max_violation < FEASIBILITY_TOL,
          f"{r.status}, violation {r.max_violation:.1e}, f {r.objective:.6g}")
    ev = {"objective": float(model.f_fun(r.q)),
          "c_eq": np.asarray(model.eq_fun(r.q)).ravel().tolist(),
          "c_ineq": _with_unused(prob, np.asarray(model.in_fun(r.q)).ravel())}
    good = {**data, "ours": {"q": r.q.tolist(), "objective": ev["objective"], "evaluated": ev,
                             "solve_secs_median": r.median_secs, "iterations": r.iterations}}
    bad = json.loads(json.dumps(good))
    bad["ours"]["evaluated"]["objective"] *= 1 + 1e-6
    hidden = json.loads(json.dumps(good))
    hidden["unsupported"] = ["obstacle shapes other than sphere and box"]
    verdicts = [model_check(parse_problem(json.loads(json.dumps(d))), model)[0]
                for d in (good, bad, hidden)]
    check("model check: accepts its own values, refuses a 1e-6 objective change and "
          "an unmodelled kind", verdicts == [True, False, False], str(verdicts))


def self_test(runs: int, json_out: Path | None) -> int:
    """Check the model against NumPy, then IPOPT against SLSQP."""
    checks: list[tuple[str, bool, str]] = []

    def check(name: str, ok: bool, detail: str) -> None:
        checks.append((name, ok, detail))

    data = synthetic_problem()
    prob = parse_problem(json.loads(json.dumps(data)))  # through JSON, as a file would
    model = build_model(prob)

    # 1. Symbolic model == direct NumPy formulas at random postures.
    rng = np.random.default_rng(7)
    err_f = err_g = 0.0
    for _ in range(20):
        q = prob.lower + (prob.upper - prob.lower) * rng.uniform(0, 1, prob.n)
        err_f = max(err_f, relative_difference(float(model.f_fun(q)), numpy_objective(data, q)))
        world = numpy_world_transforms(data, q)
        g_ref = np.concatenate([(world[t["joint"]] @ np.append(t["point_in_joint"], 1))[:3]
                                - np.asarray(t["target"]) for t in prob.targets])
        err_g = max(err_g, float(np.max(np.abs(np.asarray(model.eq_fun(q)).ravel() - g_ref))))
    check("model objective vs numpy", err_f < 1e-12, f"max rel. diff. {err_f:.1e}")
    check("model constraints vs numpy", err_g < 1e-12, f"max abs. diff. {err_g:.1e}")

    # 2. Both solvers, then a file round trip with IPOPT's answer as a
    #    stand-in for "ours", so the full report path runs too.
    ipopt = solve_ipopt(prob, model, runs)
    slsqp = solve_slsqp(prob, model, runs)
    for r in (ipopt, slsqp):
        check(f"{r.solver} converged", r.success, r.status)
        check(f"{r.solver} feasible", r.max_violation < FEASIBILITY_TOL,
              f"max violation {r.max_violation:.1e}")
    rel = relative_difference(ipopt.objective, slsqp.objective)
    check("IPOPT and SLSQP objectives agree", rel <= OBJECTIVE_RTOL,
          f"{ipopt.objective:.10g} vs {slsqp.objective:.10g}, rel. diff. {rel:.1e}")
    deg, metres = posture_difference(prob, ipopt.q, slsqp.q)
    check("IPOPT and SLSQP reach the same posture", deg <= SAME_POSTURE_DEG,
          f"max dq {deg:.2e} deg")
    # The start must not already be optimal, or the test proves little.
    f0 = float(model.f_fun(prob.q0))
    v0 = max_violation(prob, model, prob.q0)
    check("start is infeasible (solvers had work to do)", v0 > 1e-2,
          f"q0 violation {v0:.2f} m, f(q0) = {f0:.3g}")

    data["ours"] = {"q": ipopt.q.tolist(), "objective": ipopt.objective,
                    "solve_secs_median": ipopt.median_secs,
                    "iterations": ipopt.iterations, "status": "stand-in (IPOPT)",
                    "max_violation": ipopt.max_violation}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "synthetic.json"
        path.write_text(json.dumps(data))
        prob_file = load_problem(path)
    rows = run_comparison(prob_file, runs)
    print("synthetic problem, 'ours' = IPOPT's answer as a stand-in:")
    print_table(prob_file, rows)
    print()
    peers = [r for r in rows if "objective_agrees" in r]
    check("report: every peer agrees with the stand-in",
          len(peers) == 2 and all(r["objective_agrees"] for r in peers),
          ", ".join(f"{r['solver']} rel. diff. {r['objective_rel_diff']:.1e}" for r in peers))
    rich_self_checks(check)

    passed = sum(ok for _, ok, _ in checks)
    for name, ok, detail in checks:
        print(f"  [{'ok' if ok else 'FAIL'}] {name}: {detail}")
    print(f"self-test: {passed} passed, {len(checks) - passed} failed")
    if json_out:
        write_json(json_out, prob_file, rows,
                   {"self_test": [{"check": c, "ok": ok, "detail": d} for c, ok, d in checks]})
    return 0 if passed == len(checks) else 1


# --------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------

def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("problem", nargs="*", type=Path,
                        help="problem file(s) exported by the mannequin CLI; with more "
                             "than one, a row per file and a summary (IPOPT only)")
    parser.add_argument("--random-dir", type=Path, metavar="DIR",
                        help="compare every P*.json in DIR (bench export-nlp --random)")
    parser.add_argument("--runs", type=int, default=None,
                        help="timed solve calls per solver (median reported); >= 5 for "
                             "one file (default 7), >= 1 for many (default 3)")
    parser.add_argument("--json", type=Path, metavar="OUT",
                        help="also write the results as JSON to OUT")
    parser.add_argument("--self-test", action="store_true",
                        help="solve a synthetic problem and check the solvers agree")
    parser.add_argument("--write-synthetic", type=Path, metavar="OUT",
                        help="write the self-test's synthetic problem (no 'ours') to OUT")
    args = parser.parse_args(argv)
    paths = list(args.problem)
    if args.random_dir:
        found = sorted(args.random_dir.glob("P*.json"))
        if not found:
            parser.error(f"no P*.json in {args.random_dir}")
        paths += found
    batch = len(paths) > 1 or args.random_dir is not None
    runs = args.runs if args.runs is not None else (3 if batch else 7)
    if runs < (1 if batch else 5):
        parser.error("--runs must be at least 5 (at least 1 with several problems)")

    if args.write_synthetic:
        args.write_synthetic.write_text(json.dumps(synthetic_problem(), indent=1))
        print(f"wrote {args.write_synthetic}")
        return 0
    if args.self_test:
        return self_test(runs, args.json)
    if not paths:
        parser.error("give a problem file, --random-dir, --self-test or --write-synthetic")
    if batch:
        return run_batch(paths, runs, args.json)

    try:
        prob = load_problem(paths[0])
    except ValueError as err:
        parser.error(str(err))
    if prob.ours is not None and "evaluated" in prob.ours or prob.unsupported:
        ok, detail = model_check(prob, build_model(prob) if not prob.unsupported else None)
        print(f"model check against the file's values at our q: "
              f"{'ok' if ok else 'MODEL MISMATCH'} ({detail})")
        if not ok:
            return 1
    rows = run_comparison(prob, runs)
    print_table(prob, rows)
    if args.json:
        write_json(args.json, prob, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
