//! Performance measures: analytic gradients against central differences, and their behaviour.

use glam::DVec3;
use optim::measures::{
    EyeRange, Gaze, VisionScratch, delta_potential_energy, discomfort, joint_displacement,
    limit_penalty, limit_penalty_d2, separable_curvature, vision,
};
use skeleton::com::potential_energy;
use skeleton::kinematics::forward_kinematics;
use skeleton::sample_models::{Lcg, human_p50m};
use skeleton::{Data, Model};

fn posture(m: &Model, rng: &mut Lcg) -> Vec<f64> {
    (0..m.nv())
        .map(|i| {
            let r = m.upper[i] - m.lower[i];
            rng.range(m.lower[i] + 0.02 * r, m.upper[i] - 0.02 * r)
                .clamp(-2.0, 2.0)
        })
        .collect()
}

/// Random DOF weights in [0.5, 2], zero for the six root DOF.
fn dof_weights(m: &Model, rng: &mut Lcg) -> Vec<f64> {
    (0..m.nv())
        .map(|i| if i < 6 { 0.0 } else { rng.range(0.5, 2.0) })
        .collect()
}

/// Checks `grad` against central differences of `f` at `q` for every DOF.
fn check_gradient(name: &str, q: &[f64], grad: &[f64], mut f: impl FnMut(&[f64]) -> f64, tol: f64) {
    let h = 1e-6;
    for j in 0..q.len() {
        let mut qp = q.to_vec();
        qp[j] += h;
        let fp = f(&qp);
        qp[j] -= 2.0 * h;
        let fm = f(&qp);
        let fd = (fp - fm) / (2.0 * h);
        assert!(
            (fd - grad[j]).abs() <= tol * (1.0 + fd.abs()),
            "{name} dof {j}: fd {fd} vs analytic {}",
            grad[j]
        );
    }
}

#[test]
fn limit_penalty_shape() {
    let (at_limit, _) = limit_penalty(0.0);
    assert!((at_limit - 1.0).abs() < 1e-5);
    assert!(limit_penalty(0.1).0 < 0.01);
    assert!(limit_penalty(0.5).0 < 1e-20);
    let h = 1e-7;
    for x in [0.0, 0.03, 0.08, 0.2] {
        let fd = (limit_penalty(x + h).0 - limit_penalty(x - h).0) / (2.0 * h);
        assert!((fd - limit_penalty(x).1).abs() < 1e-5 * (1.0 + fd.abs()));
    }
}

#[test]
fn limit_penalty_second_derivative_equals_central_differences() {
    let h = 1e-6;
    for x in [0.0, 0.01, 0.03, 0.05, 0.08, 0.12, 0.2, 0.3, 0.96, 1.0] {
        let (q, d1, d2) = limit_penalty_d2(x);
        let (q0, d10) = limit_penalty(x);
        assert!(
            (q - q0).abs() <= 1e-12 && (d1 - d10).abs() <= 1e-10,
            "x {x}"
        );
        let fd = (limit_penalty(x + h).1 - limit_penalty(x - h).1) / (2.0 * h);
        assert!(
            (fd - d2).abs() <= 1e-5 * (1.0 + fd.abs()),
            "x {x}: fd {fd} vs {d2}"
        );
    }
    // Concave at the limit, where the penalty has its flat maximum; steeply convex a
    // twentieth of the range inside.
    assert!(limit_penalty_d2(0.0).2 < -1e3);
    assert!(limit_penalty_d2(0.05).2 > 500.0);
}

#[test]
fn separable_curvature_is_the_convex_part_of_the_diagonal_hessian() {
    let m = human_p50m();
    let mut rng = Lcg::new(3);
    let w = dof_weights(&m, &mut rng);
    let (sj, sd) = (0.7, 1.3);
    // The joint displacement's curvature is 2 w / R^2 everywhere; the discomfort's by
    // differences of its gradient, which is checked against its values above.
    let grad = |q: &[f64]| {
        let mut g = vec![0.0; q.len()];
        discomfort(&m, q, &w, sd, &mut g);
        g
    };
    let mut q = posture(&m, &mut rng);
    // Some joints inside their walls.
    for i in (6..m.nv()).step_by(5) {
        let r = m.upper[i] - m.lower[i];
        q[i] = m.lower[i] + rng.range(0.02, 0.12) * r;
    }
    let mut diag = vec![0.0; m.nv()];
    separable_curvature(&m, &q, &w, sj, &w, sd, &mut diag);
    let mut walls = 0;
    for i in 0..m.nv() {
        let h = 1e-6 * (m.upper[i] - m.lower[i]).max(1e-3);
        let mut qp = q.clone();
        qp[i] += h;
        let gp = grad(&qp)[i];
        qp[i] -= 2.0 * h;
        let gm = grad(&qp)[i];
        let fd = (gp - gm) / (2.0 * h);
        let r = m.upper[i] - m.lower[i];
        let jd = if r > 0.0 {
            2.0 * sj * w[i] / (r * r)
        } else {
            0.0
        };
        assert!(
            (jd + fd.max(0.0) - diag[i]).abs() <= 1e-4 * (1.0 + fd.abs()),
            "dof {i}: fd {fd} + {jd} vs {}",
            diag[i]
        );
        if diag[i] > 10.0 {
            walls += 1;
        }
    }
    assert!(walls >= 5, "{walls} joints in their walls");
}

