//! Coupled joints: transform axes that are functions of a coordinate and a
//! `CoordinateCouplerConstraint`, on `knee_coupled.osim` (a test model written for this crate,
//! `scripts/knee_coupled_model.py`) and on arm26 with a coupled elbow translation. Checked
//! against identities (virtual work, energy balance, finite differences) and against OpenSim
//! 4.6 itself (`scripts/opensim_knee_coupled.py`).

use osim::analysis::{CoordinateMotion, StaticOptimizationOptions, static_optimization};
use osim::paths::{PathEvaluator, PathSet};
use osim::{OsimError, OsimModel, Storage};
use skeleton::Data;

use crate::arm26::{csv, data_path};

fn knee() -> OsimModel {
    OsimModel::load(&data_path("knee_coupled.osim")).expect("knee_coupled.osim imports")
}

fn knee_text() -> String {
    std::fs::read_to_string(data_path("knee_coupled.osim")).expect("knee_coupled.osim")
}

/// Path lengths and `dL/dq` of every muscle at `q`.
fn lengths(m: &OsimModel, q: &[f64]) -> Vec<(f64, Vec<f64>)> {
    let set = PathSet::new(m).expect("paths");
    let mut eval = PathEvaluator::default();
    let mut data = Data::new(&m.model);
    let mut qa = vec![0.0; m.model.nv()];
    m.forward_kinematics(&mut data, q, &mut qa).expect("fk");
    (0..m.document.muscles.len())
        .map(|i| {
            let mut dl = vec![0.0; m.nq()];
            let l = eval.evaluate(m, &set, i, &data, q, &mut dl);
            (l, dl)
        })
        .collect()
}

fn inverse_dynamics(m: &OsimModel, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
    let mut data = Data::new(&m.model);
    let mut qa = vec![0.0; m.model.nv()];
    m.forward_kinematics(&mut data, q, &mut qa).expect("fk");
    let mut scratch = vec![0.0; m.scratch_len()];
    let mut tau = vec![0.0; m.nq()];
    m.inverse_dynamics(&mut data, q, qd, qdd, &mut scratch, &mut tau)
        .expect("id");
    tau
}

/// Potential energy from the document bodies' centres of mass (independent of the RNEA).
fn potential(m: &OsimModel, q: &[f64]) -> f64 {
    let mut data = Data::new(&m.model);
    let mut qa = vec![0.0; m.model.nv()];
    m.forward_kinematics(&mut data, q, &mut qa).expect("fk");
    let g = m.document.gravity.length();
    m.document
        .bodies
        .iter()
        .enumerate()
        .map(|(b, body)| {
            body.mass
                * g
                * m.world_from_body(&data, b)
                    .transform_point3(body.mass_center)
                    .z
        })
        .sum()
}

/// Kinetic energy `qd_a^T M_a qd_a / 2` over the axes, with the skeleton's CRBA.
fn kinetic(m: &OsimModel, q: &[f64], qd: &[f64]) -> f64 {
    let nv = m.model.nv();
    let mut data = Data::new(&m.model);
    let mut state = vec![0.0; 3 * nv];
    m.axis_state(q, qd, &vec![0.0; m.nq()], &mut state);
    skeleton::kinematics::forward_kinematics(&m.model, &mut data, &state[..nv]).expect("fk");
    let mut mm = vec![0.0; nv * nv];
    skeleton::crba::crba(&m.model, &mut data, &mut mm).expect("crba");
    let v = &state[nv..2 * nv];
    let mut e = 0.0;
    for i in 0..nv {
        for j in 0..nv {
            e += 0.5 * v[i] * mm[i * nv + j] * v[j];
        }
    }
    e
}

