//! The human body: an anthropometric spec compiled into a [`Model`] of 105 DOF.
//!
//! Layout (in the spirit of the Santos models of the founding paper):
//!
//! | part | DOF | names |
//! |---|---|---|
//! | root (pelvis) | 6 | `pelvis_tx/ty/tz` (prismatic, world X/Y/Z), `pelvis_rz/ry/rx` |
//! | spine, 4 joints x 3 | 12 | `l4l5_`, `t12l1_`, `t6t7_`, `t1t2_` + `flexion`, `lateral_bending`, `axial_rotation` |
//! | neck and head | 5 | `neck_flexion/lateral_bending/axial_rotation`, `head_flexion/axial_rotation` |
//! | clavicles | 2 x 2 | `{l,r}_clavicle_elevation/protraction` |
//! | shoulders | 2 x 3 | `{l,r}_shoulder_flexion/abduction/internal_rotation` |
//! | elbows, forearms | 2 x 2 | `{l,r}_elbow_flexion`, `{l,r}_forearm_pronation` |
//! | wrists | 2 x 2 | `{l,r}_wrist_flexion/radial_deviation` |
//! | hips | 2 x 3 | `{l,r}_hip_flexion/abduction/internal_rotation` |
//! | knees, ankles, toes | 2 x 4 | `{l,r}_knee_flexion`, `{l,r}_ankle_dorsiflexion/inversion`, `{l,r}_toe_flexion` |
//! | hands (founding paper, Fig. 2) | 2 x 25 | thumb `cmc_flexion/cmc_abduction/mcp_flexion/mcp_abduction/ip_flexion`; index, middle `mcp_flexion/mcp_abduction/pip_flexion/dip_flexion`; ring, little `cmc_flexion/cmc_abduction` + the four of index |
//!
//! Sources of the numbers:
//! - Joint centre heights and breadths as fractions of stature: Drillis & Contini 1966 (as
//!   reproduced in Winter 2009, Fig. 4.1; `data/segment_lengths_drillis_contini1966.csv`).
//!   Spine levels between those landmarks are placed by this project.
//! - Segment mass fractions, centres of mass and radii of gyration: de Leva 1996, Table 4
//!   (`data/bsip_deleva1996.csv`, "main" rows).
//! - Hand link lengths and joint positions from HL and HB: Buchholz, Armstrong & Goldstein 1992
//!   (`data/hand_segment_lengths_buchholz1992.csv`, `hand_joint_locations_buchholz1992.csv`).
//! - Joint ranges: per DOF, the row named in [`Model::range_sources`].

use glam::{DMat3, DVec3};

use crate::anthropometry::{Anthropometry, Sex};
use crate::error::SkeletonError;
use crate::model::{Joint, JointKind, Model, ModelBuilder};

/// de Leva 1996 Table 4 row: mass % of body mass, COM % of length from the origin landmark,
/// radii of gyration % of length (sagittal, transverse, longitudinal), length / stature.
#[derive(Debug, Clone, Copy)]
struct DeLeva {
    mass_pct: f64,
    com_pct: f64,
    rg_sagittal_pct: f64,
    rg_transverse_pct: f64,
    rg_longitudinal_pct: f64,
    length_frac: f64,
}

const fn dl(mass_pct: f64, com_pct: f64, s: f64, t: f64, l: f64, length_frac: f64) -> DeLeva {
    DeLeva {
        mass_pct,
        com_pct,
        rg_sagittal_pct: s,
        rg_transverse_pct: t,
        rg_longitudinal_pct: l,
        length_frac,
    }
}

/// The de Leva 1996 table for one sex (`data/bsip_deleva1996.csv`, rows `head`,
/// `upper_trunk`, `middle_trunk`, `lower_trunk`, `upper_arm`, `forearm`, `hand`, `thigh`, `shank`,
/// `foot`, "main" definitions).
struct DeLevaTable {
    head: DeLeva,
    upper_trunk: DeLeva,
    middle_trunk: DeLeva,
    lower_trunk: DeLeva,
    upper_arm: DeLeva,
    forearm: DeLeva,
    hand: DeLeva,
    thigh: DeLeva,
    shank: DeLeva,
    foot: DeLeva,
}

const DE_LEVA_MALE: DeLevaTable = DeLevaTable {
    head: dl(6.94, 59.76, 36.2, 37.6, 31.2, 0.1168),
    upper_trunk: dl(15.96, 29.99, 71.6, 45.4, 65.9, 0.098),
    middle_trunk: dl(16.33, 45.02, 48.2, 38.3, 46.8, 0.1238),
    lower_trunk: dl(11.17, 61.15, 61.5, 55.1, 58.7, 0.0837),
    upper_arm: dl(2.71, 57.72, 28.5, 26.9, 15.8, 0.1618),
    forearm: dl(1.62, 45.74, 27.6, 26.5, 12.1, 0.1545),
    hand: dl(0.61, 79.0, 62.8, 51.3, 40.1, 0.0495),
    thigh: dl(14.16, 40.95, 32.9, 32.9, 14.9, 0.2425),
    shank: dl(4.33, 44.59, 25.5, 24.9, 10.3, 0.2493),
    foot: dl(1.37, 44.15, 25.7, 24.5, 12.4, 0.1482),
};

const DE_LEVA_FEMALE: DeLevaTable = DeLevaTable {
    head: dl(6.68, 58.94, 33.0, 35.9, 31.8, 0.1154),
    upper_trunk: dl(15.45, 20.77, 74.6, 50.2, 71.8, 0.0821),
    middle_trunk: dl(14.65, 45.12, 43.3, 35.4, 41.5, 0.1183),
    lower_trunk: dl(12.47, 49.2, 43.3, 40.2, 44.4, 0.1046),
    upper_arm: dl(2.55, 57.54, 27.8, 26.0, 14.8, 0.1586),
    forearm: dl(1.38, 45.59, 26.1, 25.7, 9.4, 0.1523),
    hand: dl(0.56, 74.74, 53.1, 45.4, 33.5, 0.045),
    thigh: dl(14.78, 36.12, 36.9, 36.4, 16.2, 0.2124),
    shank: dl(4.81, 44.16, 27.1, 26.7, 9.3, 0.2492),
    foot: dl(1.29, 40.14, 29.9, 27.9, 13.9, 0.1316),
};

