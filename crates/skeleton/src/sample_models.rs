//! Small models shared by tests and benchmarks: a planar arm, random trees, the 21-DOF upper
//! body of the founding paper's motion example, and the full 50th-percentile male.

use glam::{DMat3, DVec3};

use crate::anthropometry::{Anthropometry, Preset};
use crate::body::build_body;
use crate::error::SkeletonError;
use crate::model::{Joint, JointKind, Model, ModelBuilder};

/// A planar arm of `n` revolute joints about +Y in the X-Z plane, links of `link_m` along +X,
/// each with a uniform rod of mass `mass_kg`. A point `tip` sits at the end.
pub fn planar_arm(n: usize, link_m: f64, mass_kg: f64) -> Model {
    let mut b = ModelBuilder::new();
    let mut parent = None;
    for i in 0..n {
        let origin = DVec3::X * (i as f64 * link_m);
        let j = b.add_joint(Joint {
            name: format!("joint{}", i + 1),
            kind: JointKind::Revolute,
            parent,
            origin_in_world: origin,
            axis_in_world: DVec3::Y,
            lower: -std::f64::consts::PI,
            upper: std::f64::consts::PI,
            neutral: 0.0,
            range_source: "sample model".into(),
        });
        let rod = mass_kg * link_m * link_m / 12.0;
        b.add_body(
            j,
            mass_kg,
            origin + DVec3::X * (0.5 * link_m),
            DVec3::new(1e-6, rod, rod),
            DMat3::IDENTITY,
        );
        b.add_segment(&format!("link{}", i + 1), j);
        parent = Some(j);
    }
    if let Some(last) = parent {
        b.add_point("tip", last, DVec3::X * (n as f64 * link_m));
    }
    b.build()
        .unwrap_or_else(|e| unreachable!("planar arm is valid: {e}"))
}

/// A tiny deterministic generator (64-bit LCG) so tests need no RNG crate.
#[derive(Debug, Clone)]
pub struct Lcg(u64);

impl Lcg {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Lcg(seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407))
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
    /// A random unit vector.
    pub fn unit(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
}

/// A random tree of `n` joints (each joint's parent drawn among the earlier ones), random
/// axes, offsets, masses and full inertia tensors; the first joint is prismatic when
/// `prismatic_root` is set. Every joint carries a point `p{i}`.
pub fn random_tree(n: usize, seed: u64, prismatic_root: bool) -> Model {
    let mut rng = Lcg::new(seed);
    let mut b = ModelBuilder::new();
    let mut origins: Vec<DVec3> = Vec::new();
    for i in 0..n {
        let parent = if i == 0 {
            None
        } else {
            Some((rng.next_f64() * i as f64) as usize)
        };
        let origin = match parent {
            None => DVec3::ZERO,
            Some(p) => origins[p] + rng.unit() * rng.range(0.05, 0.4),
        };
        origins.push(origin);
        let kind = if i == 0 && prismatic_root {
            JointKind::Prismatic
        } else {
            JointKind::Revolute
        };
        let j = b.add_joint(Joint {
            name: format!("q{i}"),
            kind,
            parent,
            origin_in_world: origin,
            axis_in_world: rng.unit(),
            lower: -3.0,
            upper: 3.0,
            neutral: 0.0,
            range_source: "sample model".into(),
        });
        let axes = {
            let a = rng.unit();
            let b2 = a.any_orthonormal_vector();
            DMat3::from_cols(a, b2, a.cross(b2))
        };
        let moments = DVec3::new(
            rng.range(0.01, 0.2),
            rng.range(0.01, 0.2),
            rng.range(0.01, 0.2),
        );
        b.add_body(
            j,
            rng.range(0.5, 5.0),
            origin + rng.unit() * rng.range(0.0, 0.2),
            moments,
            axes,
        );
        b.add_point(&format!("p{i}"), j, origin + rng.unit() * 0.1);
        b.add_segment(&format!("s{i}"), j);
    }
    b.build()
        .unwrap_or_else(|e| unreachable!("random tree is valid: {e}"))
}

/// The full body of the 50th-percentile male (ANSUR II).
pub fn human_p50m() -> Model {
    build_body(&Preset::P50M.anthropometry())
        .unwrap_or_else(|e| unreachable!("preset is valid: {e}"))
}

/// DOF names of the founding paper's 21-DOF upper body, waist to right hand: the 12 spine DOF,
/// the right clavicle (2), shoulder (3), elbow (1), forearm (1) and wrist (2).
pub fn upper_body_21_dofs() -> Vec<String> {
    let mut v = Vec::new();
    for level in ["l4l5", "t12l1", "t6t7", "t1t2"] {
        for m in ["flexion", "lateral_bending", "axial_rotation"] {
            v.push(format!("{level}_{m}"));
        }
    }
    for m in [
        "clavicle_elevation",
        "clavicle_protraction",
        "shoulder_flexion",
        "shoulder_abduction",
        "shoulder_internal_rotation",
        "elbow_flexion",
        "forearm_pronation",
        "wrist_flexion",
        "wrist_radial_deviation",
    ] {
        v.push(format!("r_{m}"));
    }
    v
}

/// The DOF of [`full_body_53`]: every DOF of the body but the fingers' and thumbs' (25 per
/// hand) and the toes'.
pub fn full_body_53_dofs(full: &Model) -> Vec<String> {
    let hand = ["_thumb_", "_index_", "_middle_", "_ring_", "_little_"];
    full.dof_names
        .iter()
        .filter(|n| !hand.iter().any(|h| n.contains(h)) && !n.ends_with("_toe_flexion"))
        .cloned()
        .collect()
}

/// The whole body for motions on both feet: the full model reduced to
/// [`full_body_53_dofs`] (the pelvis free, spine, neck and head, both arms to the wrists,
/// both legs to the ankles), the fingers and toes locked at zero and merged into the hands
/// and feet.
pub fn full_body_53(a: &Anthropometry) -> Result<Model, SkeletonError> {
    let full = build_body(a)?;
    let names = full_body_53_dofs(&full);
    let keep: Vec<&str> = names.iter().map(String::as_str).collect();
    crate::reduce::reduced_model(&full, &keep, &full.zero_posture())
}

/// The founding paper's 21-DOF upper body (waist to right hand) of a body: the full model
/// reduced to [`upper_body_21_dofs`], every other DOF locked at zero (the pelvis fixed; the
/// head, left arm and right fingers rigidly merged into their parents).
pub fn upper_body_21(a: &Anthropometry) -> Result<Model, SkeletonError> {
    let full = build_body(a)?;
    let names = upper_body_21_dofs();
    let keep: Vec<&str> = names.iter().map(String::as_str).collect();
    crate::reduce::reduced_model(&full, &keep, &full.zero_posture())
}
