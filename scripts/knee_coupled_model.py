# Writes data/opensim/knee_coupled.osim (a test model written for mannequin).
def frame(name, parent, t, o="0 0 0"):
    return f"""<PhysicalOffsetFrame name="{name}"><socket_parent>{parent}</socket_parent><translation>{t}</translation><orientation>{o}</orientation></PhysicalOffsetFrame>"""
def coord(name, rng, default=0.0, locked="false"):
    return f"""<Coordinate name="{name}"><default_value>{default}</default_value><range>{rng}</range><clamped>false</clamped><locked>{locked}</locked><prescribed>false</prescribed></Coordinate>"""
def ta(name, axis, coords="", func='<Constant name="function"><value>0</value></Constant>'):
    return f"""<TransformAxis name="{name}"><coordinates>{coords}</coordinates><axis>{axis}</axis>{func}</TransformAxis>"""
def lin(a, b): return f'<LinearFunction name="function"><coefficients>{a} {b}</coefficients></LinearFunction>'
def spline(tag, x, y, name="function"): return f'<{tag} name="{name}"><x>{x}</x><y>{y}</y></{tag}>'
def body(name, mass, com, inertia):
    return f"""<Body name="{name}"><mass>{mass}</mass><mass_center>{com}</mass_center><inertia>{inertia}</inertia></Body>"""
def joint(name, parent, child, pt, ct, coords, axes, po="0 0 0", co="0 0 0"):
    return f"""<CustomJoint name="{name}"><socket_parent_frame>{parent}_offset</socket_parent_frame><socket_child_frame>{child}_offset</socket_child_frame>
<coordinates>{''.join(coords)}</coordinates>
<frames>{frame(parent+'_offset', '/ground' if parent=='ground' else '/bodyset/'+parent, pt, po)}{frame(child+'_offset', '/bodyset/'+child, ct, co)}</frames>
<SpatialTransform>{''.join(axes)}</SpatialTransform></CustomJoint>"""
def pp(name, body, loc): return f'<PathPoint name="{name}"><socket_parent_frame>{"/ground" if body == "ground" else "/bodyset/" + body}</socket_parent_frame><location>{loc}</location></PathPoint>'
def muscle(name, points, f0, lopt, lts):
    return f"""<Thelen2003Muscle name="{name}"><GeometryPath name="path"><PathPointSet><objects>{''.join(points)}</objects></PathPointSet></GeometryPath>
<max_isometric_force>{f0}</max_isometric_force><optimal_fiber_length>{lopt}</optimal_fiber_length><tendon_slack_length>{lts}</tendon_slack_length><pennation_angle_at_optimal>0</pennation_angle_at_optimal></Thelen2003Muscle>"""