#[test]
fn displacement_and_discomfort_gradients() {
    let m = human_p50m();
    let mut rng = Lcg::new(1);
    let w = dof_weights(&m, &mut rng);
    for _ in 0..3 {
        let mut q = posture(&m, &mut rng);
        // Put a few joints near their limits, where the discomfort penalty is steep.
        for i in [10, 30, 50] {
            q[i] = m.upper[i] - 0.03 * (m.upper[i] - m.lower[i]);
        }
        let mut g = vec![0.0; m.nv()];
        joint_displacement(&m, &q, &w, 1.0, &mut g);
        check_gradient(
            "displacement",
            &q,
            &g,
            |x| joint_displacement(&m, x, &w, 0.0, &mut vec![0.0; m.nv()]),
            1e-6,
        );
        let mut g = vec![0.0; m.nv()];
        discomfort(&m, &q, &w, 1.0, &mut g);
        check_gradient(
            "discomfort",
            &q,
            &g,
            |x| discomfort(&m, x, &w, 0.0, &mut vec![0.0; m.nv()]),
            1e-5,
        );
    }
    // Discomfort is lowest at neutral and rises towards a limit.
    let neutral = m.neutral.clone();
    let mut g = vec![0.0; m.nv()];
    let d0 = discomfort(&m, &neutral, &w, 0.0, &mut g);
    let i = m.dof_index("r_elbow_flexion").expect("dof");
    let mut near = neutral.clone();
    near[i] = m.upper[i] - 0.01;
    assert!(discomfort(&m, &near, &w, 0.0, &mut g) > d0 + 0.5);
}

#[test]
fn potential_energy_gradient_accumulates() {
    let m = human_p50m();
    let mut d = Data::new(&m);
    let mut rng = Lcg::new(2);
    let q = posture(&m, &mut rng);
    forward_kinematics(&m, &mut d, &m.neutral).expect("fk");
    let v0 = potential_energy(&m, &d);
    forward_kinematics(&m, &mut d, &q).expect("fk");
    let mut g = vec![1.0; m.nv()];
    let mut tmp = vec![0.0; m.nv()];
    let dv = delta_potential_energy(&m, &mut d, v0, 2.0, &mut tmp, &mut g);
    assert!((dv - (potential_energy(&m, &d) - v0)).abs() < 1e-9);
    let mut dd = Data::new(&m);
    let g2: Vec<f64> = g.iter().map(|x| (x - 1.0) / 2.0).collect();
    check_gradient(
        "delta PE",
        &q,
        &g2,
        |x| {
            forward_kinematics(&m, &mut dd, x).expect("fk");
            potential_energy(&m, &dd)
        },
        1e-6,
    );
}