/// Landmark heights and breadths as fractions of stature H (Drillis & Contini 1966, via Winter
/// 2009 Fig. 4.1), and the spine levels this project places between them.
mod frac {
    /// Eye height above the floor (Drillis & Contini: eye_height 0.936).
    pub const EYE: f64 = 0.936;
    /// Shoulder joint centre: elbow height + upper-arm length (0.630 + 0.186, Drillis & Contini).
    pub const SHOULDER: f64 = 0.816;
    /// Shoulder joint centre from the chest midline (shoulder_half_width 0.129).
    pub const SHOULDER_HALF_WIDTH: f64 = 0.129;
    /// Elbow height (elbow_height 0.630).
    pub const ELBOW: f64 = 0.630;
    /// Wrist height (wrist_height 0.485).
    pub const WRIST: f64 = 0.485;
    /// Hip joint level (hip_height 0.530).
    pub const HIP: f64 = 0.530;
    /// Knee height (knee_height 0.285).
    pub const KNEE: f64 = 0.285;
    /// Ankle height (ankle_height 0.039).
    pub const ANKLE: f64 = 0.039;
    /// Foot length (foot_length 0.152).
    pub const FOOT_LENGTH: f64 = 0.152;
    /// Foot breadth (foot_width 0.055).
    pub const FOOT_WIDTH: f64 = 0.055;
    /// Hip breadth (hip_width 0.191).
    pub const HIP_WIDTH: f64 = 0.191;
    /// Chin height (chin_height 0.870).
    pub const CHIN: f64 = 0.870;
    // Project choices (no table gives them): spine and neck joint levels, hip joint spacing.
    /// Hip joint centres from the midline.
    pub const HIP_HALF_SPACING: f64 = 0.05;
    /// L4/L5 height.
    pub const L4L5: f64 = 0.575;
    /// T12/L1 height.
    pub const T12L1: f64 = 0.655;
    /// T6/T7 height.
    pub const T6T7: f64 = 0.730;
    /// T1/T2 height.
    pub const T1T2: f64 = 0.800;
    /// Lower neck joint (C4/C5) height.
    pub const NECK: f64 = 0.850;
    /// Head joint (C0/C1) height.
    pub const HEAD: f64 = 0.895;
}

const DEG: f64 = std::f64::consts::PI / 180.0;

/// Builds the full 105-DOF body for an anthropometric spec.
///
/// Errors: [`SkeletonError::InvalidAnthropometry`] for a non-finite, non-positive or
/// out-of-range input.
pub fn build_body(a: &Anthropometry) -> Result<Model, SkeletonError> {
    a.validate()?;
    let mut model = BodyBuilder::new(a).build()?;
    model.anthropometry = Some(a.clone());
    Ok(model)
}

struct BodyBuilder<'a> {
    a: &'a Anthropometry,
    h: f64,
    table: &'static DeLevaTable,
    mass_sum_pct: f64,
    b: ModelBuilder,
}

/// Position of a point given for the left side, mirrored to side `s` (+1 left, -1 right).
fn side_point(p: DVec3, s: f64) -> DVec3 {
    DVec3::new(p.x, s * p.y, p.z)
}

/// Axis given for the left side, mirrored to side `s` so that positive motion keeps its
/// anatomical meaning: an axis is a pseudovector, so a mirror maps `a` to `-(M a)`.
fn side_axis(a: DVec3, s: f64) -> DVec3 {
    if s > 0.0 {
        a
    } else {
        DVec3::new(-a.x, a.y, -a.z)
    }
}

impl<'a> BodyBuilder<'a> {
    fn new(a: &'a Anthropometry) -> Self {
        let table = match a.sex {
            Sex::Male => &DE_LEVA_MALE,
            Sex::Female => &DE_LEVA_FEMALE,
        };
        let t = table;
        let mass_sum_pct = t.head.mass_pct
            + t.upper_trunk.mass_pct
            + t.middle_trunk.mass_pct
            + t.lower_trunk.mass_pct
            + 2.0 * (t.upper_arm.mass_pct + t.forearm.mass_pct + t.hand.mass_pct)
            + 2.0 * (t.thigh.mass_pct + t.shank.mass_pct + t.foot.mass_pct);
        Self {
            a,
            h: a.stature_m,
            table,
            mass_sum_pct,
            b: ModelBuilder::new(),
        }
    }

    /// A point at fractions of stature.
    fn at(&self, x: f64, y: f64, z: f64) -> DVec3 {
        DVec3::new(x, y, z) * self.h
    }

    #[allow(clippy::too_many_arguments)]
    fn dof(
        &mut self,
        name: String,
        parent: Option<usize>,
        origin: DVec3,
        axis: DVec3,
        lo_deg: f64,
        hi_deg: f64,
        neutral_deg: f64,
        source: &str,
    ) -> usize {
        self.b.add_joint(Joint {
            name,
            kind: JointKind::Revolute,
            parent,
            origin_in_world: origin,
            axis_in_world: axis.normalize(),
            lower: lo_deg * DEG,
            upper: hi_deg * DEG,
            neutral: neutral_deg * DEG,
            range_source: source.to_owned(),
        })
    }