#[test]
fn the_knee_imports_with_one_dof_per_moving_axis() {
    let m = knee();
    assert_eq!(m.coordinates, ["hip_flexion", "knee_angle"]);
    // hip rotation, six knee axes, the patella's rotation and translation.
    assert_eq!(m.model.nv(), 9);
    assert!(!m.direct);
    assert_eq!(m.dependents.len(), 1);
    assert_eq!(m.dependents[0].name, "patella_angle");
    assert_eq!(m.dependents[0].independent, 1);
    assert!(m.drives.iter().filter(|d| d.coupler.is_some()).count() == 2);
    // The knee's first axis is the coordinate itself and keeps its name.
    assert!(m.model.dof_index("knee_angle").is_ok());
    assert!(m.model.dof_index("knee/translation1").is_ok());
}

#[test]
fn the_knee_matches_opensim() {
    let m = knee();
    let (h, rows) = csv("opensim_knee_coupled.csv");
    assert!(rows.len() >= 9);
    let col = |n: &str| h.iter().position(|x| x == n).expect(n);
    let shank = m.body_index("shank").expect("shank");
    let patella = m.body_index("patella").expect("patella");
    let ground_from_world = m.world_from_ground.inverse();
    let g = &m.dependents[0].function;
    for r in &rows {
        let v = |n: &str| -> f64 { r[col(n)].parse().expect("number") };
        let q = [v("hip"), v("knee")];
        let (qd, qdd) = ([v("hip_d"), v("knee_d")], [v("hip_dd"), v("knee_dd")]);
        // The coupler's dependent coordinate.
        assert!((g.value(q[1]) - v("patella")).abs() < 1e-12);
        // Forward kinematics: the bodies' origins in OpenSim's ground.
        let mut data = Data::new(&m.model);
        let mut qa = vec![0.0; m.model.nv()];
        m.forward_kinematics(&mut data, &q, &mut qa).expect("fk");
        for (b, name) in [(shank, "shank"), (patella, "patella")] {
            let o = ground_from_world.transform_point3(m.world_from_body(&data, b).translation);
            for (k, a) in ["x", "y", "z"].iter().enumerate() {
                let theirs = v(&format!("{name}_{a}"));
                assert!(
                    (o[k] - theirs).abs() < 1e-10,
                    "{name} {a}: {} vs OpenSim's {theirs}",
                    o[k]
                );
            }
        }
        // Inverse dynamics. OpenSim's solver reports each mobility's force ignoring the
        // coupler; the independent coordinate's is their virtual work along it. With the
        // coordinates at rest they agree within 1e-6 relative / 1e-4 N m; with speeds,
        // OpenSim's own forces miss its own energy balance by up to ~1e-4 W (its
        // velocity terms of the spline axes), so there the power is checked against
        // OpenSim's energy rate and the forces within 1e-3 N m.
        let tau = inverse_dynamics(&m, &q, &qd, &qdd);
        let (_, dg) = g.value_and_slope(q[1]);
        let expected = [v("id_hip"), v("id_knee") + dg * v("id_patella")];
        let at_rest = qd == [0.0, 0.0];
        for k in 0..2 {
            let err = (tau[k] - expected[k]).abs();
            let tolerance = if at_rest {
                1e-4_f64.min(1e-6 * expected[k].abs().max(1.0))
            } else {
                1e-3
            };
            assert!(
                err < tolerance,
                "{}: {} N m vs OpenSim's {} N m",
                m.coordinates[k],
                tau[k],
                expected[k]
            );
        }
        let power = tau[0] * qd[0] + tau[1] * qd[1];
        let rate = v("energy_rate");
        assert!(
            (power - rate).abs() < 1e-7 * (1.0 + rate.abs()),
            "power {power} W vs OpenSim's energy rate {rate} W"
        );
        // Muscle lengths and moment arms (OpenSim's computeMomentArm follows the coupler).
        for (i, (l, dl)) in lengths(&m, &q).iter().enumerate() {
            let name = &m.document.muscles[i].name;
            let lo = v(&format!("{name}_length"));
            assert!((l - lo).abs() < 1e-9, "{name}: length {l} vs {lo}");
            for (k, c) in ["hip", "knee"].iter().enumerate() {
                // -dL/dq from OpenSim's own lengths, for every muscle ...
                let fd = v(&format!("{name}_fd_{c}"));
                assert!(
                    (-dl[k] - fd).abs() < 1e-7,
                    "{name} {c}: moment arm {} vs -dL/dq of OpenSim's lengths {fd}",
                    -dl[k]
                );
                // ... and OpenSim's computeMomentArm where it equals that: not for ham,
                // whose moving path point's own motion OpenSim's moment arm leaves out.
                if name != "ham" {
                    let theirs = v(&format!("{name}_ma_{c}"));
                    assert!(
                        (-dl[k] - theirs).abs() < 1e-6,
                        "{name} {c}: moment arm {} vs OpenSim's {theirs}",
                        -dl[k]
                    );
                }
            }
        }
    }
}

