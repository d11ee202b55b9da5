//! The posture problem's objective and constraint Jacobians against central differences.

use std::sync::Arc;

use glam::{DMat3, DVec3};
use optim::geometry::Obstacle;
use optim::posture::{PlaneSide, PointRef, PostureConstraint, PostureProblem, Priority, RowOwner};
use skeleton::sample_models::{Lcg, human_p50m};

struct Eval {
    f: f64,
    grad: Vec<f64>,
    ce: Vec<f64>,
    je: Vec<f64>,
    ci: Vec<f64>,
    ji: Vec<f64>,
}

fn eval(p: &mut PostureProblem, q: &[f64], derivatives: bool) -> Eval {
    let (n, me, mi) = (p.n(), p.m_eq(), p.m_ineq());
    let mut e = Eval {
        f: 0.0,
        grad: vec![0.0; n],
        ce: vec![0.0; me],
        je: vec![0.0; me * n],
        ci: vec![0.0; mi],
        ji: vec![0.0; mi * n],
    };
    p.evaluate(
        q,
        derivatives,
        &mut e.f,
        &mut e.grad,
        &mut e.ce,
        &mut e.je,
        &mut e.ci,
        &mut e.ji,
    )
    .expect("evaluate");
    e
}

#[test]
fn derivatives_match_central_differences() {
    let model = Arc::new(human_p50m());
    let mut p = PostureProblem::new(model.clone());
    let m = &*model;
    p.constraints = vec![
        PostureConstraint::Target {
            point: PointRef::named(m, "r_palm").expect("p"),
            target: DVec3::new(0.4, -0.3, 1.1),
            priority: Priority::Soft,
        },
        PostureConstraint::Target {
            point: PointRef::named(m, "l_heel").expect("p"),
            target: DVec3::new(0.0, 0.1, 0.0),
            priority: Priority::Hard,
        },
        PostureConstraint::Plane {
            point: PointRef::named(m, "l_elbow").expect("p"),
            normal: DVec3::Z,
            offset: 0.7,
            side: PlaneSide::On,
        },
        PostureConstraint::Plane {
            point: PointRef::named(m, "r_knee").expect("p"),
            normal: DVec3::X,
            offset: -0.2,
            side: PlaneSide::Above,
        },
        PostureConstraint::Axis {
            joint: m.segments[m.segment_index("r_hand").expect("s")].joint,
            axis_in_joint: DVec3::X,
            direction: DVec3::new(0.0, 0.0, -1.0),
        },
    ];
    p.obstacles = vec![
        Obstacle::Box {
            center: DVec3::new(0.25, 0.0, 0.7),
            half_extents: DVec3::new(0.2, 0.5, 0.02),
            rotation: DMat3::IDENTITY,
        },
        Obstacle::Sphere {
            center: DVec3::new(0.2, -0.25, 0.9),
            radius: 0.1,
        },
    ];
    p.options.collision_margin_m = 0.5;
    p.look_at = Some(DVec3::new(1.0, 0.5, 1.0));
    p.weights.vision = 1.0;
    p.weights.potential_energy = 1.0;
    let mut rng = Lcg::new(8);
    let q: Vec<f64> = (0..m.nv())
        .map(|i| {
            let r = m.upper[i] - m.lower[i];
            rng.range(m.lower[i] + 0.05 * r, m.upper[i] - 0.05 * r)
                .clamp(-1.0, 1.0)
                * 0.5
        })
        .collect();
    p.prepare(&q).expect("prepare");
    let (owners_eq, owners_ineq) = p.row_owners();
    assert_eq!(owners_eq.len(), p.m_eq());
    assert!(
        owners_ineq
            .iter()
            .any(|o| matches!(o, RowOwner::SelfCollision(..)))
    );
    assert!(
        owners_ineq
            .iter()
            .any(|o| matches!(o, RowOwner::Obstacle(..)))
    );
    let e = eval(&mut p, &q, true);
    let n = p.n();
    let h = 1e-6;
    for j in 0..n {
        let mut qp = q.clone();
        qp[j] += h;
        let ep = eval(&mut p, &qp, false);
        qp[j] -= 2.0 * h;
        let em = eval(&mut p, &qp, false);
        let fd = (ep.f - em.f) / (2.0 * h);
        assert!(
            (fd - e.grad[j]).abs() < 1e-5 * (1.0 + fd.abs()),
            "objective dof {j}: {fd} vs {}",
            e.grad[j]
        );
        for r in 0..e.ce.len() {
            let fd = (ep.ce[r] - em.ce[r]) / (2.0 * h);
            assert!(
                (fd - e.je[r * n + j]).abs() < 1e-6,
                "eq row {r} dof {j}: {fd} vs {}",
                e.je[r * n + j]
            );
        }
        for r in 0..e.ci.len() {
            let fd = (ep.ci[r] - em.ci[r]) / (2.0 * h);
            assert!(
                (fd - e.ji[r * n + j]).abs() < 1e-5 * (1.0 + fd.abs()),
                "ineq row {r} dof {j}: {fd} vs {}",
                e.ji[r * n + j]
            );
        }
    }
}