    /// Attaches a de Leva segment body to `joint`, lying from `origin` to `other` (world, zero
    /// posture). `sagittal` is the anteroposterior axis of the segment; the transverse axis
    /// completes the frame.
    fn body(
        &mut self,
        joint: usize,
        row: DeLeva,
        origin: DVec3,
        other: DVec3,
        sagittal: DVec3,
        share: f64,
    ) {
        let mass = self.a.mass_kg * row.mass_pct / self.mass_sum_pct * share;
        let len = (other - origin).length();
        let com = origin + (other - origin) * (row.com_pct / 100.0);
        let long = (other - origin).normalize();
        let sag = (sagittal - long * sagittal.dot(long)).normalize();
        let trans = long.cross(sag);
        let k = |pct: f64| mass * (pct / 100.0 * len).powi(2);
        self.b.add_body(
            joint,
            mass,
            com,
            DVec3::new(
                k(row.rg_sagittal_pct),
                k(row.rg_transverse_pct),
                k(row.rg_longitudinal_pct),
            ),
            DMat3::from_cols(sag, trans, long),
        );
    }

    /// Like [`BodyBuilder::body`], but a share `parts_share` of the segment's mass is carried by
    /// distal links (`(joint, start, end, radius)`: fingers, toes) as uniform rods with mass in
    /// proportion to their lengths, and the proximal part's centre of mass is placed so that the
    /// whole segment keeps de Leva's mass and centre of mass in the zero posture. (De Leva gives
    /// the hand and foot as single bodies; the split gives every finger and toe DOF inertia, so
    /// the joint-space mass matrix is positive definite.)
    #[allow(clippy::too_many_arguments)]
    fn body_with_parts(
        &mut self,
        joint: usize,
        row: DeLeva,
        origin: DVec3,
        other: DVec3,
        sagittal: DVec3,
        parts: &[(usize, DVec3, DVec3, f64)],
        parts_share: f64,
    ) {
        let total = self.a.mass_kg * row.mass_pct / self.mass_sum_pct;
        let com = origin + (other - origin) * (row.com_pct / 100.0);
        let lengths: f64 = parts.iter().map(|(_, a, b, _)| a.distance(*b)).sum();
        let mut moment = DVec3::ZERO;
        for &(j, a, b, radius) in parts {
            let m = total * parts_share * a.distance(b) / lengths;
            let long = (b - a).normalize();
            let side = long.any_orthonormal_vector();
            let l = a.distance(b);
            // Uniform solid cylinder about its centre.
            let across = m * (3.0 * radius * radius + l * l) / 12.0;
            self.b.add_body(
                j,
                m,
                (a + b) * 0.5,
                DVec3::new(across, across, 0.5 * m * radius * radius),
                DMat3::from_cols(side, long.cross(side), long),
            );
            moment += (a + b) * 0.5 * m;
        }
        let m_prox = total * (1.0 - parts_share);
        let com_prox = (com * total - moment) / m_prox;
        let len = (other - origin).length();
        let long = (other - origin).normalize();
        let sag = (sagittal - long * sagittal.dot(long)).normalize();
        let k = |pct: f64| m_prox * (pct / 100.0 * len).powi(2);
        self.b.add_body(
            joint,
            m_prox,
            com_prox,
            DVec3::new(
                k(row.rg_sagittal_pct),
                k(row.rg_transverse_pct),
                k(row.rg_longitudinal_pct),
            ),
            DMat3::from_cols(sag, long.cross(sag), long),
        );
    }