#[test]
fn moment_arms_are_minus_the_length_derivative_in_the_coordinates() {
    let m = knee();
    let h = 1e-6;
    for q in [[0.3, -1.3], [-0.6, -0.4], [1.1, -1.75]] {
        let base = lengths(&m, &q);
        for k in 0..2 {
            let (mut qp, mut qm) = (q, q);
            qp[k] += h;
            qm[k] -= h;
            let (lp, lm) = (lengths(&m, &qp), lengths(&m, &qm));
            for i in 0..base.len() {
                let fd = (lp[i].0 - lm[i].0) / (2.0 * h);
                assert!(
                    (fd - base[i].1[k]).abs() < 1e-7,
                    "muscle {i}, coordinate {k} at {q:?}: dL/dq {} vs {fd}",
                    base[i].1[k]
                );
            }
        }
    }
}

#[test]
fn gravity_torques_are_the_potential_energy_gradient() {
    let m = knee();
    let h = 1e-6;
    for q in [[0.3, -1.3], [-0.6, -0.4], [1.1, -1.75]] {
        let tau = inverse_dynamics(&m, &q, &[0.0; 2], &[0.0; 2]);
        for k in 0..2 {
            let (mut qp, mut qm) = (q, q);
            qp[k] += h;
            qm[k] -= h;
            let fd = (potential(&m, &qp) - potential(&m, &qm)) / (2.0 * h);
            assert!(
                (tau[k] - fd).abs() < 1e-6,
                "coordinate {k} at {q:?}: gravity torque {} vs dV/dq {fd}",
                tau[k]
            );
        }
    }
}

/// Along a path `q(t)`, the generalized forces' work equals the change of kinetic plus
/// potential energy (kinetic energy from the axes' CRBA mass matrix, potential from the bodies'
/// centres of mass): this checks `J`, the `h'' qd^2` term and `J^T` together.
#[test]
fn inverse_dynamics_balances_energy_along_a_path() {
    let m = knee();
    let path = |t: f64| -> ([f64; 2], [f64; 2], [f64; 2]) {
        (
            [0.2 + 0.8 * t.sin(), -1.0 + 0.7 * (1.3 * t).sin()],
            [0.8 * t.cos(), 0.91 * (1.3 * t).cos()],
            [-0.8 * t.sin(), -1.183 * (1.3 * t).sin()],
        )
    };
    let energy = |t: f64| {
        let (q, qd, _) = path(t);
        kinetic(&m, &q, &qd) + potential(&m, &q)
    };
    let power = |t: f64| {
        let (q, qd, qdd) = path(t);
        let tau = inverse_dynamics(&m, &q, &qd, &qdd);
        tau[0] * qd[0] + tau[1] * qd[1]
    };
    let (t1, n) = (1.5, 600);
    let dt = t1 / n as f64;
    let mut work = 0.0;
    for k in 0..n {
        let t = k as f64 * dt;
        work += dt / 6.0 * (power(t) + 4.0 * power(t + dt / 2.0) + power(t + dt));
    }
    let change = energy(t1) - energy(0.0);
    assert!(
        (work - change).abs() < 1e-6 * (1.0 + change.abs()),
        "work {work} J vs energy change {change} J"
    );
    // Leaving out the h'' qd^2 term breaks the balance (the test can fail).
    let mut worst: f64 = 0.0;
    for k in 0..20 {
        let (q, qd, qdd) = path(0.07 * k as f64);
        let full = inverse_dynamics(&m, &q, &qd, &qdd);
        let mut data = Data::new(&m.model);
        let nv = m.model.nv();
        let mut st = vec![0.0; 3 * nv];
        m.axis_state(&q, &qd, &qdd, &mut st);
        skeleton::kinematics::forward_kinematics(&m.model, &mut data, &st[..nv]).expect("fk");
        let mut t_axes = vec![0.0; nv];
        let mut acc = vec![0.0; nv];
        for (a, d) in acc.iter_mut().zip(&m.drives) {
            *a = d.evaluate(q[d.coordinate]).1 * qdd[d.coordinate];
        }
        skeleton::rnea::rnea(
            &m.model,
            &mut data,
            &st[..nv],
            &st[nv..2 * nv],
            &acc,
            &[],
            &mut t_axes,
        )
        .expect("rnea");
        let mut partial = vec![0.0; 2];
        m.to_coordinates(&q, &t_axes, &mut partial);
        worst = worst.max((partial[1] - full[1]).abs());
    }
    assert!(worst > 1e-3, "the curvature term changes nothing ({worst})");
}

