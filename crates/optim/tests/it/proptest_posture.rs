//! Property test: a posture solve never gives NaN and always respects the joint ranges,
//! whatever the targets, reachable or not.

use std::sync::{Arc, OnceLock};

use glam::DVec3;
use optim::ik::solve_posture;
use optim::posture::{PointRef, PostureConstraint, PostureProblem, Priority};
use optim::sqp::{SqpOptions, SqpStatus};
use proptest::prelude::*;
use skeleton::kinematics::{body_point_in_world, forward_kinematics};
use skeleton::sample_models::human_p50m;
use skeleton::{Data, Model};

fn model() -> &'static Arc<Model> {
    static MODEL: OnceLock<Arc<Model>> = OnceLock::new();
    MODEL.get_or_init(|| Arc::new(human_p50m()))
}

fn target(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn posture_solves_stay_finite_and_within_ranges(
        right in (-2.0f64..2.0, -2.0f64..2.0, -0.5f64..3.0),
        left in prop::option::of((-2.0f64..2.0, -2.0f64..2.0, -0.5f64..3.0)),
        heels_hard in any::<bool>(),
        self_collision in any::<bool>(),
    ) {
        let model = model();
        let m = &**model;
        let mut d = Data::new(m);
        forward_kinematics(m, &mut d, &m.neutral).expect("fk");
        let mut p = PostureProblem::new(model.clone());
        for heel in ["l_heel", "r_heel"] {
            p.constraints.push(PostureConstraint::Target {
                point: PointRef::named(m, heel).expect("point"),
                target: body_point_in_world(m, &d, m.point_index(heel).expect("point")),
                priority: if heels_hard { Priority::Hard } else { Priority::Soft },
            });
        }
        p.constraints.push(PostureConstraint::Target {
            point: PointRef::named(m, "r_palm").expect("point"),
            target: target(right.0, right.1, right.2),
            priority: Priority::Soft,
        });
        if let Some(l) = left {
            p.constraints.push(PostureConstraint::Target {
                point: PointRef::named(m, "l_palm").expect("point"),
                target: target(l.0, l.1, l.2),
                priority: Priority::Soft,
            });
        }
        p.options.self_collision = self_collision;
        let (sol, _) = solve_posture(p, &m.neutral, SqpOptions::default());
        let r = &sol.report;
        prop_assert!(
            !matches!(r.status, SqpStatus::InvalidInput | SqpStatus::NumericalFailure),
            "{:?}", r
        );
        prop_assert!(r.objective.is_finite() && r.max_violation.is_finite(), "{:?}", r);
        for i in 0..m.nv() {
            prop_assert!(sol.q[i].is_finite(), "{} is {}", m.dof_names[i], sol.q[i]);
            prop_assert!(
                sol.q[i] >= m.lower[i] && sol.q[i] <= m.upper[i],
                "{} = {} outside [{}, {}]", m.dof_names[i], sol.q[i], m.lower[i], m.upper[i]
            );
        }
        for c in &sol.residuals {
            prop_assert!(c.residual.is_finite(), "{:?}", c);
        }
        let mult = &sol.multipliers;
        prop_assert!(mult.eq.iter().chain(&mult.ineq).chain(&mult.lower).chain(&mult.upper)
            .all(|v| v.is_finite()));
    }
}