X = "-2.0 -1.5 -1.0 -0.5 0.0 0.2"
knee_axes = [
    ta("rotation1", "0 0 1", "knee_angle", lin(1, 0)),
    ta("rotation2", "1 0 0", "knee_angle", '<MultiplierFunction name="function"><function>' + spline("SimmSpline", X, "0.10 0.07 0.05 0.02 0 -0.01", "f") + '</function><scale>0.5</scale></MultiplierFunction>'),
    ta("rotation3", "0 1 0", "knee_angle", '<PolynomialFunction name="function"><coefficients>0.02 -0.03 0.01</coefficients></PolynomialFunction>'),
    ta("translation1", "1 0 0", "knee_angle", spline("SimmSpline", X, "-0.0032 0.0041 0.0041 -0.001 -0.0031 -0.0052")),
    ta("translation2", "0 1 0", "knee_angle", spline("NaturalCubicSpline", X, "-0.4226 -0.4196 -0.4140 -0.4082 -0.3960 -0.3950")),
    ta("translation3", "0 0 1", "knee_angle", lin(0.01, 0.002)),
]
hip_axes = [
    ta("rotation1", "0 0 1", "hip_flexion", lin(1, 0)),
    ta("rotation2", "1 0 0"), ta("rotation3", "0 1 0"),
    ta("translation1", "1 0 0"), ta("translation2", "0 1 0"), ta("translation3", "0 0 1"),
]
pat_axes = [
    ta("rotation1", "0 0 1", "patella_angle", lin(1, 0)),
    ta("rotation2", "1 0 0"), ta("rotation3", "0 1 0"),
    ta("translation1", "1 0 0", "patella_angle", lin(0.02, 0.05)),
    ta("translation2", "0 1 0", "", '<Constant name="function"><value>-0.02</value></Constant>'),
    ta("translation3", "0 0 1"),
]
bodies = [
    body("thigh", 8.0, "0 -0.17 0.01", "0.15 0.03 0.16 0.002 -0.001 0.003"),
    body("shank", 3.5, "0.01 -0.18 0", "0.05 0.006 0.052 -0.001 0.0005 0.0008"),
    body("patella", 0.1, "0.005 0.01 0", "0.0001 0.00008 0.00012 0 0 0"),
]
joints = [
    joint("hip", "ground", "thigh", "0 1.0 0", "0 0 0", [coord("hip_flexion", "-1.2 2.0")], hip_axes),
    joint("knee", "thigh", "shank", "0 0 0", "0 0 0", [coord("knee_angle", "-2.0 0.2")], knee_axes),
    joint("patellofemoral", "shank", "patella", "0.04 0.0 0", "0 0 0", [coord("patella_angle", "-1.0 0.1")], pat_axes),
]
moving = ('<MovingPathPoint name="ham-P2"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>-0.03 -0.05 0</location>'
    '<socket_x_coordinate>/jointset/knee/knee_angle</socket_x_coordinate><socket_y_coordinate>/jointset/knee/knee_angle</socket_y_coordinate><socket_z_coordinate>/jointset/knee/knee_angle</socket_z_coordinate>'
    '<x_location>' + spline("SimmSpline", X, "-0.020 -0.028 -0.032 -0.030 -0.026 -0.025", "x_location") + '</x_location>'
    '<y_location>' + spline("NaturalCubicSpline", X, "-0.030 -0.040 -0.046 -0.050 -0.052 -0.052", "y_location") + '</y_location><z_location><Constant name="z_location"><value>0.005</value></Constant></z_location></MovingPathPoint>')
cond = ('<ConditionalPathPoint name="gas-P2"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>-0.02 -0.02 0.01</location>'
    '<socket_coordinate>/jointset/patellofemoral/patella_angle</socket_coordinate><range>-0.7 0.1</range></ConditionalPathPoint>')
muscles = [
    muscle("vas", [pp("vas-P1", "thigh", "0.03 -0.2 0.01"), pp("vas-P2", "patella", "0.0 0.03 0"), pp("vas-P3", "shank", "0.035 -0.08 0")], 3000, 0.09, 0.20),
    muscle("ham", [pp("ham-P1", "ground", "-0.06 0.95 0.01"), moving, pp("ham-P3", "shank", "-0.02 -0.12 0")], 1000, 0.1, 0.30),
    muscle("gas", [pp("gas-P1", "thigh", "-0.02 -0.38 0.01"), cond, pp("gas-P3", "shank", "-0.03 -0.35 0")], 1500, 0.06, 0.35),
]
coupler = ('<CoordinateCouplerConstraint name="patella_coupler"><isEnforced>true</isEnforced>'
    '<coupled_coordinates_function>' + spline("SimmSpline", X, "-0.60 -0.48 -0.33 -0.16 0 0.03") + '</coupled_coordinates_function>'
    '<independent_coordinate_names>knee_angle</independent_coordinate_names><dependent_coordinate_name>patella_angle</dependent_coordinate_name>'
    '<scale_factor>1</scale_factor></CoordinateCouplerConstraint>')
doc = f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- A test model written for mannequin's osim crate (not an OpenSim distribution model): a hip, a knee whose
     six transform axes are functions of knee_angle (linear, multiplier of a SimmSpline, polynomial, SimmSpline,
     NaturalCubicSpline, non-unit linear), a patella whose coordinate a CoordinateCouplerConstraint sets from
     knee_angle, and three muscles (fixed, moving and conditional path points). Written by scripts/knee_coupled_model.py. -->
<OpenSimDocument Version="40600">
<Model name="knee_coupled">
<Ground name="ground"/>
<gravity>0 -9.8066499999999994 0</gravity>
<BodySet name="bodyset"><objects>{''.join(bodies)}</objects></BodySet>
<JointSet name="jointset"><objects>{''.join(joints)}</objects></JointSet>
<ConstraintSet name="constraintset"><objects>{coupler}</objects></ConstraintSet>
<ForceSet name="forceset"><objects>{''.join(muscles)}</objects></ForceSet>
</Model>
</OpenSimDocument>
"""
import sys
open(sys.argv[1], "w").write(doc)