#[test]
fn a_motion_without_the_dependent_column_runs_static_optimization() {
    let m = knee();
    let mut text = String::from(
        "knee\nversion=1\nnRows=21\nnColumns=3\ninDegrees=yes\nendheader\ntime\thip_flexion\tknee_angle\n",
    );
    for k in 0..21 {
        let t = 0.05 * k as f64;
        text.push_str(&format!(
            "{t}\t{}\t{}\n",
            20.0 * (2.0 * t).sin(),
            -60.0 + 30.0 * (3.0 * t).sin()
        ));
    }
    let storage = Storage::parse(&text).expect("storage");
    let motion = CoordinateMotion::from_storage(&m, &storage, None).expect("motion");
    assert_eq!(motion.nv, 2);
    let r = static_optimization(
        &m,
        &motion,
        0.2,
        0.8,
        StaticOptimizationOptions {
            muscle_physiology: false,
        },
    )
    .expect("static optimization");
    assert_eq!(r.coordinates, ["hip_flexion", "knee_angle"]);
    assert_eq!(
        r.torque_storage(&m).labels,
        ["hip_flexion_moment", "knee_angle_moment"]
    );
    for (k, t) in r.times.iter().enumerate() {
        let (q, qd, qdd) = motion.row(motion.rows_between(*t, *t).start);
        let tau = inverse_dynamics(&m, q, qd, qdd);
        assert!((tau[0] - r.torques[2 * k]).abs() < 1e-9);
        assert!((tau[1] - r.torques[2 * k + 1]).abs() < 1e-9);
        if !r.infeasible_rows.contains(&k) {
            assert!(r.residuals[2 * k..2 * k + 2].iter().all(|x| x.abs() < 1e-6));
        }
    }
}

#[test]
fn a_coupler_that_is_not_enforced_leaves_the_coordinate_free() {
    let text = knee_text().replace(
        "<isEnforced>true</isEnforced>",
        "<isEnforced>false</isEnforced>",
    );
    let m = OsimModel::from_xml(&text).expect("imports");
    assert_eq!(
        m.coordinates,
        ["hip_flexion", "knee_angle", "patella_angle"]
    );
    assert!(m.dependents.is_empty());
    assert!(
        m.document
            .warnings
            .iter()
            .any(|w| w.contains("patella_coupler"))
    );
}