    // Neutral (rest) values: zero for most DOF; where zero is a range limit of an upper-body
    // joint (elbow, clavicle elevation, ring and little CMC) the rest posture sits a tenth of
    // the range inside it (elbow 15 deg, clavicle 2.5 deg). The knee stays straight (0) so the
    // rest posture stands on flat feet; its discomfort penalty at the limit is what makes
    // predicted standing postures unlock the knees slightly. (The discomfort measure penalizes
    // the last tenth of every range, Marler et al. 2005.)
    fn build(mut self) -> Result<Model, SkeletonError> {
        let h = self.h;
        let t = self.table;
        // ---- root: three translations then three rotations of the pelvis.
        let free = "free-floating root (no anatomical limit)";
        let mut parent = None;
        for (name, axis) in [
            ("pelvis_tx", DVec3::X),
            ("pelvis_ty", DVec3::Y),
            ("pelvis_tz", DVec3::Z),
        ] {
            let j = self.b.add_joint(Joint {
                name: name.to_owned(),
                kind: JointKind::Prismatic,
                parent,
                origin_in_world: DVec3::ZERO,
                axis_in_world: axis,
                lower: -20.0,
                upper: 20.0,
                neutral: 0.0,
                range_source: free.to_owned(),
            });
            parent = Some(j);
        }
        let pelvis_origin = self.at(0.0, 0.0, frac::HIP);
        for (name, axis, lim) in [
            ("pelvis_rz", DVec3::Z, 180.0),
            ("pelvis_ry", DVec3::Y, 90.0),
            ("pelvis_rx", DVec3::X, 90.0),
        ] {
            let j = self.dof(
                name.to_owned(),
                parent,
                pelvis_origin,
                axis,
                -lim,
                lim,
                0.0,
                free,
            );
            parent = Some(j);
        }
        let pelvis = parent.unwrap_or_default();
        self.b.set_floating_base(6);
        self.b.add_segment("pelvis", pelvis);
        // Trunk landmarks from de Leva's segment lengths, stacked on the hip joint centres:
        // MIDH (mid-hip) -> OMPH (omphalion) -> XYPH (xiphion) -> SUPR (suprasternale).
        let midh = self.at(0.0, 0.0, frac::HIP);
        let omph = midh + DVec3::Z * (t.lower_trunk.length_frac * h);
        let xyph = omph + DVec3::Z * (t.middle_trunk.length_frac * h);
        let supr = xyph + DVec3::Z * (t.upper_trunk.length_frac * h);
        // de Leva's trunk origins are the proximal (upper) landmarks: OMPH for the lower trunk.
        self.body(pelvis, t.lower_trunk, omph, midh, DVec3::X, 1.0);

        // ---- spine: 4 joints x (flexion +Y, lateral bending -X, axial rotation +Z).
        // Ranges: lumbar totals (flexion 75, extension 30, lateral bending 35) from
        // joint_rom_reference.csv rows lumbar_spine/* KURZ_LOWQ, split evenly over L4/L5 and
        // T12/L1; thoracic per-segment values (flexion+extension 6-8, lateral bending 8-12) from
        // rows thoracic_spine_per_segment/* WILKE_VIA_SUMMARY_LOWQ, times five segments per joint.
        // Axial rotation: no row in the tables; project values (lumbar 5, thoracic 15 per joint).
        let lumbar = "joint_rom_reference.csv lumbar_spine KURZ_LOWQ (half of the lumbar total)";
        let thoracic = "joint_rom_reference.csv thoracic_spine_per_segment WILKE_VIA_SUMMARY_LOWQ (x5 segments)";
        let spine_levels = [
            ("l4l5", frac::L4L5, -0.02, [40.0, 15.0, 17.5, 5.0], lumbar),
            ("t12l1", frac::T12L1, -0.03, [35.0, 15.0, 17.5, 5.0], lumbar),
            (
                "t6t7",
                frac::T6T7,
                -0.04,
                [20.0, 15.0, 21.0, 15.0],
                thoracic,
            ),
            (
                "t1t2",
                frac::T1T2,
                -0.04,
                [20.0, 15.0, 27.0, 15.0],
                thoracic,
            ),
        ];
        let mut spine_segments = [0usize; 4];
        let mut p = pelvis;
        for (k, (level, z, x, [flex, ext, lat, rot], src)) in spine_levels.into_iter().enumerate() {
            let o = self.at(x, 0.0, z);
            let j1 = self.dof(
                format!("{level}_flexion"),
                Some(p),
                o,
                DVec3::Y,
                -ext,
                flex,
                0.0,
                src,
            );
            let j2 = self.dof(
                format!("{level}_lateral_bending"),
                Some(j1),
                o,
                -DVec3::X,
                -lat,
                lat,
                0.0,
                src,
            );
            let rot_src = format!("{src}; axial rotation: project value, no table row");
            let j3 = self.dof(
                format!("{level}_axial_rotation"),
                Some(j2),
                o,
                DVec3::Z,
                -rot,
                rot,
                0.0,
                &rot_src,
            );
            self.b.add_segment(&format!("{level}_segment"), j3);
            spine_segments[k] = j3;
            p = j3;
        }
        // Middle trunk shared by the two lumbar segments, upper trunk by the two thoracic ones.
        self.body(spine_segments[0], t.middle_trunk, xyph, omph, DVec3::X, 0.5);
        self.body(spine_segments[1], t.middle_trunk, xyph, omph, DVec3::X, 0.5);
        self.body(spine_segments[2], t.upper_trunk, supr, xyph, DVec3::X, 0.5);
        self.body(spine_segments[3], t.upper_trunk, supr, xyph, DVec3::X, 0.5);
        let thorax = spine_segments[3];

        // ---- neck (C4/C5, 3 DOF) and head (C0/C1, 2 DOF).
        // Cervical totals (flexion 64, extension 63, lateral bending 49: rows cervical_spine/*
        // ANATOMYSTANDARD; axial rotation 70 per side: row neck/rotation_each_side KURZ_LOWQ),
        // flexion and rotation split 60/40 between neck and head.
        let cerv = "joint_rom_reference.csv cervical_spine ANATOMYSTANDARD (60% at the neck)";
        let cerv_head = "joint_rom_reference.csv cervical_spine ANATOMYSTANDARD (40% at the head)";
        let rot = "joint_rom_reference.csv neck rotation_each_side KURZ_LOWQ (half at each joint)";
        let o = self.at(-0.025, 0.0, frac::NECK);
        let n1 = self.dof(
            "neck_flexion".into(),
            Some(thorax),
            o,
            DVec3::Y,
            -0.6 * 63.0,
            0.6 * 64.0,
            0.0,
            cerv,
        );
        let n2 = self.dof(
            "neck_lateral_bending".into(),
            Some(n1),
            o,
            -DVec3::X,
            -49.0,
            49.0,
            0.0,
            cerv,
        );
        let n3 = self.dof(
            "neck_axial_rotation".into(),
            Some(n2),
            o,
            DVec3::Z,
            -35.0,
            35.0,
            0.0,
            rot,
        );
        self.b.add_segment("neck", n3);
        let o = self.at(-0.01, 0.0, frac::HEAD);
        let h1 = self.dof(
            "head_flexion".into(),
            Some(n3),
            o,
            DVec3::Y,
            -0.4 * 63.0,
            0.4 * 64.0,
            0.0,
            cerv_head,
        );
        let h2 = self.dof(
            "head_axial_rotation".into(),
            Some(h1),
            o,
            DVec3::Z,
            -35.0,
            35.0,
            0.0,
            rot,
        );
        self.b.add_segment("head", h2);
        // de Leva head: VERT (vertex) to MIDG (mid-gonion).
        let vert = self.at(0.0, 0.0, 1.0);
        let midg = vert - DVec3::Z * (t.head.length_frac * h);
        self.body(h2, t.head, vert, midg, DVec3::X, 1.0);
        self.b.add_point("head_top", h2, vert);
        self.b.add_point("eyes", h2, self.at(0.04, 0.0, frac::EYE));
        self.b
            .add_point("l_eye", h2, self.at(0.04, 0.018, frac::EYE));
        self.b
            .add_point("r_eye", h2, self.at(0.04, -0.018, frac::EYE));
        self.b
            .add_point("chin", h2, self.at(0.045, 0.0, frac::CHIN));
        self.b.add_point("c7", thorax, self.at(-0.06, 0.0, 0.83));
        self.b
            .add_point("sternum", thorax, supr + DVec3::X * (0.05 * h));
        self.b.add_point("pelvis", pelvis, midh);
        self.b
            .add_point("lumbar_back", spine_segments[0], self.at(-0.075, 0.0, 0.60));
        self.b.add_point(
            "thoracic_back",
            spine_segments[2],
            self.at(-0.08, 0.0, 0.75),
        );
        // Trunk, neck and head spheres.
        for y in [-0.035, 0.035] {
            // Reaches the hip breadth (Drillis & Contini hip_width 0.191 H).
            self.b.add_sphere(
                pelvis,
                self.at(0.0, y, 0.55),
                (frac::HIP_WIDTH / 2.0 - 0.035) * h,
            );
            self.b
                .add_sphere(spine_segments[2], self.at(0.005, y, 0.755), 0.055 * h);
            self.b
                .add_sphere(spine_segments[3], self.at(-0.005, y, 0.805), 0.045 * h);
        }
        self.b
            .add_sphere(spine_segments[0], self.at(0.0, 0.0, 0.615), 0.065 * h);
        self.b
            .add_sphere(spine_segments[1], self.at(0.005, 0.0, 0.69), 0.065 * h);
        self.b.add_sphere(n3, self.at(-0.01, 0.0, 0.86), 0.035 * h);
        self.b.add_sphere(h2, self.at(0.01, 0.0, 0.935), 0.062 * h);

        for (side, s) in [("l", 1.0), ("r", -1.0)] {
            self.arm(side, s, thorax)?;
            self.leg(side, s, pelvis);
        }
        self.b.build()
    }

