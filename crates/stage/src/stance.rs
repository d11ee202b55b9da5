//! How the body stands: the one rule for which feet carry it, the rows that keep those feet on
//! the floor, the balance over them, and their contact points for the static torques.
//!
//! # The rule
//!
//! A foot stands on the floor when its heel is pinned (a hard target on `l_heel` or `r_heel`:
//! a scene's `{"point": "l_heel", "pin": true}`, or the app's pinned foot). The floor under it
//! is the horizontal plane through the heel's target. Such a foot
//! - keeps its heel on the target (the pin itself);
//! - with [`StanceSettings::feet_flat`] (the default) keeps its sole flat on the floor: the
//!   sole points under the first and fifth metatarsal heads (`*_ball_medial`,
//!   `*_ball_lateral`) on the floor, and the ball of the foot on the vertical plane through the
//!   heel along the foot's heading (it does not turn about the heel); without it, those sole
//!   points stay on or above the floor;
//! - keeps its toe tip on or above the floor;
//! - keeps the other foot, when that one does not stand, on or above the floor too (its heel,
//!   sole points and toe tip; the floor of the lowest standing heel);
//! - carries the body in the static torques: the heel and the two sole points are the
//!   supports of [`skeleton::support`].
//!
//! With [`StanceSettings::balance`] (on by default when a foot stands), the centre of pressure
//! of the body weight and the loads stays inside the convex hull of the standing feet's contact
//! points, shrunk by [`optim::posture::BALANCE_MARGIN_M`] ([`optim::posture::Balance`]), and the
//! upper back (`c7`) neither leans back behind the heels by more than standing plus
//! [`BACK_MARGIN_M`] nor leaves the feet's width sideways. The centre of pressure bounds only
//! the weighted mean of the body and the loads; since the root DOF cost nothing, the optimum
//! would otherwise lean the trunk back or sideways with the hips shifted the other way at equal
//! balance.

use glam::DVec3;
use optim::posture::{Balance, PlaneSide, PointRef, PostureConstraint};
use skeleton::kinematics::forward_kinematics;
use skeleton::{Data, Model};

use crate::error::StageError;

/// How far the upper back may lean back beyond standing (m).
pub const BACK_MARGIN_M: f64 = 0.03;

/// The stance settings of a scene (`"stance": {...}`) and of the app's solver panel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StanceSettings {
    /// A standing foot keeps its sole flat on the floor and does not turn about its heel (see
    /// the module docs); off, its sole only stays on or above the floor.
    pub feet_flat: bool,
    /// The balance rows over the standing feet (see the module docs).
    pub balance: bool,
}

impl Default for StanceSettings {
    fn default() -> Self {
        StanceSettings {
            feet_flat: true,
            balance: true,
        }
    }
}

/// The body points of one foot that the stance uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootPoints {
    /// `l_heel` / `r_heel`: the pinned point, on the floor.
    pub heel: PointRef,
    /// The ball of the foot (the metatarsophalangeal joint centre): the heading row's point.
    pub ball: PointRef,
    /// The sole under the first metatarsal head.
    pub ball_medial: PointRef,
    /// The sole under the fifth metatarsal head.
    pub ball_lateral: PointRef,
    /// The tip of the toes.
    pub toe_tip: PointRef,
}

impl FootPoints {
    /// The points of the foot of side `prefix` (`"l"` or `"r"`).
    ///
    /// Errors: a model without the foot's points.
    pub fn of(model: &Model, prefix: &str) -> Result<FootPoints, StageError> {
        let p = |n: &str| PointRef::named(model, &format!("{prefix}_{n}"));
        Ok(FootPoints {
            heel: p("heel")?,
            ball: p("ball")?,
            ball_medial: p("ball_medial")?,
            ball_lateral: p("ball_lateral")?,
            toe_tip: p("toe_tip")?,
        })
    }

    /// The foot whose heel is `at`, if `at` is a heel of `model`.
    pub fn with_heel(model: &Model, at: &PointRef) -> Option<FootPoints> {
        ["l", "r"]
            .into_iter()
            .filter_map(|s| FootPoints::of(model, s).ok())
            .find(|f| f.heel == *at)
    }

    /// The contact points that carry the body: heel and the two sole points.
    pub fn contacts(&self) -> [PointRef; 3] {
        [self.heel, self.ball_medial, self.ball_lateral]
    }

    /// The foot's heading at the posture of `data` (after forward kinematics): the horizontal
    /// unit direction from the heel to the ball (+X when the foot is vertical).
    pub fn heading(&self, data: &Data) -> DVec3 {
        (world(data, &self.ball) - world(data, &self.heel))
            .with_z(0.0)
            .try_normalize()
            .unwrap_or(DVec3::X)
    }
}

fn world(data: &Data, p: &PointRef) -> DVec3 {
    data.world_from_joint
        .get(p.joint)
        .map_or(DVec3::ZERO, |t| t.transform_point3(p.point_in_joint))
}

