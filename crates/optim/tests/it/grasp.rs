//! Grasp prediction: derivatives of every constraint row against central differences, the
//! signed distance of the cylinder, contacts within 0.5 mm and no finger sphere inside the
//! object on reachable grasps, and an unreachable (too large) handle.

use glam::DVec3;
use optim::NlpProblem;
use optim::geometry::cylinder_signed_distance;
use optim::grasp::{
    GraspKind, GraspObject, GraspProblem, GraspSpec, GraspStatus, open_hand, solve_grasp,
    wrap_angle, wrap_angle_gradient,
};
use skeleton::body::build_body;
use skeleton::{Model, Preset};

fn body(p: Preset) -> Model {
    build_body(&p.anthropometry()).expect("body")
}

struct Eval {
    f: f64,
    g: Vec<f64>,
    ce: Vec<f64>,
    je: Vec<f64>,
    ci: Vec<f64>,
    ji: Vec<f64>,
}

fn eval(p: &mut GraspProblem, x: &[f64]) -> Eval {
    let (n, me, mi) = p.dims();
    let mut e = Eval {
        f: 0.0,
        g: vec![0.0; n],
        ce: vec![0.0; me],
        je: vec![0.0; me * n],
        ci: vec![0.0; mi],
        ji: vec![0.0; mi * n],
    };
    p.eval(
        x, true, &mut e.f, &mut e.g, &mut e.ce, &mut e.je, &mut e.ci, &mut e.ji,
    );
    e
}

/// Every row's Jacobian and the objective's gradient against central differences at a
/// generic posture (no row at a kink: the fingers half-closed, off the surfaces' edges).
fn check_derivatives(model: &Model, spec: &GraspSpec) {
    let q0 = open_hand(model, spec.side, &model.zero_posture()).expect("open hand");
    let mut p = GraspProblem::new(model, spec, &q0).expect("problem");
    let (n, me, mi) = p.dims();
    let mut x = p.variables(&q0);
    for (i, v) in x.iter_mut().enumerate() {
        let (lo, hi) = (p.model.lower[i], p.model.upper[i]);
        *v = lo + (hi - lo) * (0.3 + 0.4 * ((i * 7) % 11) as f64 / 11.0);
    }
    let e = eval(&mut p, &x);
    let h = 1e-6;
    for j in 0..n {
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[j] += h;
        xm[j] -= h;
        let (a, b) = (eval(&mut p, &xp), eval(&mut p, &xm));
        let fd = (a.f - b.f) / (2.0 * h);
        assert!(
            (fd - e.g[j]).abs() <= 1e-5 * (1.0 + fd.abs()),
            "objective column {j}: {fd} vs {}",
            e.g[j]
        );
        for r in 0..me {
            let fd = (a.ce[r] - b.ce[r]) / (2.0 * h);
            let an = e.je[r * n + j];
            assert!(
                (fd - an).abs() <= 1e-6 * (1.0 + fd.abs()),
                "equality row {r} column {j}: {fd} vs {an}"
            );
        }
        for r in 0..mi {
            let fd = (a.ci[r] - b.ci[r]) / (2.0 * h);
            let an = e.ji[r * n + j];
            assert!(
                (fd - an).abs() <= 1e-6 * (1.0 + fd.abs()),
                "inequality row {r} column {j}: {fd} vs {an}"
            );
        }
    }
}

#[test]
fn power_grasp_derivatives_match_finite_differences() {
    let m = body(Preset::P50M);
    let spec = GraspSpec {
        couple_dip: Some(optim::grasp::DIP_PIP_RATIO),
        discomfort: 1.0,
        ..GraspSpec::default()
    };
    check_derivatives(&m, &spec);
}

#[test]
fn pinch_grasp_derivatives_match_finite_differences() {
    let m = body(Preset::P50M);
    let spec = GraspSpec {
        kind: GraspKind::Pinch,
        object: GraspObject::Sphere {
            center: DVec3::new(0.0, 0.09, 0.035),
            radius: 0.012,
        },
        side: optim::grasp::Side::Left,
        ..GraspSpec::default()
    };
    check_derivatives(&m, &spec);
}