#[test]
fn vision_gradient_and_acuity() {
    let m = human_p50m();
    let gaze = Gaze::of_body(&m).expect("the body has eyes");
    let mut d = Data::new(&m);
    let mut scratch = VisionScratch::new(m.nv());
    let mut rng = Lcg::new(3);
    let target = DVec3::new(0.8, 0.6, 1.2);
    // The eyes fixed in the head (the paper's measure) and turning within their range; the
    // random postures put the target inside and outside that range.
    let fixed = Gaze {
        eyes: EyeRange::FIXED,
        ..gaze
    };
    for gaze in [fixed, gaze, gaze, gaze] {
        let q = posture(&m, &mut rng);
        forward_kinematics(&m, &mut d, &q).expect("fk");
        let mut g = vec![0.0; m.nv()];
        let v = vision(&m, &d, &gaze, target, 0.5, 1.0, &mut scratch, &mut g);
        assert!(v.acuity > 0.0 && v.acuity <= 1.0);
        let mut dd = Data::new(&m);
        let mut s2 = VisionScratch::new(m.nv());
        check_gradient(
            "vision",
            &q,
            &g,
            |x| {
                forward_kinematics(&m, &mut dd, x).expect("fk");
                vision(
                    &m,
                    &dd,
                    &gaze,
                    target,
                    0.5,
                    0.0,
                    &mut s2,
                    &mut vec![0.0; m.nv()],
                )
                .objective
            },
            1e-5,
        );
    }
    // Standing straight and looking at a point straight ahead: full acuity, no tilt.
    forward_kinematics(&m, &mut d, &m.zero_posture()).expect("fk");
    let eyes = d.world_from_joint[gaze.head_joint].transform_point3(gaze.eye_in_head);
    let mut g = vec![0.0; m.nv()];
    let ahead = vision(
        &m,
        &d,
        &gaze,
        eyes + DVec3::X * 2.0,
        0.5,
        1.0,
        &mut scratch,
        &mut g,
    );
    assert!((ahead.acuity - 1.0).abs() < 1e-12 && ahead.head_tilt.abs() < 1e-12);
    // A target to the left: turning the head left (positive axial rotation) raises acuity.
    let left = eyes + DVec3::new(1.0, 1.0, 0.0);
    let a0 = vision(&m, &d, &gaze, left, 0.0, 1.0, &mut scratch, &mut g).acuity;
    let mut q = m.zero_posture();
    q[m.dof_index("neck_axial_rotation").expect("dof")] = 0.4;
    forward_kinematics(&m, &mut d, &q).expect("fk");
    let a1 = vision(&m, &d, &gaze, left, 0.0, 1.0, &mut scratch, &mut g).acuity;
    assert!(a1 > a0, "{a0} -> {a1}");
}

#[test]
fn the_eyes_take_the_gaze_within_their_range_before_the_head() {
    let m = human_p50m();
    let gaze = Gaze::of_body(&m).expect("eyes");
    let fixed = Gaze {
        eyes: EyeRange::FIXED,
        ..gaze
    };
    let mut d = Data::new(&m);
    let mut scratch = VisionScratch::new(m.nv());
    let mut g = vec![0.0; m.nv()];
    forward_kinematics(&m, &mut d, &m.zero_posture()).expect("fk");
    let head = d.world_from_joint[gaze.head_joint];
    let eyes = head.transform_point3(gaze.eye_in_head);
    // A target 25 degrees below the line of sight and 20 to the right: within the eyes'
    // range, full acuity with the eyes on it; the fixed eyes see it at about 32 degrees.
    let (down, right) = (25f64.to_radians(), 20f64.to_radians());
    let dir = DVec3::new(
        down.cos() * right.cos(),
        -down.cos() * right.sin(),
        -down.sin(),
    );
    let t = eyes + dir * 0.7;
    let with = vision(&m, &d, &gaze, t, 0.0, 1.0, &mut scratch, &mut g);
    let without = vision(&m, &d, &fixed, t, 0.0, 1.0, &mut scratch, &mut g);
    assert!((with.acuity - 1.0).abs() < 1e-12, "{with:?}");
    assert!(with.angle_rad < 1e-9);
    assert!((with.eye_pitch_rad + down).abs() < 1e-9, "{with:?}");
    assert!((with.eye_yaw_rad + right).abs() < 1e-9, "{with:?}");
    assert!(
        without.acuity < 0.99 && without.angle_rad > 0.5,
        "{without:?}"
    );
    // The eyes' line of sight points at the target.
    let sight = gaze.eye_sight(&head, with.eye_yaw_rad, with.eye_pitch_rad);
    assert!((sight - dir).length() < 1e-9, "{sight} vs {dir}");
    // Beyond the range the eyes stop at its edge and the rest is off their line of sight:
    // 60 degrees down leaves 60 - 40.6 - 1.5.
    let steep = 60f64.to_radians();
    let t = eyes + DVec3::new(steep.cos(), 0.0, -steep.sin());
    let v = vision(&m, &d, &gaze, t, 0.0, 1.0, &mut scratch, &mut g);
    // (The edge is eased over 3 degrees: well past it the eyes turn 1.5 degrees beyond it.)
    let ease = 1.5f64.to_radians();
    let edge = EyeRange::PUBLISHED.down_rad + ease;
    assert!((v.eye_pitch_rad + edge).abs() < 1e-9, "{v:?}");
    assert!((v.angle_rad - (steep - edge)).abs() < 1e-9, "{v:?}");
}