#[test]
fn unsupported_couplings_are_named() {
    let base = knee_text();
    let cases = [
        (
            "<independent_coordinate_names>knee_angle</independent_coordinate_names>",
            "<independent_coordinate_names>knee_angle hip_flexion</independent_coordinate_names>",
            "2 independent coordinates",
        ),
        (
            "<independent_coordinate_names>knee_angle</independent_coordinate_names>",
            "<independent_coordinate_names>patella_angle</independent_coordinate_names>",
            "itself",
        ),
        (
            "<Coordinate name=\"patella_angle\"><default_value>0.0</default_value><range>-1.0 0.1</range><clamped>false</clamped><locked>false</locked>",
            "<Coordinate name=\"patella_angle\"><default_value>0.0</default_value><range>-1.0 0.1</range><clamped>false</clamped><locked>true</locked>",
            "locked",
        ),
        (
            "<scale_factor>1</scale_factor>",
            "<scale_factor>2</scale_factor>",
            "scale_factor",
        ),
        (
            "<coupled_coordinates_function><SimmSpline name=\"function\">",
            "<coupled_coordinates_function><StepFunction name=\"function\">",
            "StepFunction",
        ),
    ];
    for (from, to, word) in cases {
        assert!(base.contains(from), "{from}");
        let text = base.replacen(from, to, 1);
        let text = if word == "StepFunction" {
            text.replacen(
                "</SimmSpline></coupled_coordinates_function>",
                "</StepFunction></coupled_coordinates_function>",
                1,
            )
        } else {
            text
        };
        match OsimModel::from_xml(&text) {
            Err(OsimError::Unsupported(e)) => assert!(e.contains(word), "{to}: {e}"),
            other => panic!("{to}: {other:?}"),
        }
    }
    // Chained couplers: the hip set by the patella, which the knee sets.
    let chained = base.replacen(
        "</CoordinateCouplerConstraint>",
        "</CoordinateCouplerConstraint><CoordinateCouplerConstraint name=\"chain\">\
         <coupled_coordinates_function><LinearFunction><coefficients>1 0</coefficients></LinearFunction></coupled_coordinates_function>\
         <independent_coordinate_names>patella_angle</independent_coordinate_names>\
         <dependent_coordinate_name>hip_flexion</dependent_coordinate_name></CoordinateCouplerConstraint>",
        1,
    );
    match OsimModel::from_xml(&chained) {
        Err(OsimError::Unsupported(e)) => assert!(e.contains("chained"), "{e}"),
        other => panic!("chained couplers: {other:?}"),
    }
}

/// arm26 with the elbow's first translation a SimmSpline of the elbow angle: moment arms over
/// the wraps stay `-dL/dq`, and the model with a flat spline is arm26 itself.
#[test]
fn arm26_with_a_coupled_elbow_translation() {
    let base = std::fs::read_to_string(data_path("arm26.osim")).expect("arm26");
    let plain = OsimModel::from_xml(&base).expect("arm26");
    assert!(plain.direct);
    // Put the coupling on the elbow's translation1 (a constant axis in arm26).
    let t1 = base
        .rfind("<TransformAxis name=\"translation1\">")
        .expect("translation1");
    let end = t1 + base[t1..].find("</TransformAxis>").expect("end");
    let coupled = |y: &str| {
        format!(
            "{}<TransformAxis name=\"translation1\"><coordinates>r_elbow_flex</coordinates><axis>1 0 0</axis><SimmSpline><x>0 0.8 1.6 2.3</x><y>{y}</y></SimmSpline>{}",
            &base[..t1],
            &base[end..]
        )
    };
    let flat = OsimModel::from_xml(&coupled("0 0 0 0")).expect("flat spline");
    let m = OsimModel::from_xml(&coupled("0 0.004 0.01 0.006")).expect("coupled elbow");
    assert!(!m.direct);
    assert_eq!(m.coordinates, plain.coordinates);
    assert_eq!(m.model.nv(), 3);
    let h = 1e-6;
    for q in [[0.3, 0.4], [1.0, 1.2], [-0.2, 2.0]] {
        let (a, b) = (lengths(&plain, &q), lengths(&flat, &q));
        for (x, y) in a.iter().zip(&b) {
            assert!((x.0 - y.0).abs() < 1e-12 && (x.1[1] - y.1[1]).abs() < 1e-12);
        }
        let ta = inverse_dynamics(&plain, &q, &[0.5, -1.0], &[2.0, 3.0]);
        let tb = inverse_dynamics(&flat, &q, &[0.5, -1.0], &[2.0, 3.0]);
        assert!((ta[0] - tb[0]).abs() < 1e-10 && (ta[1] - tb[1]).abs() < 1e-10);
        let base_l = lengths(&m, &q);
        let changed = base_l.iter().zip(&a).any(|(x, y)| (x.0 - y.0).abs() > 1e-4);
        assert!(changed, "the spline moves the paths");
        for k in 0..2 {
            let (mut qp, mut qm) = (q, q);
            qp[k] += h;
            qm[k] -= h;
            let (lp, lm) = (lengths(&m, &qp), lengths(&m, &qm));
            for i in 0..base_l.len() {
                let fd = (lp[i].0 - lm[i].0) / (2.0 * h);
                // As in arm26's own test: BIClong and TRIlong wrap ellipsoids on a plane
                // section, where the derivative with the tangent points held on the surface's
                // body differs from -dL/dq by up to 5e-4 m; other paths are exact.
                let name = &m.document.muscles[i].name;
                let tol = if name == "BIClong" || name == "TRIlong" {
                    5e-4
                } else {
                    1e-7
                };
                assert!(
                    (fd - base_l[i].1[k]).abs() < tol,
                    "arm26 muscle {i}, coordinate {k} at {q:?}: {} vs {fd}",
                    base_l[i].1[k]
                );
            }
        }
    }
}