#[test]
fn cylinder_distance_gradient_matches_finite_differences() {
    let c = DVec3::new(0.1, -0.2, 0.3);
    let a = DVec3::new(0.3, 0.4, 0.5).normalize();
    let h = 1e-7;
    let points = [
        DVec3::new(0.15, -0.2, 0.3),
        DVec3::new(0.1, -0.1, 0.38),
        DVec3::new(0.3, -0.1, 0.5),
        DVec3::new(0.11, -0.21, 0.3),
        DVec3::new(-0.05, -0.3, 0.2),
    ];
    for p in points {
        let (d, g) = cylinder_signed_distance(c, a, 0.03, 0.06, p);
        for k in 0..3 {
            let mut e = DVec3::ZERO;
            e[k] = h;
            let fd = (cylinder_signed_distance(c, a, 0.03, 0.06, p + e).0
                - cylinder_signed_distance(c, a, 0.03, 0.06, p - e).0)
                / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-6, "{p}: {fd} vs {}", g[k]);
        }
        assert!((g.length() - 1.0).abs() < 1e-12);
        assert!(d.is_finite());
    }
    // On the side, the distance is the radial gap; on an end, the axial one.
    let side = c + a.any_orthonormal_vector() * 0.05;
    assert!((cylinder_signed_distance(c, a, 0.03, 0.06, side).0 - 0.02).abs() < 1e-12);
    let end = c + a * 0.1;
    assert!((cylinder_signed_distance(c, a, 0.03, 0.06, end).0 - 0.04).abs() < 1e-12);
}

#[test]
fn wrap_angle_is_measured_from_the_palm_and_its_gradient_is_exact() {
    let (palmar, distal) = (DVec3::Z, DVec3::Y);
    let c = DVec3::ZERO;
    // Palm side (towards -palmar from the centre) is 0 (approached from the distal side),
    // distal pi/2, far side pi, proximal 3 pi/2.
    let q = std::f64::consts::FRAC_PI_2;
    for (p, want) in [
        (DVec3::new(0.0, 0.01, -1.0), 0.01),
        (DVec3::Y, q),
        (DVec3::Z, 2.0 * q),
        (-DVec3::Y, 3.0 * q),
    ] {
        assert!(
            (wrap_angle(p, c, palmar, distal) - want).abs() < 1e-2,
            "{p}"
        );
    }
    let p = DVec3::new(0.2, 0.3, 0.4);
    let g = wrap_angle_gradient(p, c, palmar, distal);
    let h = 1e-7;
    for k in 0..3 {
        let mut e = DVec3::ZERO;
        e[k] = h;
        let fd = (wrap_angle(p + e, c, palmar, distal) - wrap_angle(p - e, c, palmar, distal))
            / (2.0 * h);
        assert!((fd - g[k]).abs() < 1e-6);
    }
}

/// Checks a report that should be a grasp: every contact within 0.5 mm, and no finger
/// sphere inside the object, recomputed here from the solved posture through the full model's
/// kinematics (not from the solver's rows).
fn assert_grasped(model: &Model, spec: &GraspSpec, q0: &[f64]) {
    let r = solve_grasp(model, spec, q0).expect("grasp");
    assert_eq!(r.status, GraspStatus::Grasped, "{:#?}", r.digits);
    let p = GraspProblem::new(model, spec, q0).expect("problem");
    // The spheres live on the reduced model: place them through the full model's frames of
    // the same joints at the solved posture.
    let mut data = skeleton::Data::new(model);
    skeleton::kinematics::forward_kinematics(model, &mut data, &r.q).expect("fk");
    let mut reduced_data = skeleton::Data::new(&p.model);
    let x = p.variables(&r.q);
    skeleton::kinematics::forward_kinematics(&p.model, &mut reduced_data, &x).expect("fk");
    let contacts: &[usize] = match spec.kind {
        GraspKind::Power => &[0, 1, 2, 3, 4],
        GraspKind::Pinch => &[0, 1],
        GraspKind::Tripod => &[0, 1, 2],
    };
    for (k, s) in p.spheres.iter().enumerate() {
        let in_reduced = reduced_data.world_from_joint[s.joint].transform_point3(s.center_in_joint);
        // The same joint of the full model has the same world frame at the same posture (the
        // reduced model is built from the full one's frames at the initial posture).
        let full_joint = p.full_index[s.joint];
        let in_full = data.world_from_joint[full_joint].transform_point3(s.center_in_joint);
        assert!(in_full.distance(in_reduced) < 1e-9, "sphere {k}");
        let gap = p.object.signed_distance(in_full).0 - s.radius_m;
        let is_pad = p.pads[s.digit] == k && contacts.contains(&s.digit);
        if is_pad {
            assert!(gap.abs() <= 5e-4, "digit {} pad gap {gap}", s.digit);
        } else {
            assert!(
                gap >= -1e-5,
                "sphere {k} of digit {} penetrates by {gap}",
                s.digit
            );
        }
    }
    for d in &r.digits {
        if d.contact {
            assert!(d.gap_m.abs() <= 5e-4 && d.reached, "{d:?}");
        }
    }
    assert!(r.min_clearance_m >= -1e-5);
}