    fn arm(&mut self, side: &str, s: f64, thorax: usize) -> Result<(), SkeletonError> {
        let h = self.h;
        let t = self.table;
        let pt = |x: f64, y: f64, z: f64| side_point(DVec3::new(x, y, z) * h, s);
        // Clavicle: sternoclavicular joint to the shoulder joint centre.
        // Ranges: DAS4 model coordinates SC_z (elevation, 5..30 deg) and SC_y (-65..-19 deg),
        // taken relative to that model's default pose (5 and -33.5 deg), so elevation 0..25 and
        // retraction 31.5 / protraction 14.5 (osim_joint_coordinates.csv rows das4 sc2, sc1).
        let sc = pt(0.02, 0.015, 0.805);
        let sjc = pt(-0.01, frac::SHOULDER_HALF_WIDTH, frac::SHOULDER);
        let c1 = self.dof(
            format!("{side}_clavicle_elevation"),
            Some(thorax),
            sc,
            side_axis(DVec3::X, s),
            0.0,
            25.0,
            2.5,
            "osim_joint_coordinates.csv das4 sc2 SC_z, relative to its default",
        );
        let c2 = self.dof(
            format!("{side}_clavicle_protraction"),
            Some(c1),
            sc,
            side_axis(-DVec3::Z, s),
            -31.5,
            14.5,
            0.0,
            "osim_joint_coordinates.csv das4 sc1 SC_y, relative to its default",
        );
        self.b.add_segment(&format!("{side}_clavicle"), c2);
        self.b.add_point(&format!("{side}_shoulder"), c2, sjc);
        // Shoulder: flexion (-Y), abduction (+X on the left), internal rotation (-Z on the left).
        // Norkin & White Table A.1, AAOS column: flexion 180, extension 60, abduction 180,
        // medial rotation 70, lateral rotation 90. Adduction past neutral (arm across the body):
        // no table row; project value 40.
        let aaos = "joint_rom_reference.csv shoulder NW_AAOS";
        let s1 = self.dof(
            format!("{side}_shoulder_flexion"),
            Some(c2),
            sjc,
            -DVec3::Y,
            -60.0,
            180.0,
            0.0,
            aaos,
        );
        let s2 = self.dof(
            format!("{side}_shoulder_abduction"),
            Some(s1),
            sjc,
            side_axis(DVec3::X, s),
            -40.0,
            180.0,
            0.0,
            "joint_rom_reference.csv shoulder abduction NW_AAOS; adduction 40: project value",
        );
        let s3 = self.dof(
            format!("{side}_shoulder_internal_rotation"),
            Some(s2),
            sjc,
            side_axis(-DVec3::Z, s),
            -90.0,
            70.0,
            0.0,
            aaos,
        );
        self.b.add_segment(&format!("{side}_upper_arm"), s3);
        let ejc = pt(-0.01, frac::SHOULDER_HALF_WIDTH, frac::ELBOW);
        let wjc = pt(-0.01, frac::SHOULDER_HALF_WIDTH, frac::WRIST);
        self.body(s3, t.upper_arm, sjc, ejc, DVec3::X, 1.0);
        // Elbow (AAOS 0..150, neutral 15 deg: the relaxed arm) and forearm pronation (AAOS 80/80).
        let e1 = self.dof(
            format!("{side}_elbow_flexion"),
            Some(s3),
            ejc,
            -DVec3::Y,
            0.0,
            150.0,
            15.0,
            "joint_rom_reference.csv elbow flexion/extension NW_AAOS",
        );
        self.b.add_point(&format!("{side}_elbow"), e1, ejc);
        let f1 = self.dof(
            format!("{side}_forearm_pronation"),
            Some(e1),
            ejc,
            side_axis(-DVec3::Z, s),
            -80.0,
            80.0,
            0.0,
            "joint_rom_reference.csv forearm pronation/supination NW_AAOS",
        );
        self.b.add_segment(&format!("{side}_forearm"), f1);
        self.body(f1, t.forearm, ejc, wjc, DVec3::X, 1.0);
        self.b.add_point(&format!("{side}_wrist"), f1, wjc);
        // Wrist (AAOS): flexion 80, extension 70, radial deviation 20, ulnar deviation 30.
        let w1 = self.dof(
            format!("{side}_wrist_flexion"),
            Some(f1),
            wjc,
            side_axis(-DVec3::X, s),
            -70.0,
            80.0,
            0.0,
            "joint_rom_reference.csv wrist flexion/extension NW_AAOS",
        );
        let w2 = self.dof(
            format!("{side}_wrist_radial_deviation"),
            Some(w1),
            wjc,
            -DVec3::Y,
            -30.0,
            20.0,
            0.0,
            "joint_rom_reference.csv wrist radial/ulnar_deviation NW_AAOS",
        );
        self.b.add_segment(&format!("{side}_hand"), w2);
        self.hand(side, s, w2, wjc);
        // Arm spheres.
        for (f, r) in [(0.25, 0.027), (0.65, 0.024)] {
            self.b.add_sphere(s3, sjc.lerp(ejc, f), r * h);
        }
        for (f, r) in [(0.25, 0.022), (0.70, 0.018)] {
            self.b.add_sphere(f1, ejc.lerp(wjc, f), r * h);
        }
        Ok(())
    }

