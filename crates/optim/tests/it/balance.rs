//! The balance constraint ([`optim::posture::Balance`]): its centre of pressure against the
//! definition, its Jacobian against central differences, and the solves that use it.

use std::sync::Arc;

use glam::{DVec2, DVec3};
use optim::ik::solve_posture;
use optim::posture::{
    BALANCE_MARGIN_M, Balance, PointRef, PostureConstraint, PostureProblem, RowOwner,
};
use optim::sqp::{SqpOptions, SqpStatus};
use skeleton::com::center_of_mass;
use skeleton::kinematics::forward_kinematics;
use skeleton::sample_models::{Lcg, human_p50m};
use skeleton::{Data, GRAVITY, GRAVITY_MPS2, Model};

/// The heels and balls of both feet.
fn feet(model: &Model) -> Vec<PointRef> {
    ["l_heel", "l_ball", "r_heel", "r_ball"]
        .iter()
        .map(|n| PointRef::named(model, n).expect("point"))
        .collect()
}

/// Forward kinematics at `q`.
fn fk(model: &Model, q: &[f64]) -> Data {
    let mut d = Data::new(model);
    forward_kinematics(model, &mut d, q).expect("fk");
    d
}

fn at(d: &Data, p: &PointRef) -> DVec3 {
    d.world_from_joint[p.joint].transform_point3(p.point_in_joint)
}

fn palm(model: &Model, side: &str) -> PointRef {
    PointRef::named(model, &format!("{side}_palm")).expect("palm")
}

/// A standing problem: both heels pinned where they stand at neutral, the balance on the feet
/// with `loads`, and optionally both palms at targets.
fn standing(
    model: &Arc<Model>,
    loads: Vec<(PointRef, DVec3)>,
    hands: Option<f64>,
) -> PostureProblem {
    let m = &**model;
    let mut p = PostureProblem::new(model.clone());
    let d = fk(m, &m.neutral);
    let f = feet(m);
    for k in [0, 2] {
        p.constraints
            .push(PostureConstraint::pin(f[k], at(&d, &f[k])));
    }
    if let Some(ahead) = hands {
        for (side, y) in [("l", 0.15), ("r", -0.15)] {
            p.constraints.push(PostureConstraint::pin(
                palm(m, side),
                DVec3::new(ahead, y, 0.9),
            ));
        }
    }
    p.balance = Balance::on_supports(&d, &f, BALANCE_MARGIN_M, loads);
    assert!(p.balance.is_some());
    for i in 0..m.nv() {
        if optim::scene::dof_in_group(m, i, "hands") {
            p.frozen[i] = true;
            p.frozen_values[i] = m.neutral[i];
        }
    }
    p
}

fn random_posture(m: &Model, seed: u64) -> Vec<f64> {
    let mut rng = Lcg::new(seed);
    (0..m.nv())
        .map(|i| {
            let r = m.upper[i] - m.lower[i];
            rng.range(m.lower[i] + 0.05 * r, m.upper[i] - 0.05 * r)
                .clamp(-1.0, 1.0)
                * 0.4
        })
        .collect()
}

/// The balance rows: `(values, row-major Jacobian)` at `q`.
fn balance_rows(p: &mut PostureProblem, q: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (n, me, mi) = (p.n(), p.m_eq(), p.m_ineq());
    let (mut f, mut g) = (0.0, vec![0.0; n]);
    let (mut ce, mut je) = (vec![0.0; me], vec![0.0; me * n]);
    let (mut ci, mut ji) = (vec![0.0; mi], vec![0.0; mi * n]);
    p.prepare(q).expect("prepare");
    p.evaluate(q, true, &mut f, &mut g, &mut ce, &mut je, &mut ci, &mut ji)
        .expect("evaluate");
    let rows: Vec<usize> = p
        .row_owners()
        .1
        .iter()
        .enumerate()
        .filter(|(_, o)| matches!(o, RowOwner::Balance(_)))
        .map(|(k, _)| k)
        .collect();
    let values = rows.iter().map(|&k| ci[k]).collect();
    let jac = rows
        .iter()
        .flat_map(|&k| ji[k * n..(k + 1) * n].to_vec())
        .collect();
    (values, jac)
}