#[test]
fn power_grasp_of_a_40_mm_handle_by_the_small_and_large_hands() {
    for preset in [Preset::P5F, Preset::P95M] {
        let m = body(preset);
        let spec = GraspSpec::default();
        let q0 = open_hand(&m, spec.side, &m.zero_posture()).expect("open");
        assert_grasped(&m, &spec, &q0);
    }
}

#[test]
fn a_90_mm_handle_is_too_large_for_the_small_hand() {
    let m = body(Preset::P5F);
    let spec = GraspSpec {
        object: optim::grasp::handle_across_palm(optim::grasp::Side::Right, 0.09, 0.12, 0.02),
        ..GraspSpec::default()
    };
    let q0 = open_hand(&m, spec.side, &m.zero_posture()).expect("open");
    let r = solve_grasp(&m, &spec, &q0).expect("grasp");
    assert_eq!(r.status, GraspStatus::Unreachable);
    let open: Vec<&str> = r
        .digits
        .iter()
        .filter(|d| !d.reached)
        .map(|d| d.digit.as_str())
        .collect();
    assert!(!open.is_empty());
    for d in r.digits.iter().filter(|d| !d.reached) {
        // Each finger that cannot close says by how much: its wrap falls short of the
        // closing angle by the residual.
        let want = spec.close_angle_rad.to_degrees();
        assert!(d.closure_residual > 1.0, "{d:?}");
        assert!(
            (want - d.wrap_deg - d.closure_residual).abs() < 1e-9,
            "{d:?}"
        );
    }
    // No sphere is pushed into the handle to close it.
    assert!(r.min_clearance_m >= -1e-5, "{}", r.min_clearance_m);
    // A circle of 45 mm radius needs the index to bend around more than its length allows:
    // at least the index and little fingers stay open.
    assert!(
        open.contains(&"index") && open.contains(&"little"),
        "{open:?}"
    );
}

#[test]
fn pinch_and_tripod_of_a_small_ball_oppose_the_thumb_to_the_index() {
    let m = body(Preset::P95M);
    for kind in [GraspKind::Pinch, GraspKind::Tripod] {
        let spec = GraspSpec {
            kind,
            object: GraspObject::Sphere {
                center: DVec3::new(0.0, 0.09, 0.035),
                radius: 0.01,
            },
            ..GraspSpec::default()
        };
        let q0 = open_hand(&m, spec.side, &m.zero_posture()).expect("open");
        assert_grasped(&m, &spec, &q0);
        let r = solve_grasp(&m, &spec, &q0).expect("grasp");
        // Thumb and index pads on opposite sides of the centre: their offsets from it make
        // an obtuse angle.
        let p = GraspProblem::new(&m, &spec, &q0).expect("problem");
        let mut data = skeleton::Data::new(&m);
        skeleton::kinematics::forward_kinematics(&m, &mut data, &r.q).expect("fk");
        let pad = |d: usize| {
            let s = &p.spheres[p.pads[d]];
            data.world_from_joint[p.full_index[s.joint]].transform_point3(s.center_in_joint)
        };
        let c = p.object.center();
        assert!((pad(0) - c).dot(pad(1) - c) <= 1e-9);
    }
}