/// A foot standing on the floor: its points, its heel's target and its heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandingFoot {
    /// The foot's points.
    pub points: FootPoints,
    /// Where the heel is pinned (world, m); the floor is the horizontal plane through it.
    pub heel_target: DVec3,
    /// Horizontal unit direction from the heel to the ball (fixed when the foot was pinned).
    pub heading: DVec3,
}

/// What one stance row keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FootRow {
    /// The sole under the first metatarsal head on (feet flat) or above the floor.
    MedialSole,
    /// The sole under the fifth metatarsal head on (feet flat) or above the floor.
    LateralSole,
    /// The ball of the foot on the vertical plane through the heel along the heading.
    NotTurned,
    /// The toe tip on or above the floor.
    ToeAboveFloor,
    /// The heel on or above the floor (a foot that does not stand).
    HeelAboveFloor,
}

impl FootRow {
    /// The rows of a standing foot, in order.
    pub fn all(feet_flat: bool) -> &'static [FootRow] {
        if feet_flat {
            &[
                FootRow::MedialSole,
                FootRow::LateralSole,
                FootRow::NotTurned,
                FootRow::ToeAboveFloor,
            ]
        } else {
            &[
                FootRow::MedialSole,
                FootRow::LateralSole,
                FootRow::ToeAboveFloor,
            ]
        }
    }

    /// Shown after the foot's label in residual lists.
    pub fn label(self) -> &'static str {
        match self {
            FootRow::MedialSole => "medial sole on the floor",
            FootRow::LateralSole => "lateral sole on the floor",
            FootRow::NotTurned => "not turned about the heel",
            FootRow::ToeAboveFloor => "toes above the floor",
            FootRow::HeelAboveFloor => "heel above the floor",
        }
    }
}

impl FootPoints {
    /// The rows that keep a foot that does not stand above the floor.
    pub const FREE_ROWS: [FootRow; 4] = [
        FootRow::HeelAboveFloor,
        FootRow::MedialSole,
        FootRow::LateralSole,
        FootRow::ToeAboveFloor,
    ];

    /// The constraint of `row` for this foot when it does not stand: the point on or above
    /// the floor at height `floor_z` (m).
    pub fn free_row(&self, row: FootRow, floor_z: f64) -> PostureConstraint {
        let point = match row {
            FootRow::HeelAboveFloor => self.heel,
            FootRow::MedialSole => self.ball_medial,
            FootRow::LateralSole => self.ball_lateral,
            FootRow::ToeAboveFloor | FootRow::NotTurned => self.toe_tip,
        };
        PostureConstraint::Plane {
            point,
            normal: DVec3::Z,
            offset: floor_z,
            side: PlaneSide::Above,
        }
    }
}

impl StandingFoot {
    /// The constraint of `row` for this foot.
    pub fn row(&self, row: FootRow, feet_flat: bool) -> PostureConstraint {
        let floor = |point: PointRef, side: PlaneSide| PostureConstraint::Plane {
            point,
            normal: DVec3::Z,
            offset: self.heel_target.z,
            side,
        };
        let sole_side = if feet_flat {
            PlaneSide::On
        } else {
            PlaneSide::Above
        };
        match row {
            FootRow::MedialSole => floor(self.points.ball_medial, sole_side),
            FootRow::LateralSole => floor(self.points.ball_lateral, sole_side),
            FootRow::ToeAboveFloor => floor(self.points.toe_tip, PlaneSide::Above),
            FootRow::HeelAboveFloor => floor(self.points.heel, PlaneSide::Above),
            FootRow::NotTurned => {
                let normal = DVec3::Z
                    .cross(self.heading)
                    .try_normalize()
                    .unwrap_or(DVec3::Y);
                PostureConstraint::Plane {
                    point: self.points.ball,
                    normal,
                    offset: normal.dot(self.heel_target),
                    side: PlaneSide::On,
                }
            }
        }
    }
}

/// The upper-back rows of the balance (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BackRow {
    /// Not behind the heels by more than standing plus [`BACK_MARGIN_M`].
    NotBack,
    /// Not right of the feet.
    NotRight,
    /// Not left of the feet.
    NotLeft,
}

impl BackRow {
    /// The three rows, in order.
    pub const ALL: [BackRow; 3] = [BackRow::NotBack, BackRow::NotRight, BackRow::NotLeft];

    /// Shown in residual lists.
    pub fn label(self) -> &'static str {
        match self {
            BackRow::NotBack => "balance: upper back not leaning back",
            BackRow::NotRight => "balance: upper back not right of the feet",
            BackRow::NotLeft => "balance: upper back not left of the feet",
        }
    }
}

/// What the balance's upper-back rows need from the model: the upper back's point, how far
/// in front of the heels it is standing, and the half breadth of a foot's sole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BackReference {
    /// The `c7` point.
    pub c7: PointRef,
    /// The forward offset of `c7` from the heels' midpoint in the neutral posture (m, negative:
    /// behind).
    pub c7_forward_m: f64,
    /// Half the distance between a foot's two sole points (m).
    pub sole_half_breadth_m: f64,
}