#[test]
fn support_polygon_is_the_shrunk_hull_of_the_feet() {
    let m = human_p50m();
    let d = fk(&m, &m.neutral);
    let f = feet(&m);
    let b = Balance::on_supports(&d, &f, 0.01, Vec::new()).expect("balance");
    // Four points in general position: all four on the hull, counter-clockwise (positive
    // area), and each support point exactly the margin outside the shrunk polygon.
    assert_eq!(b.rows(), 4);
    let xy: Vec<DVec2> = b.hull.iter().map(|p| at(&d, p).truncate()).collect();
    let area: f64 = (0..4).map(|k| xy[k].perp_dot(xy[(k + 1) % 4])).sum::<f64>() * 0.5;
    assert!(area > 0.01, "{area}");
    for p in &xy {
        assert!(
            (b.margin(&d, *p) + 0.01).abs() < 1e-12,
            "{}",
            b.margin(&d, *p)
        );
    }
    // The centroid of the feet is inside; a point 1 m ahead is not.
    let c = xy.iter().sum::<DVec2>() / 4.0;
    assert!(b.margin(&d, c) > 0.0);
    assert!(b.margin(&d, c + DVec2::X) < -0.5);
    // A point inside the hull, and a repeated one, add no edge.
    let mut more = f.clone();
    more.push(PointRef::on_segment(&m, "pelvis", DVec3::ZERO).expect("pelvis"));
    more.push(f[0]);
    let b2 = Balance::on_supports(&d, &more, 0.01, Vec::new()).expect("balance");
    assert_eq!(b2.rows(), 4);
    // No polygon from points on a line (one foot), or from too few points.
    assert!(Balance::on_supports(&d, &f[..2], 0.01, Vec::new()).is_none());
    let line = [f[0], f[1], f[0]];
    assert!(Balance::on_supports(&d, &line, 0.01, Vec::new()).is_none());
    assert!(Balance::on_supports(&d, &f, f64::NAN, Vec::new()).is_none());
}

#[test]
fn centre_of_pressure_is_the_weighted_mean_and_moment_balance() {
    let model = human_p50m();
    let m = &model;
    let q = random_posture(m, 3);
    let d = fk(m, &q);
    let f = feet(m);
    let at = |p: &PointRef| at(&d, p);
    let (r, l) = (palm(m, "r"), palm(m, "l"));
    let d0 = fk(m, &m.neutral);
    // Weight only: the centre of mass.
    let b = Balance::on_supports(&d0, &f, 0.0, Vec::new()).expect("balance");
    let com = center_of_mass(m, &d);
    let cop = b.centre_of_pressure(m, &d).expect("cop");
    assert!((cop - com.truncate()).length() < 1e-12);
    // Vertical loads: (M g c + sum F_k p_k) / (M g + sum F_k).
    let loads = vec![(r, GRAVITY * 6.0), (l, GRAVITY * 4.0)];
    let b = Balance::on_supports(&d0, &f, 0.0, loads).expect("balance");
    let wb = m.total_mass_kg() * GRAVITY_MPS2;
    let (fr, fl) = (6.0 * GRAVITY_MPS2, 4.0 * GRAVITY_MPS2);
    let expect =
        (com.truncate() * wb + at(&r).truncate() * fr + at(&l).truncate() * fl) / (wb + fr + fl);
    let cop = b.centre_of_pressure(m, &d).expect("cop");
    assert!((cop - expect).length() < 1e-12);
    // A general load: the floor's reaction at the centre of pressure (minus the sum of the
    // applied forces) leaves no horizontal moment about it.
    let push = DVec3::new(40.0, -15.0, -30.0);
    let b = Balance::on_supports(&d0, &f, 0.0, vec![(r, push)]).expect("balance");
    let cop = b.centre_of_pressure(m, &d).expect("cop");
    let p = cop.extend(b.floor_z);
    let forces = [(com, -DVec3::Z * wb), (at(&r), push)];
    let moment: DVec3 = forces.iter().map(|(x, f)| (*x - p).cross(*f)).sum();
    assert!(moment.x.abs() < 1e-9 && moment.y.abs() < 1e-9, "{moment}");
    // A load lifting the body by more than its weight leaves no centre of pressure.
    let lift = DVec3::Z * (2.0 * wb);
    let b = Balance::on_supports(&d0, &f, 0.0, vec![(r, lift)]).expect("balance");
    assert!(b.centre_of_pressure(m, &d).is_none());
}