#[test]
fn box_and_mesh_handles_are_grasped() {
    let m = body(Preset::P95M);
    let half = DVec3::new(0.06, 0.016, 0.016);
    // Like the default handle: 120 mm long, its radial end 20 mm radial of the palm point.
    let center = DVec3::new(0.02 - 0.06, 0.0, 0.016);
    let boxed = GraspObject::Box {
        center,
        half_extents: half,
        rotation: glam::DMat3::IDENTITY,
    };
    // The same box as a closed triangle mesh (outward counter-clockwise faces).
    let v: Vec<DVec3> = (0..8)
        .map(|i| {
            center
                + DVec3::new(
                    if i & 1 == 0 { -half.x } else { half.x },
                    if i & 2 == 0 { -half.y } else { half.y },
                    if i & 4 == 0 { -half.z } else { half.z },
                )
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let tris: Vec<[u32; 3]> = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    let mesh = GraspObject::Mesh(optim::geometry::TriMesh::new(v, tris).expect("mesh"));
    // Both shapes have the same signed distance outside.
    for p in [DVec3::new(0.0, 0.05, 0.02), DVec3::new(0.1, -0.03, 0.05)] {
        let (a, b) = (boxed.signed_distance(p).0, mesh.signed_distance(p).0);
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
    for object in [boxed, mesh] {
        let spec = GraspSpec {
            object,
            ..GraspSpec::default()
        };
        let q0 = open_hand(&m, spec.side, &m.zero_posture()).expect("open");
        assert_grasped(&m, &spec, &q0);
    }
}

#[test]
fn dip_coupled_to_pip_holds_two_thirds() {
    let m = body(Preset::P95M);
    let spec = GraspSpec {
        couple_dip: Some(optim::grasp::DIP_PIP_RATIO),
        ..GraspSpec::default()
    };
    let q0 = open_hand(&m, spec.side, &m.zero_posture()).expect("open");
    let r = solve_grasp(&m, &spec, &q0).expect("grasp");
    for f in ["index", "middle", "ring", "little"] {
        let dip = r.q[m.dof_index(&format!("r_{f}_dip_flexion")).expect("dip")];
        let pip = r.q[m.dof_index(&format!("r_{f}_pip_flexion")).expect("pip")];
        assert!((dip - 2.0 / 3.0 * pip).abs() < 1e-6, "{f}: {dip} vs {pip}");
        assert!(pip > 0.3, "{f} flexes: {pip}");
    }
}

#[test]
fn bad_specs_are_errors_not_panics() {
    let m = body(Preset::P50M);
    let q0 = m.zero_posture();
    let bad = [
        GraspSpec {
            object: GraspObject::Sphere {
                center: DVec3::ZERO,
                radius: -1.0,
            },
            ..GraspSpec::default()
        },
        GraspSpec {
            couple_dip: Some(f64::NAN),
            ..GraspSpec::default()
        },
        GraspSpec {
            tolerance_m: 0.0,
            ..GraspSpec::default()
        },
    ];
    for s in &bad {
        assert!(solve_grasp(&m, s, &q0).is_err());
    }
    assert!(solve_grasp(&m, &GraspSpec::default(), &q0[..10]).is_err());
    // A model without hands.
    let arm = skeleton::sample_models::planar_arm(3, 0.3, 1.0);
    assert!(solve_grasp(&arm, &GraspSpec::default(), &arm.zero_posture()).is_err());
}

#[test]
fn with_the_wrist_free_the_palm_comes_to_a_handle_placed_off_it() {
    let m = body(Preset::P95M);
    let base = GraspSpec::default();
    let q0 = open_hand(&m, base.side, &m.zero_posture()).expect("open");
    // The default handle in the world, moved 8 mm out of the palm: the hand alone cannot
    // touch it with the palm; the wrist and forearm can.
    let palm = optim::grasp::PalmFrame::at(&m, base.side, &q0).expect("palm");
    let off = glam::DAffine3::from_translation(palm.palmar * 0.008) * palm.world_from_palm();
    let spec = GraspSpec {
        object: base.object.transformed(&off),
        frame: optim::grasp::ObjectFrame::World,
        mobility: optim::grasp::Mobility::Wrist,
        ..base
    };
    let r = solve_grasp(&m, &spec, &q0).expect("grasp");
    assert_eq!(r.status, GraspStatus::Grasped, "{:#?}", r.digits);
    assert!(r.palm_gap_m.abs() <= 5e-4, "palm gap {}", r.palm_gap_m);
    assert_eq!(r.angles_deg.len(), 28);
    let moved = [
        "r_forearm_pronation",
        "r_wrist_flexion",
        "r_wrist_radial_deviation",
    ]
    .iter()
    .map(|n| (r.q[m.dof_index(n).expect("dof")] - q0[m.dof_index(n).expect("dof")]).abs())
    .fold(0.0, f64::max);
    assert!(moved > 1e-3, "the wrist moved {moved}");
}

#[test]
fn sides_read_and_write_the_scene_files_names() {
    use optim::grasp::Side;
    for (side, json) in [(Side::Left, "\"left\""), (Side::Right, "\"right\"")] {
        assert_eq!(serde_json::to_string(&side).expect("writes"), json);
        assert_eq!(serde_json::from_str::<Side>(json).expect("reads"), side);
        assert_eq!(side.prefix(), &json[1..2]);
    }
    assert!(serde_json::from_str::<Side>("\"Left\"").is_err());
    assert_eq!(Side::default(), Side::Right);
}