#[test]
fn a_coordinate_without_motion_type_takes_its_kind_from_the_joint() {
    // OpenSim 4 documents carry no motion_type: a coordinate that moves translation axes
    // only (gait2392's pelvis_tx) is translational. Here the hip's coordinate is moved from
    // rotation1 to translation1.
    let text = knee_text().replacen(
        "<TransformAxis name=\"rotation1\"><coordinates>hip_flexion</coordinates><axis>0 0 1</axis><LinearFunction name=\"function\"><coefficients>1 0</coefficients></LinearFunction>",
        "<TransformAxis name=\"rotation1\"><coordinates></coordinates><axis>0 0 1</axis><Constant name=\"function\"><value>0</value></Constant>",
        1,
    );
    let text = text.replacen(
        "<TransformAxis name=\"translation1\"><coordinates></coordinates><axis>1 0 0</axis><Constant name=\"function\"><value>0</value></Constant>",
        "<TransformAxis name=\"translation1\"><coordinates>hip_flexion</coordinates><axis>1 0 0</axis><LinearFunction name=\"function\"><coefficients>1 0</coefficients></LinearFunction>",
        1,
    );
    assert_ne!(text, knee_text());
    let m = OsimModel::from_xml(&text).expect("imports");
    let i = m
        .coordinates
        .iter()
        .position(|c| c == "hip_flexion")
        .expect("hip");
    assert!(!m.coordinate_rotational[i], "hip_flexion is translational");
    // Its value is a distance: the thigh slides along the hip frame's x by q.
    let thigh = m.body_index("thigh").expect("thigh");
    let at = |v: f64| {
        let mut q: Vec<f64> = m.coordinate_ranges.iter().map(|_| 0.0).collect();
        q[i] = v;
        let mut data = Data::new(&m.model);
        let mut qa = vec![0.0; m.model.nv()];
        m.forward_kinematics(&mut data, &q, &mut qa).expect("fk");
        m.world_from_body(&data, thigh).translation
    };
    let moved = (at(0.1) - at(0.0)).length();
    assert!((moved - 0.1).abs() < 1e-12, "{moved}");
    // The same coordinate with an explicit rotational motion_type is refused, with its name.
    let typed = text.replacen(
        "<Coordinate name=\"hip_flexion\">",
        "<Coordinate name=\"hip_flexion\"><motion_type>rotational</motion_type>",
        1,
    );
    let e = OsimModel::from_xml(&typed).expect_err("kind mismatch");
    assert!(e.to_string().contains("hip_flexion"), "{e}");
}