    /// The 25-DOF hand of the founding paper (Fig. 2) on wrist joint `wrist`, built from HL and
    /// HB with Buchholz et al. 1992 coefficients.
    fn hand(&mut self, side: &str, s: f64, wrist: usize, wjc: DVec3) {
        let hl = self.a.hand_length_m;
        let hb = self.a.hand_breadth_m;
        let t = self.table;
        // Hand directions for the left hand in the zero posture, mirrored per side below.
        let u = -DVec3::Z; // axial, towards the fingertips
        let r = DVec3::X; // radial, towards the thumb
        let pal = -DVec3::Y; // palmar, out of the palm (medial for the hanging left arm)
        let pos = |axial: f64, radial: f64, palmar: f64| {
            wjc + side_point(u * axial + r * radial + pal * palmar, s)
        };
        let ax = |a: DVec3| side_axis(a, s);
        // de Leva hand: WJC to MET3 (the middle MCP, 0.446 HL); see `body_with_parts` at the end.
        let met3 = pos(0.446 * hl, 0.0, 0.0);
        let mut digits: Vec<(usize, DVec3, DVec3, f64)> = Vec::new();
        let digit_radius = 0.09 * hb;
        let palm = pos(0.25 * hl, 0.0, 0.12 * hb);
        self.b.add_point(&format!("{side}_palm"), wrist, palm);
        self.b.add_sphere(wrist, pos(0.25 * hl, 0.0, 0.0), 0.4 * hb);
        let sancho = |d: &str, j: &str| format!("hand_joint_rom.csv {d} {j} SANCHO");
        // Fingers II-V: (name, CMC position, MCP position, phalanx lengths, abduction sign,
        // CMC DOF ranges (flexion, abduction) when the CMC moves, MCP abduction range, DIP range).
        // MCP positions: hand_joint_locations_buchholz1992.csv (axial x HL, radio-ulnar x HB);
        // CMC positions: same file, Sancho/Pena model rows; phalanx lengths:
        // hand_segment_lengths_buchholz1992.csv.
        /// (lower deg, upper deg, source)
        type Range = (f64, f64, String);
        struct Finger {
            name: &'static str,
            cmc: (f64, f64),
            mcp: (f64, f64),
            phalanges: [f64; 3],
            abd_sign: f64,
            cmc_ranges: Option<(Range, Range)>,
            mcp_abd: (f64, f64),
            dip: (f64, f64),
        }
        let fingers = [
            Finger {
                name: "index",
                cmc: (0.073, 0.126),
                mcp: (0.447, 0.251),
                phalanges: [0.245, 0.143, 0.097],
                abd_sign: 1.0,
                cmc_ranges: None,
                mcp_abd: (-15.0, 42.0),
                dip: (-10.0, 90.0),
            },
            Finger {
                name: "middle",
                cmc: (0.073, 0.0),
                mcp: (0.446, 0.0),
                phalanges: [0.266, 0.170, 0.108],
                abd_sign: 1.0,
                cmc_ranges: None,
                mcp_abd: (-8.0, 35.0),
                dip: (-10.0, 90.0),
            },
            Finger {
                name: "ring",
                cmc: (0.073, -0.129),
                mcp: (0.409, -0.206),
                phalanges: [0.244, 0.165, 0.107],
                abd_sign: -1.0,
                cmc_ranges: Some((
                    (0.0, 15.0, sancho("ring", "CMC flex_ext")),
                    (
                        0.0,
                        10.0,
                        "hand_joint_rom.csv ring CMC abd_add PENA_ORIG (SANCHO gives 0..0)"
                            .to_owned(),
                    ),
                )),
                mcp_abd: (-14.0, 20.0),
                dip: (-20.0, 90.0),
            },
            Finger {
                name: "little",
                cmc: (0.073, -0.223),
                mcp: (0.368, -0.402),
                phalanges: [0.204, 0.117, 0.093],
                abd_sign: -1.0,
                cmc_ranges: Some((
                    (0.0, 30.0, sancho("little", "CMC flex_ext")),
                    (
                        0.0,
                        20.0,
                        "hand_joint_rom.csv little CMC abd_add PENA_ORIG (SANCHO gives 0..0)"
                            .to_owned(),
                    ),
                )),
                mcp_abd: (-40.0, 30.0),
                dip: (-30.0, 90.0),
            },
        ];
        // Flexion turns the fingertip towards the palm: axis -r on the left hand; abduction
        // turns it radially (index, middle: axis -Y) or ulnarly (ring, little: axis +Y).
        let flex_axis = ax(-r);
        for f in fingers {
            let abd_axis = DVec3::new(0.0, -f.abd_sign, 0.0);
            let mut parent = wrist;
            if let Some(((flo, fhi, fsrc), (alo, ahi, asrc))) = f.cmc_ranges {
                let cmc = pos(f.cmc.0 * hl, f.cmc.1 * hb, 0.0);
                let j1 = self.dof(
                    format!("{side}_{}_cmc_flexion", f.name),
                    Some(parent),
                    cmc,
                    flex_axis,
                    flo,
                    fhi,
                    0.1 * (fhi - flo),
                    &fsrc,
                );
                let j2 = self.dof(
                    format!("{side}_{}_cmc_abduction", f.name),
                    Some(j1),
                    cmc,
                    abd_axis,
                    alo,
                    ahi,
                    0.1 * (ahi - alo),
                    &asrc,
                );
                self.b
                    .add_segment(&format!("{side}_{}_metacarpal", f.name), j2);
                parent = j2;
            }
            let mcp = pos(f.mcp.0 * hl, f.mcp.1 * hb, 0.0);
            let [l1, l2, l3] = f.phalanges.map(|c| c * hl);
            let pip = mcp + side_point(u * l1, s);
            let dip = pip + side_point(u * l2, s);
            let tip = dip + side_point(u * l3, s);
            let m1 = self.dof(
                format!("{side}_{}_mcp_flexion", f.name),
                Some(parent),
                mcp,
                flex_axis,
                0.0,
                90.0,
                15.0,
                &sancho(f.name, "MCP flex_ext"),
            );
            let m2 = self.dof(
                format!("{side}_{}_mcp_abduction", f.name),
                Some(m1),
                mcp,
                abd_axis,
                f.mcp_abd.0,
                f.mcp_abd.1,
                0.0,
                &sancho(f.name, "MCP abd_add"),
            );
            self.b
                .add_segment(&format!("{side}_{}_proximal", f.name), m2);
            let p1 = self.dof(
                format!("{side}_{}_pip_flexion", f.name),
                Some(m2),
                pip,
                flex_axis,
                0.0,
                100.0,
                15.0,
                &sancho(f.name, "PIP flex_ext"),
            );
            self.b.add_segment(&format!("{side}_{}_middle", f.name), p1);
            let d1 = self.dof(
                format!("{side}_{}_dip_flexion", f.name),
                Some(p1),
                dip,
                flex_axis,
                f.dip.0,
                f.dip.1,
                10.0,
                &sancho(f.name, "DIP flex_ext"),
            );
            self.b.add_segment(&format!("{side}_{}_distal", f.name), d1);
            self.b.add_point(&format!("{side}_{}_tip", f.name), d1, tip);
            digits.extend([
                (m2, mcp, pip, digit_radius),
                (p1, pip, dip, digit_radius),
                (d1, dip, tip, digit_radius),
            ]);
        }
        // Thumb (I): CMC at 0.073 HL axial, 0.196 HB radial; metacarpal 0.251 HL, proximal 0.196,
        // distal 0.158. In the zero posture it points distally, radially and palmarwards;
        // flexion moves it across the palm (ulnarwards), abduction away from the palm.
        let cmc = pos(0.073 * hl, 0.196 * hb, 0.0);
        let d_left = (u + r * 0.45 + pal * 0.45).normalize();
        let flex_left = d_left.cross(-r).normalize();
        let mut abd_left = d_left.cross(flex_left).normalize();
        if abd_left.cross(d_left).dot(pal) < 0.0 {
            abd_left = -abd_left;
        }
        let d = side_point(d_left, s);
        let (fa, aa) = (ax(flex_left), ax(abd_left));
        let mcp = cmc + d * (0.251 * hl);
        let ip = mcp + d * (0.196 * hl);
        let tip = ip + d * (0.158 * hl);
        let t1 = self.dof(
            format!("{side}_thumb_cmc_flexion"),
            Some(wrist),
            cmc,
            fa,
            -25.0,
            35.0,
            0.0,
            &sancho("thumb", "CMC flex_ext"),
        );
        let t2 = self.dof(
            format!("{side}_thumb_cmc_abduction"),
            Some(t1),
            cmc,
            aa,
            -30.0,
            60.0,
            0.0,
            &sancho("thumb", "CMC abd_add"),
        );
        self.b.add_segment(&format!("{side}_thumb_metacarpal"), t2);
        let t3 = self.dof(
            format!("{side}_thumb_mcp_flexion"),
            Some(t2),
            mcp,
            fa,
            -10.0,
            80.0,
            0.0,
            &sancho("thumb", "MCP flex_ext"),
        );
        let t4 = self.dof(
            format!("{side}_thumb_mcp_abduction"),
            Some(t3),
            mcp,
            aa,
            -30.0,
            60.0,
            0.0,
            &sancho("thumb", "MCP abd_add"),
        );
        self.b.add_segment(&format!("{side}_thumb_proximal"), t4);
        let t5 = self.dof(
            format!("{side}_thumb_ip_flexion"),
            Some(t4),
            ip,
            fa,
            -15.0,
            80.0,
            0.0,
            &sancho("thumb", "IP flex_ext"),
        );
        self.b.add_segment(&format!("{side}_thumb_distal"), t5);
        self.b.add_point(&format!("{side}_thumb_tip"), t5, tip);
        digits.extend([
            (t2, cmc, mcp, digit_radius),
            (t4, mcp, ip, digit_radius),
            (t5, ip, tip, digit_radius),
        ]);
        // Project choice (no table gives it): the thumb and fingers carry a quarter of the hand.
        self.body_with_parts(wrist, t.hand, wjc, met3, side_point(r, s), &digits, 0.25);
    }

