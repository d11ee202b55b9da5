"""Reference values of OpenSim itself for data/opensim/knee_coupled.osim (mannequin's coupled-joint
test model): per state, the patella coordinate the coupler sets, the shank and patella origins in
ground, InverseDynamicsSolver's generalized forces and each muscle's length and computeMomentArm.

Run with OpenSim's Python package (pip install opensim):
    python scripts/opensim_knee_coupled.py data/opensim/opensim_knee_coupled.csv
"""
import math
import sys

import opensim as osim

model = osim.Model("data/opensim/knee_coupled.osim")
state = model.initSystem()
coords = model.getCoordinateSet()
hip, knee, pat = (coords.get(n) for n in ("hip_flexion", "knee_angle", "patella_angle"))
coupler = osim.CoordinateCouplerConstraint.safeDownCast(model.getConstraintSet().get("patella_coupler"))
g = coupler.getFunction()
solver = osim.InverseDynamicsSolver(model)
muscles = [model.getMuscles().get(i) for i in range(model.getMuscles().getSize())]
# Inverse dynamics without the muscles' forces, as InverseDynamicsTool's default excludes them.
for m in muscles:
    m.setAppliesForce(state, False)
out = open(sys.argv[1], "w")
bodies = [model.getBodySet().get(n) for n in ("shank", "patella")]

out.write(f"# OpenSim {osim.GetVersionAndDate()}; scripts/opensim_knee_coupled.py on data/opensim/knee_coupled.osim\n")
out.write("# id_*: InverseDynamicsSolver.solve per mobility (hip_flexion, knee_angle, patella_angle in tree order),\n")
out.write("# energy_rate: d(kinetic + potential energy)/dt by OpenSim's calcKineticEnergy and calcPotentialEnergy, central differences of 1e-5 s along (qd, qdd)\n")
out.write("# ma_*: Muscle.computeMomentArm; fd_*: -dL/dq by central differences (1e-6) of Muscle.getLength with the coupler's patella_angle\n")
out.write("# muscles applying no force; patella_angle = g(knee_angle) and its speed and acceleration from the coupler's function\n")
cols = ["hip", "knee", "hip_d", "knee_d", "hip_dd", "knee_dd", "patella"]
cols += [f"{b.getName()}_{a}" for b in bodies for a in "xyz"]
cols += ["id_hip", "id_knee", "id_patella", "energy_rate"]
cols += [f"{m.getName()}_{k}" for m in muscles for k in ("length", "ma_hip", "ma_knee", "fd_hip", "fd_knee")]
out.write(",".join(cols) + "\n")
states = []
for k in range(9):
    q_hip = -0.8 + 0.3 * k
    q_knee = -1.9 + 0.24 * k
    states.append((q_hip, q_knee, 0.7 - 0.2 * k, -1.1 + 0.3 * k, 2.0 * math.sin(k), -3.0 + 0.8 * k))
for k in range(4):
    states.append((-0.5 + 0.5 * k, -1.8 + 0.5 * k, 0.0, 0.0, 1.5 - k, -2.0 + 1.2 * k))


def set_state(q_hip, q_knee, v_hip, v_knee):
    x = osim.Vector(1, q_knee)
    hip.setValue(state, q_hip, False)
    knee.setValue(state, q_knee, False)
    pat.setValue(state, g.calcValue(x), False)
    hip.setSpeedValue(state, v_hip)
    knee.setSpeedValue(state, v_knee)
    pat.setSpeedValue(state, g.calcDerivative(osim.StdVectorInt([0]), x) * v_knee)
    model.realizeVelocity(state)


def energy(q_hip, q_knee, v_hip, v_knee):
    set_state(q_hip, q_knee, v_hip, v_knee)
    return model.calcKineticEnergy(state) + model.calcPotentialEnergy(state)

for q_hip, q_knee, v_hip, v_knee, a_hip, a_knee in states:
    x = osim.Vector(1, q_knee)
    p = g.calcValue(x)
    dp = g.calcDerivative(osim.StdVectorInt([0]), x)
    ddp = g.calcDerivative(osim.StdVectorInt([0, 0]), x)
    hip.setValue(state, q_hip, False)
    knee.setValue(state, q_knee, False)
    pat.setValue(state, p, False)
    hip.setSpeedValue(state, v_hip)
    knee.setSpeedValue(state, v_knee)
    pat.setSpeedValue(state, dp * v_knee)
    model.realizeVelocity(state)
    udot = osim.Vector(3, 0.0)
    udot.set(0, a_hip)
    udot.set(1, a_knee)
    udot.set(2, dp * a_knee + ddp * v_knee * v_knee)
    tau = solver.solve(state, udot)
    row = [q_hip, q_knee, v_hip, v_knee, a_hip, a_knee, p]
    for b in bodies:
        o = b.getPositionInGround(state)
        row += [o.get(0), o.get(1), o.get(2)]
    h = 1e-5
    rate = (
        energy(q_hip + h * v_hip, q_knee + h * v_knee, v_hip + h * a_hip, v_knee + h * a_knee)
        - energy(q_hip - h * v_hip, q_knee - h * v_knee, v_hip - h * a_hip, v_knee - h * a_knee)
    ) / (2 * h)
    set_state(q_hip, q_knee, v_hip, v_knee)
    row += [tau.get(0), tau.get(1), tau.get(2), rate]
    for m in muscles:
        row += [m.getLength(state), m.computeMomentArm(state, hip), m.computeMomentArm(state, knee)]
        d = 1e-6
        for dh, dk in ((d, 0.0), (0.0, d)):
            lp = (set_state(q_hip + dh, q_knee + dk, 0.0, 0.0), m.getLength(state))[1]
            lm = (set_state(q_hip - dh, q_knee - dk, 0.0, 0.0), m.getLength(state))[1]
            row.append(-(lp - lm) / (2 * d))
        set_state(q_hip, q_knee, v_hip, v_knee)
    out.write(",".join(f"{v:.17g}" for v in row) + "\n")
