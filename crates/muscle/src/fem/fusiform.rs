//! Fusiform muscle solids: a NURBS solid around the straight line from origin to insertion,
//! with a circular cross-section whose radius swells from the ends to the belly, and fibres
//! along the parametric direction `w` (the isocurves from origin to insertion).
//!
//! Cross-section: the rational quadratic disk on a 3 x 3 control net (the square's four edges
//! are exact 90-degree arcs, corner weights 1, edge-midpoint weights `cos 45`; Cottrell,
//! Hughes & Bazilevs, *Isogeometric Analysis*, 2009, Sec. 2.4), h-refined by knot insertion.
//! Along the axis: a quadratic B-spline with uniform knots whose control points sit at the
//! Greville abscissae (so the axial parametrisation is proportional to arc length), radius
//! `r(w) = r_end + (r_belly - r_end) sin(pi w)`.

use super::FemError;
use crate::nurbs::Solid;
use crate::nurbs::basis::{greville, open_uniform_knots};

/// Plain-geometry description of a fusiform muscle (points in any frame, m).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FusiformSpec {
    /// Origin (proximal end of the muscle belly), m.
    pub origin_m: [f64; 3],
    /// Insertion (distal end), m.
    pub insertion_m: [f64; 3],
    /// Radius of the belly's cross-section (m).
    pub belly_radius_m: f64,
    /// Radius at the two ends (m), `0 < end <= belly`.
    pub end_radius_m: f64,
    /// Knot spans across the section, per direction (>= 1).
    pub cross_spans: usize,
    /// Knot spans along the axis (>= 1).
    pub axial_spans: usize,
}

/// A built muscle solid with its end faces.
#[derive(Debug, Clone)]
pub struct MuscleSolid {
    /// The solid; parametric directions 0, 1 across, 2 along the fibres.
    pub solid: Solid,
    /// Control points of the origin face (`w = 0`).
    pub origin_face: Vec<usize>,
    /// Control points of the insertion face (`w = 1`).
    pub insertion_face: Vec<usize>,
    /// Unit axis from origin to insertion.
    pub axis: [f64; 3],
    /// Rest length (m).
    pub rest_length_m: f64,
    /// The spec it was built from.
    pub spec: FusiformSpec,
}

/// Parametric direction of the fibres in a [`MuscleSolid`].
pub const FIBRE_DIRECTION: usize = 2;

/// Builds the solid of `spec`.
pub fn build_fusiform(spec: &FusiformSpec) -> Result<MuscleSolid, FemError> {
    let d = [
        spec.insertion_m[0] - spec.origin_m[0],
        spec.insertion_m[1] - spec.origin_m[1],
        spec.insertion_m[2] - spec.origin_m[2],
    ];
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let finite = spec
        .origin_m
        .iter()
        .chain(&spec.insertion_m)
        .all(|v| v.is_finite());
    if !finite || len <= 1e-6 {
        return Err(FemError::InvalidInput(
            "origin and insertion must be finite and distinct".into(),
        ));
    }
    let radii_ok = spec.belly_radius_m > 0.0
        && spec.end_radius_m > 0.0
        && spec.end_radius_m <= spec.belly_radius_m
        && spec.belly_radius_m.is_finite();
    if !radii_ok {
        return Err(FemError::InvalidInput(
            "radii must satisfy 0 < end radius <= belly radius".into(),
        ));
    }
    if spec.cross_spans == 0
        || spec.axial_spans == 0
        || spec.cross_spans > 64
        || spec.axial_spans > 512
    {
        return Err(FemError::InvalidInput(
            "cross spans must be in 1..=64 and axial spans in 1..=512".into(),
        ));
    }
    let e3 = [d[0] / len, d[1] / len, d[2] / len];
    // A unit vector not parallel to the axis, then e1 = its normalised rejection, e2 = e3 x e1.
    let helper = if e3[2].abs() < 0.9 {
        [0.0, 0.0, 1.0]
    } else {
        [1.0, 0.0, 0.0]
    };
    let dot = helper[0] * e3[0] + helper[1] * e3[1] + helper[2] * e3[2];
    let mut e1 = [
        helper[0] - dot * e3[0],
        helper[1] - dot * e3[1],
        helper[2] - dot * e3[2],
    ];
    let n1 = (e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]).sqrt();
    e1 = [e1[0] / n1, e1[1] / n1, e1[2] / n1];
    let e2 = [
        e3[1] * e1[2] - e3[2] * e1[1],
        e3[2] * e1[0] - e3[0] * e1[2],
        e3[0] * e1[1] - e3[1] * e1[0],
    ];
    // Unit disk on a 3x3 net (i along u, j along v).
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let s2 = std::f64::consts::SQRT_2;
    let disk: [[([f64; 2], f64); 3]; 3] = [
        // j = 0 (v = 0)
        [([-c, -c], 1.0), ([0.0, -s2], c), ([c, -c], 1.0)],
        [([-s2, 0.0], c), ([0.0, 0.0], 1.0), ([s2, 0.0], c)],
        [([-c, c], 1.0), ([0.0, s2], c), ([c, c], 1.0)],
    ];
    let kw = open_uniform_knots(2, spec.axial_spans);
    let gw = greville(2, &kw);
    let mut pts = Vec::new();
    let mut wts = Vec::new();
    for &w in &gw {
        let r = spec.end_radius_m
            + (spec.belly_radius_m - spec.end_radius_m) * (std::f64::consts::PI * w).sin();
        let o = [
            spec.origin_m[0] + w * d[0],
            spec.origin_m[1] + w * d[1],
            spec.origin_m[2] + w * d[2],
        ];
        for row in &disk {
            for &(xy, wt) in row {
                pts.push([
                    o[0] + r * (xy[0] * e1[0] + xy[1] * e2[0]),
                    o[1] + r * (xy[0] * e1[1] + xy[1] * e2[1]),
                    o[2] + r * (xy[0] * e1[2] + xy[1] * e2[2]),
                ]);
                wts.push(wt);
            }
        }
    }
    let k2 = vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
    let mut solid = Solid::new([2, 2, 2], [k2.clone(), k2, kw], &pts, &wts)
        .map_err(|e| FemError::InvalidGeometry(e.to_string()))?;
    for dir in 0..2 {
        solid
            .refine_uniform(dir, spec.cross_spans - 1)
            .map_err(|e| FemError::InvalidGeometry(e.to_string()))?;
    }
    let [nu, nv, nw] = solid.counts;
    let mut origin_face = Vec::with_capacity(nu * nv);
    let mut insertion_face = Vec::with_capacity(nu * nv);
    for j in 0..nv {
        for i in 0..nu {
            origin_face.push(solid.index([i, j, 0]));
            insertion_face.push(solid.index([i, j, nw - 1]));
        }
    }
    Ok(MuscleSolid {
        solid,
        origin_face,
        insertion_face,
        axis: e3,
        rest_length_m: len,
        spec: *spec,
    })
}