impl BackReference {
    /// Measures them on `model` in its neutral posture.
    ///
    /// Errors: a model without `c7` or the feet's points.
    pub fn of(model: &Model) -> Result<BackReference, StageError> {
        let mut d = Data::new(model);
        forward_kinematics(model, &mut d, &model.neutral)?;
        let c7 = PointRef::named(model, "c7")?;
        let (l, r) = (FootPoints::of(model, "l")?, FootPoints::of(model, "r")?);
        let heels = 0.5 * (world(&d, &l.heel) + world(&d, &r.heel));
        Ok(BackReference {
            c7,
            c7_forward_m: world(&d, &c7).x - heels.x,
            sole_half_breadth_m: 0.5
                * world(&d, &l.ball_medial).distance(world(&d, &l.ball_lateral)),
        })
    }

    /// The constraint of `row` over the standing feet among `feet` (at least one).
    pub fn row(&self, row: BackRow, feet: &[Option<StandingFoot>]) -> PostureConstraint {
        let feet = || feet.iter().flatten();
        let k = feet().count().max(1) as f64;
        let origin = feet().map(|f| f.heel_target).sum::<DVec3>() / k;
        let forward = feet()
            .map(|f| f.heading)
            .sum::<DVec3>()
            .with_z(0.0)
            .try_normalize()
            .unwrap_or(DVec3::X);
        let left = DVec3::Z.cross(forward);
        let half_width = feet()
            .map(|f| (f.heel_target - origin).dot(left).abs())
            .fold(0.0, f64::max)
            + self.sole_half_breadth_m;
        // In the half-space normal . x >= normal . origin + bound.
        let (normal, bound) = match row {
            BackRow::NotBack => (forward, self.c7_forward_m - BACK_MARGIN_M),
            BackRow::NotRight => (left, -half_width),
            BackRow::NotLeft => (-left, -half_width),
        };
        PostureConstraint::Plane {
            point: self.c7,
            normal,
            offset: normal.dot(origin) + bound,
            side: PlaneSide::Above,
        }
    }
}

/// The centre-of-pressure balance over the standing `feet` at the posture of `data` (after
/// forward kinematics), with the scene's `loads`; `None` when the feet's contacts span no area.
pub fn balance_over(
    data: &Data,
    feet: &[StandingFoot],
    loads: Vec<(PointRef, DVec3)>,
) -> Option<Balance> {
    let contacts: Vec<PointRef> = feet.iter().flat_map(|f| f.points.contacts()).collect();
    Balance::on_supports(data, &contacts, optim::posture::BALANCE_MARGIN_M, loads)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_standing_foot_is_flat_on_the_floor_in_the_neutral_posture() {
        let m = skeleton::sample_models::human_p50m();
        let mut d = Data::new(&m);
        forward_kinematics(&m, &mut d, &m.neutral).expect("fk");
        for side in ["l", "r"] {
            let f = FootPoints::of(&m, side).expect("foot");
            let foot = StandingFoot {
                points: f,
                heel_target: world(&d, &f.heel),
                heading: f.heading(&d),
            };
            assert!(
                (foot.heading - DVec3::X).length() < 1e-9,
                "{}",
                foot.heading
            );
            for row in FootRow::all(true) {
                let c = foot.row(*row, true);
                let PostureConstraint::Plane {
                    point,
                    normal,
                    offset,
                    side,
                } = c
                else {
                    panic!("{c:?}");
                };
                let v = normal.dot(world(&d, &point)) - offset;
                match side {
                    PlaneSide::On => assert!(v.abs() < 1e-9, "{side:?} {row:?}: {v}"),
                    PlaneSide::Above => assert!(v >= -1e-9, "{row:?}: {v}"),
                }
            }
            // The sole points are medial and lateral of the foot's axis, on the floor.
            let (med, lat) = (world(&d, &f.ball_medial), world(&d, &f.ball_lateral));
            assert!(med.y.abs() < lat.y.abs(), "{side}: {med} {lat}");
            assert!(med.z.abs() < 1e-12 && lat.z.abs() < 1e-12);
        }
        let b = BackReference::of(&m).expect("back");
        assert!(
            b.c7_forward_m < 0.0 && b.sole_half_breadth_m > 0.02,
            "{b:?}"
        );
    }

    #[test]
    fn one_foot_spans_a_support_polygon() {
        let m = skeleton::sample_models::human_p50m();
        let mut d = Data::new(&m);
        forward_kinematics(&m, &mut d, &m.neutral).expect("fk");
        let f = FootPoints::of(&m, "l").expect("foot");
        let foot = StandingFoot {
            points: f,
            heel_target: world(&d, &f.heel),
            heading: f.heading(&d),
        };
        let b = balance_over(&d, &[foot], Vec::new()).expect("a triangle");
        assert_eq!(b.rows(), 3);
    }
}