    fn leg(&mut self, side: &str, s: f64, pelvis: usize) {
        let h = self.h;
        let t = self.table;
        let y = frac::HIP_HALF_SPACING;
        let pt = |x: f64, z: f64| side_point(DVec3::new(x, y, z) * h, s);
        let hjc = pt(0.0, frac::HIP);
        let kjc = pt(0.0, frac::KNEE);
        let ajc = pt(0.0, frac::ANKLE);
        self.b.add_point(&format!("{side}_hip"), pelvis, hjc);
        self.b
            .add_point(&format!("{side}_ischium"), pelvis, pt(-0.03, 0.49));
        // Hip (VA 38 CFR 4.71a): flexion 125, extension 30, abduction 45, adduction 25,
        // external rotation 60, internal rotation 40.
        let va = "joint_rom_reference.csv hip VA_CFR";
        let h1 = self.dof(
            format!("{side}_hip_flexion"),
            Some(pelvis),
            hjc,
            -DVec3::Y,
            -30.0,
            125.0,
            0.0,
            va,
        );
        let h2 = self.dof(
            format!("{side}_hip_abduction"),
            Some(h1),
            hjc,
            side_axis(DVec3::X, s),
            -25.0,
            45.0,
            0.0,
            va,
        );
        let h3 = self.dof(
            format!("{side}_hip_internal_rotation"),
            Some(h2),
            hjc,
            side_axis(-DVec3::Z, s),
            -60.0,
            40.0,
            0.0,
            va,
        );
        self.b.add_segment(&format!("{side}_thigh"), h3);
        self.body(h3, t.thigh, hjc, kjc, DVec3::X, 1.0);
        // Knee (VA): flexion 0..140.
        let k1 = self.dof(
            format!("{side}_knee_flexion"),
            Some(h3),
            kjc,
            DVec3::Y,
            0.0,
            140.0,
            0.0,
            "joint_rom_reference.csv knee flexion VA_CFR",
        );
        self.b.add_segment(&format!("{side}_shank"), k1);
        self.b.add_point(&format!("{side}_knee"), k1, kjc);
        self.body(k1, t.shank, kjc, ajc, DVec3::X, 1.0);
        // Ankle (VA): dorsiflexion 20, plantar flexion 45; subtalar (Merck): inversion 35,
        // eversion 25.
        let a1 = self.dof(
            format!("{side}_ankle_dorsiflexion"),
            Some(k1),
            ajc,
            -DVec3::Y,
            -45.0,
            20.0,
            0.0,
            "joint_rom_reference.csv ankle dorsiflexion/plantar_flexion VA_CFR",
        );
        self.b.add_point(&format!("{side}_ankle"), k1, ajc);
        let a2 = self.dof(
            format!("{side}_ankle_inversion"),
            Some(a1),
            ajc,
            side_axis(-DVec3::X, s),
            -25.0,
            35.0,
            0.0,
            "joint_rom_reference.csv foot inversion/eversion MERCK",
        );
        self.b.add_segment(&format!("{side}_foot"), a2);
        let heel = pt(-0.03, 0.0);
        let toe_tip = pt(-0.03 + frac::FOOT_LENGTH, 0.005);
        let mtp = pt(-0.03 + 0.72 * frac::FOOT_LENGTH, 0.012);
        self.b.add_point(&format!("{side}_heel"), a2, heel);
        self.b.add_point(&format!("{side}_ball"), a2, mtp);
        // The sole under the heads of the first (medial) and fifth (lateral) metatarsals, on the
        // floor at q = 0, 0.4 of the foot breadth to either side of the foot's axis: with the
        // heel, the contact triangle of a foot standing on the floor (project choice: the
        // breadth is Drillis & Contini's, the 0.4 keeps the points inside the forefoot sphere).
        let sole_x = -0.03 + 0.72 * frac::FOOT_LENGTH;
        let half = 0.4 * frac::FOOT_WIDTH;
        let sole = |dy: f64| side_point(DVec3::new(sole_x, y + dy, 0.0) * h, s);
        self.b
            .add_point(&format!("{side}_ball_medial"), a2, sole(-half));
        self.b
            .add_point(&format!("{side}_ball_lateral"), a2, sole(half));
        // Toes at the metatarsophalangeal joint (Merck toe MTP: flexion 30, extension 80).
        let t1 = self.dof(
            format!("{side}_toe_flexion"),
            Some(a2),
            mtp,
            DVec3::Y,
            -80.0,
            30.0,
            0.0,
            "joint_rom_reference.csv toe_MTP flexion/extension MERCK",
        );
        self.b.add_segment(&format!("{side}_toes"), t1);
        self.b.add_point(&format!("{side}_toe_tip"), t1, toe_tip);
        // Project choice (no table gives it): the toes carry a tenth of de Leva's foot.
        let toes = [(t1, mtp, toe_tip, 0.3 * frac::FOOT_WIDTH * h)];
        self.body_with_parts(a2, t.foot, heel, toe_tip, DVec3::Z, &toes, 0.1);
        // Leg spheres.
        for (f, r) in [(0.2, 0.045), (0.5, 0.04), (0.8, 0.033)] {
            self.b.add_sphere(h3, hjc.lerp(kjc, f), r * h);
        }
        for (f, r) in [(0.3, 0.03), (0.7, 0.025)] {
            self.b.add_sphere(k1, kjc.lerp(ajc, f), r * h);
        }
        self.b.add_sphere(a2, pt(-0.015, 0.022), 0.022 * h);
        // Forefoot sphere: about two thirds of the half foot breadth (foot_width 0.055 H).
        self.b
            .add_sphere(a2, pt(0.06, 0.018), frac::FOOT_WIDTH / 3.0 * h);
        self.b.add_sphere(t1, pt(0.105, 0.012), 0.011 * h);
    }
}