/// A named muscle of the catalogue: its belly length and cross-section.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MuscleEntry {
    /// Name used on the command line.
    pub name: &'static str,
    /// Optimal fibre length (m), taken as the belly length.
    pub optimal_fibre_length_m: f64,
    /// Maximum isometric force (N).
    pub max_isometric_force_n: f64,
}

/// Muscles with fusiform solids: optimal fibre lengths and maximum isometric forces of the
/// OpenSim arm26 model (Holzbaur, Murray & Delp 2005, Ann Biomed Eng 33:829-840; values as
/// recorded in the project's `data/upper_limb_elbow_forearm_muscles.csv`).
pub const MUSCLES: [MuscleEntry; 4] = [
    MuscleEntry {
        name: "biceps_long",
        optimal_fibre_length_m: 0.1157,
        max_isometric_force_n: 624.3,
    },
    MuscleEntry {
        name: "biceps_short",
        optimal_fibre_length_m: 0.1321,
        max_isometric_force_n: 435.56,
    },
    MuscleEntry {
        name: "brachialis",
        optimal_fibre_length_m: 0.0858,
        max_isometric_force_n: 987.26,
    },
    MuscleEntry {
        name: "triceps_long",
        optimal_fibre_length_m: 0.134,
        max_isometric_force_n: 798.52,
    },
];

/// Ratio of the end radius to the belly radius of the catalogue's solids.
pub const END_RADIUS_RATIO: f64 = 0.7;

impl MuscleEntry {
    /// Looks a muscle up by name.
    pub fn by_name(name: &str) -> Result<Self, FemError> {
        MUSCLES
            .iter()
            .copied()
            .find(|m| m.name == name)
            .ok_or_else(|| FemError::UnknownMuscle {
                name: name.to_string(),
                known: MUSCLES
                    .iter()
                    .map(|m| m.name)
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Physiological cross-sectional area (m^2) at the project's specific tension of
    /// 600 kPa (`F_max / 600 kPa`, the founding paper's relation).
    pub fn pcsa_m2(&self) -> f64 {
        self.max_isometric_force_n / crate::SPECIFIC_TENSION_PA
    }

    /// A spec for this muscle hanging along -Z from the origin at (0, 0, 0): belly length
    /// = optimal fibre length, belly cross-section area = PCSA, end radius
    /// [`END_RADIUS_RATIO`] of the belly's.
    pub fn spec(&self, cross_spans: usize, axial_spans: usize) -> FusiformSpec {
        let r = (self.pcsa_m2() / std::f64::consts::PI).sqrt();
        FusiformSpec {
            origin_m: [0.0, 0.0, 0.0],
            insertion_m: [0.0, 0.0, -self.optimal_fibre_length_m],
            belly_radius_m: r,
            end_radius_m: END_RADIUS_RATIO * r,
            cross_spans,
            axial_spans,
        }
    }
}