#[test]
fn balance_jacobian_matches_central_differences() {
    let model = Arc::new(human_p50m());
    let m = &*model;
    let loads = vec![
        (palm(m, "r"), DVec3::new(25.0, 10.0, -60.0)),
        (palm(m, "l"), GRAVITY * 5.0),
    ];
    let mut p = standing(&model, loads, None);
    for seed in [1, 2] {
        let q = random_posture(m, seed);
        let (c0, jac) = balance_rows(&mut p, &q);
        let n = q.len();
        assert_eq!(c0.len(), 4);
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        for j in 0..n {
            let mut qp = q.clone();
            let mut qm = q.clone();
            qp[j] += h;
            qm[j] -= h;
            let (cp, _) = balance_rows(&mut p, &qp);
            let (cm, _) = balance_rows(&mut p, &qm);
            for r in 0..c0.len() {
                let fd = (cp[r] - cm[r]) / (2.0 * h);
                worst = worst.max((fd - jac[r * n + j]).abs());
            }
        }
        assert!(worst < 1e-7, "seed {seed}: largest difference {worst}");
        // Not trivially zero.
        assert!(jac.iter().any(|v| v.abs() > 1e-2));
    }
}

#[test]
fn balance_is_inactive_for_a_balanced_posture() {
    // Standing with the heels pinned and nothing held already balances: the solution with the
    // balance rows is the one without.
    let model = Arc::new(human_p50m());
    let with = standing(&model, Vec::new(), None);
    let mut without = with.clone();
    without.balance = None;
    let q0 = model.neutral.clone();
    let (a, pa) = solve_posture(with, &q0, SqpOptions::default());
    let (b, _) = solve_posture(without, &q0, SqpOptions::default());
    assert_eq!(a.report.status, SqpStatus::Converged, "{:?}", a.report);
    assert_eq!(b.report.status, SqpStatus::Converged, "{:?}", b.report);
    // The root DOF carry no objective weight, so with the heels pinned the optimum is a
    // family of postures (the pelvis sliding over the pinned legs at equal cost): compare the
    // objective, and check that no balance row holds the solution (zero multipliers).
    let (fa, fb) = (a.report.objective, b.report.objective);
    assert!((fa - fb).abs() <= 1e-9 * fb.abs().max(1.0), "{fa} vs {fb}");
    let owners = pa.row_owners().1;
    for (k, o) in owners.iter().enumerate() {
        if matches!(o, RowOwner::Balance(_)) {
            let l = a.multipliers.ineq[k];
            assert!(l.abs() < 1e-9, "balance row {k} multiplier {l}");
        }
    }
    let bal = pa.balance.as_ref().expect("balance");
    let cop = bal.centre_of_pressure(&model, &pa.data).expect("cop");
    assert!(
        bal.margin(&pa.data, cop) > 1e-3,
        "{}",
        bal.margin(&pa.data, cop)
    );
}

#[test]
fn a_load_held_ahead_is_balanced() {
    // 12 kg held 45 cm ahead at 0.9 m: without the rows the centre of pressure leaves the
    // feet, with them it stays inside the shrunk polygon.
    let model = Arc::new(human_p50m());
    let m = &*model;
    let loads = vec![(palm(m, "r"), GRAVITY * 6.0), (palm(m, "l"), GRAVITY * 6.0)];
    let with = standing(&model, loads, Some(0.45));
    let mut without = with.clone();
    without.balance = None;
    let q0 = model.neutral.clone();
    let (_, pb) = solve_posture(without, &q0, SqpOptions::default());
    let bal = with.balance.clone().expect("balance");
    let (a, pa) = solve_posture(with, &q0, SqpOptions::default());
    assert_eq!(a.report.status, SqpStatus::Converged, "{:?}", a.report);
    let margin =
        |p: &PostureProblem| bal.margin(&p.data, bal.centre_of_pressure(m, &p.data).expect("cop"));
    assert!(margin(&pb) < 0.0, "unconstrained margin {}", margin(&pb));
    assert!(margin(&pa) > -1e-6, "balanced margin {}", margin(&pa));
}

#[test]
fn an_impossible_balance_reports_a_status() {
    // 100 kg held 80 cm ahead: the centre of pressure cannot reach the feet whatever the body
    // does; the solver reports the violation instead of panicking.
    let model = Arc::new(human_p50m());
    let m = &*model;
    let loads = vec![
        (palm(m, "r"), GRAVITY * 50.0),
        (palm(m, "l"), GRAVITY * 50.0),
    ];
    let p = standing(&model, loads, Some(0.8));
    let bal = p.balance.clone().expect("balance");
    let (s, pr) = solve_posture(p, &model.neutral, SqpOptions::default());
    let margin = bal.margin(&pr.data, bal.centre_of_pressure(m, &pr.data).expect("cop"));
    assert!(margin < -0.01, "margin {margin}");
    assert!(s.q.iter().all(|v| v.is_finite()));
    assert!(
        s.report.status != SqpStatus::Converged || s.report.max_violation > 1e-3,
        "{:?}",
        s.report
    );
}
