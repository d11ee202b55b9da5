//! Muscle stress by NURBS finite elements (isogeometric analysis): the muscle's NURBS solid
//! is the mesh, its rational basis the interpolation of the displacement (the founding
//! paper's "NURBS-FEM", after Zhou & Lu 2005), a total Lagrangian Galerkin formulation of
//! finite-strain hyperelasticity with the Blemker (2005) muscle material ([`material`]).
//!
//! Pipeline: [`FemModel::new`] (solid -> quadrature data, sparsity pattern, fixed DOFs) ->
//! [`FemWorkspace`] (state and scratch, allocated once) -> [`solve`] (load stepping, Newton
//! with line search, sparse direct solves) -> [`output`] (stresses, muscle force).
//!
//! Near-incompressibility: by default the volumetric energy acts on each element's **mean
//! dilatation** `theta_e = (1/V_e) int_e J dV` (Simo, Taylor & Pister 1985, CMAME 51:177-208;
//! the three-field Hu-Washizu form with element-wise constant pressure and dilatation,
//! condensed element by element). A pointwise penalty `U(J)` with `kappa / mu = 2e4` locks
//! the displacement-only discretisation (the volume constraint is imposed at every
//! quadrature point); the mean dilatation imposes one constraint per element, which the
//! quadratic NURBS space can satisfy without locking, and it stays an energy method: the
//! tangent is the exact second derivative and symmetric.
//!
//! The pointwise form ([`Volumetric::Pointwise`]) serves compressible verification
//! problems, and the muscle solids with the reduced rule. There the mean dilatation's
//! weakness shows: the volume inside an element is held by nothing (the matrix term is
//! isochoric, the fibre term reads the fibre's stretch only), and on the activated
//! 2,000-control-point biceps `det F` ranges from 0.6 to 2.3 at the samples. The pointwise
//! penalty keeps it in 0.995-1.008 off the section's singular corners, and its tensions
//! agree with the mean dilatation's within 0.2 % (no locking shows on these axially
//! loaded solids). It is solved from the fibre-bundle prediction
//! ([`force_length::MuscleProblem::solve_state`]): from rest, its first load step fails.

pub mod discretise;
pub mod force_length;
pub mod fusiform;
pub mod material;
pub mod output;
mod solver;
mod split_ldlt;

pub use discretise::{Discretisation, Quadrature};
pub use material::MuscleMaterial;
pub use solver::{
    FemWorkspace, LoadCase, SolveReport, SolveStatus, assemble, solve, solve_with_load_steps,
};

use crate::nurbs::Solid;

/// Errors of the finite-element model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FemError {
    /// The geometry's parametrisation is singular or inverted at a quadrature point.
    #[error("invalid geometry: {0}")]
    InvalidGeometry(String),
    /// An argument is out of range.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// An unknown muscle name.
    #[error("unknown muscle {name:?}; known: {known}")]
    UnknownMuscle {
        /// The name given.
        name: String,
        /// Comma-separated known names.
        known: String,
    },
}

/// How the volumetric energy `U` is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Volumetric {
    /// `U(theta_e)` of the element's mean dilatation (default; see the module docs).
    #[default]
    MeanDilatation,
    /// `U(J)` at every quadrature point.
    Pointwise,
}

/// Solver options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FemOptions {
    /// Volumetric treatment.
    pub volumetric: Volumetric,
    /// Load steps to start with (each may be halved on failure).
    pub load_steps: usize,
    /// Most halvings of a failed load step.
    pub max_cuts: usize,
    /// Newton iterations per load step.
    pub max_newton: usize,
    /// Convergence: `|R_free| <= rtol * force scale` (the largest of the step's first
    /// residual, the reaction forces and the matrix's `mu V^(2/3)`).
    pub rtol: f64,
    /// Backtracking halvings of the line search.
    pub max_line_search: usize,
    /// Quadrature rule.
    pub quadrature: Quadrature,
    /// A chord iteration (the step from the last factorisation) is kept if it reduces the
    /// residual's norm to this fraction or less; `0` turns chord iterations off. The
    /// default, 0.3, is stricter than the 0.5 of Kelley's Shamanskii method (*Solving
    /// Nonlinear Equations with Newton's Method*, SIAM 2003, Sec. 2.3): on the activated
    /// muscle a chord step that only halves the residual often leaves the next Newton
    /// iterations slower.
    pub chord_ratio: f64,
    /// With the pointwise volumetric penalty, the chord steps are corrected by Broyden's
    /// updates of the steps taken since the last factorisation (the "good" Broyden method
    /// with the factorised tangent as its first Jacobian, see the solver's
    /// `chord_iteration`), and once one of them has been kept the next are kept if they
    /// reduce the residual's norm to this fraction or less; `0` turns the updates off.
    /// With the mean dilatation the element pressures and dilatations move with each step
    /// by their linearised update, which a secant condition on the displacements does not
    /// see, and the updates are not made.
    pub broyden_ratio: f64,
    /// Factorise the tangent's `L D L^T` in two domains side by side, one per thread (one-way
    /// dissection), where the machine has two threads or more and the tangent has a narrow
    /// separator near its middle (a long, thin solid) such that the larger domain's
    /// factorisation costs at most 3/4 of the whole's; otherwise, and with `false`, whole on
    /// one thread. The two give the same solves to round-off.
    pub split_factorisation: bool,
}

impl Default for FemOptions {
    fn default() -> Self {
        Self {
            volumetric: Volumetric::MeanDilatation,
            load_steps: 2,
            max_cuts: 6,
            max_newton: 25,
            rtol: 1e-9,
            max_line_search: 8,
            quadrature: Quadrature::Full,
            chord_ratio: 0.3,
            broyden_ratio: 0.7,
            split_factorisation: true,
        }
    }
}

/// The compiled model: geometry, quadrature data, material, fixed DOFs and the sparsity
/// pattern of the tangent (CSC, its lower triangle: the tangent is symmetric, and the
/// factorisations read that triangle only).
#[derive(Debug, Clone)]
pub struct FemModel {
    /// The solid (reference configuration).
    pub solid: Solid,
    /// Quadrature data.
    pub disc: Discretisation,
    /// Material.
    pub material: MuscleMaterial,
    /// Options.
    pub options: FemOptions,
    /// Parametric direction of the fibres.
    pub disc_fibre_dir: usize,
    /// Which of the `3 n_points` DOFs are prescribed (DOF `3 a + c` is component `c` of
    /// control point `a`).
    pub fixed: Vec<bool>,
    pub(crate) pattern: Pattern,
}

/// CSC sparsity pattern of the tangent's lower triangle, with the element-to-slot map, and
/// the full (both triangles) pattern for the symbolic analyses.
///
/// Column `(a, i)` (DOF `3 a + i`) holds the rows `(a, j)`, `j >= i`, then the three rows
/// of every coupled control point `b > a` in increasing order, so row `(b, j)` lies at
/// offset `3 q + j - i`, with `q` the position of `b` among `a`'s coupled points `>= a`
/// (`q = 0` for `b = a`).
#[derive(Debug, Clone)]
pub(crate) struct Pattern {
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// Per element, per local pair `(a, b)`: `q` of `conn[b]` in the columns of `conn[a]`
    /// if `conn[b] >= conn[a]`, else `u32::MAX` (the pair is stored in `conn[b]`'s columns).
    pub pos: Vec<u32>,
    /// The full pattern (both triangles, rows sorted) and, per full slot, the slot of the
    /// same entry or its transpose in the lower triangle.
    pub full_col_ptr: Vec<usize>,
    pub full_row_idx: Vec<usize>,
    pub full_to_lower: Vec<usize>,
    /// Slots with a fixed row or column, and the diagonal slots of fixed DOFs.
    pub bc_slots: Vec<usize>,
    pub bc_diag: Vec<usize>,
    /// Diagonal slots of all DOFs.
    pub diag: Vec<usize>,
    /// The assembly's parts, one per thread.
    pub parts: Vec<Part>,
}

/// A part of the assembly: a contiguous range of control points, whose residual rows and
/// tangent columns it writes, and every element that touches them (an element on the
/// border of two parts is computed by both, each scattering its own rows and columns).
#[derive(Debug, Clone)]
pub(crate) struct Part {
    pub points: std::ops::Range<usize>,
    pub elements: Vec<usize>,
    /// Per element of the solid: whether this part owns it (the first part that lists it),
    /// and so stores its element quantities.
    pub owns: Vec<bool>,
}

impl Part {
    /// Whether this part owns element `e`.
    pub fn owner_of(&self, e: usize) -> bool {
        self.owns[e]
    }
}

/// Threads of the assembly: the processor's, at most 8, and one for small models (fewer
/// than 64 elements per thread), where spawning costs more than it saves.
fn assembly_threads(n_elements: usize) -> usize {
    let hw = std::thread::available_parallelism().map_or(1, |n| n.get());
    hw.min(MAX_PARTS).min(n_elements / 64).max(1)
}

/// Most parts (threads) of the assembly.
pub(crate) const MAX_PARTS: usize = 8;

impl FemModel {
    /// Compiles a model of `solid` with fibres along parametric direction `fibre_dir` and
    /// the control points `fixed_points` fully fixed (all three components).
    pub fn new(
        solid: Solid,
        fibre_dir: usize,
        material: MuscleMaterial,
        options: FemOptions,
        fixed_points: &[usize],
    ) -> Result<Self, FemError> {
        let n = solid.n_points();
        let mut fixed = vec![false; 3 * n];
        for &a in fixed_points {
            if a >= n {
                return Err(FemError::InvalidInput(format!(
                    "fixed control point {a} of {n}"
                )));
            }
            for c in 0..3 {
                fixed[3 * a + c] = true;
            }
        }
        Self::with_fixed_dofs(solid, fibre_dir, material, options, fixed)
    }

    /// As [`Self::new`], with the fixed DOFs given one by one (`3 n_points` flags).
    pub fn with_fixed_dofs(
        solid: Solid,
        fibre_dir: usize,
        material: MuscleMaterial,
        options: FemOptions,
        fixed: Vec<bool>,
    ) -> Result<Self, FemError> {
        let disc = Discretisation::with_rule(&solid, fibre_dir, options.quadrature)?;
        if fixed.len() != 3 * disc.n_points {
            return Err(FemError::InvalidInput(
                "fixed DOF flags of the wrong length".into(),
            ));
        }
        let pattern = build_pattern(&disc, &fixed);
        Ok(Self {
            solid,
            disc,
            material,
            options,
            disc_fibre_dir: fibre_dir,
            fixed,
            pattern,
        })
    }

    /// Number of DOFs (`3 n_points`).
    pub fn n_dofs(&self) -> usize {
        3 * self.disc.n_points
    }

    /// `y = K x` for tangent values `values` in this model's pattern (the lower triangle of
    /// the symmetric tangent).
    pub fn tangent_times(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        let p = &self.pattern;
        for col in 0..self.n_dofs() {
            let xc = x[col];
            let mut acc = 0.0;
            for s in p.col_ptr[col]..p.col_ptr[col + 1] {
                let row = p.row_idx[s];
                y[row] += values[s] * xc;
                if row != col {
                    acc += values[s] * x[row];
                }
            }
            y[col] += acc;
        }
    }

    /// Control points on the boundary of the parametric cube (some index first or last).
    pub fn boundary_points(&self) -> Vec<usize> {
        let [nu, nv, nw] = self.solid.counts;
        let mut out = Vec::new();
        for k in 0..nw {
            for j in 0..nv {
                for i in 0..nu {
                    if i == 0 || j == 0 || k == 0 || i == nu - 1 || j == nv - 1 || k == nw - 1 {
                        out.push(self.solid.index([i, j, k]));
                    }
                }
            }
        }
        out
    }

    /// Displacement (m) at the reference quadrature point `iq` of the discretisation.
    pub fn displacement_at_qp(&self, u: &[f64], iq: usize) -> [f64; 3] {
        let d = &self.disc;
        let e = iq / d.n_qp;
        let mut out = [0.0; 3];
        for l in 0..d.n_local {
            let a = d.conn[e * d.n_local + l];
            let r = d.values[iq * d.n_local + l];
            for c in 0..3 {
                out[c] += r * u[3 * a + c];
            }
        }
        out
    }

    /// Non-zeros of the tangent matrix.
    pub fn nnz(&self) -> usize {
        self.pattern.row_idx.len()
    }

    /// Consistent nodal forces `f_a = int R_a b0 dV` of a body force per unit reference
    /// volume `b0(X)` (N/m^3), a `3 n_points` vector (N).
    pub fn body_force_vector(&self, b0: impl Fn([f64; 3]) -> [f64; 3]) -> Vec<f64> {
        let d = &self.disc;
        let mut f = vec![0.0; self.n_dofs()];
        for e in 0..d.n_elements {
            for q in 0..d.n_qp {
                let iq = e * d.n_qp + q;
                let b = b0(d.x_ref[iq]);
                for l in 0..d.n_local {
                    let a = d.conn[e * d.n_local + l];
                    let r = d.values[iq * d.n_local + l] * d.dv[iq];
                    for c in 0..3 {
                        f[3 * a + c] += r * b[c];
                    }
                }
            }
        }
        f
    }
}

fn build_pattern(d: &Discretisation, fixed: &[bool]) -> Pattern {
    let nl = d.n_local;
    let mut nb: Vec<Vec<usize>> = vec![Vec::new(); d.n_points];
    for e in 0..d.n_elements {
        let c = &d.conn[e * nl..(e + 1) * nl];
        for &a in c {
            nb[a].extend_from_slice(c);
        }
    }
    for v in &mut nb {
        v.sort_unstable();
        v.dedup();
    }
    let n = 3 * d.n_points;
    // Full pattern, then the lower triangle's.
    let mut full_col_ptr = Vec::with_capacity(n + 1);
    full_col_ptr.push(0);
    let mut full_row_idx = Vec::new();
    let mut col_ptr = Vec::with_capacity(n + 1);
    col_ptr.push(0);
    let mut row_idx = Vec::new();
    for a in 0..d.n_points {
        for i in 0..3 {
            for &b in &nb[a] {
                full_row_idx.extend_from_slice(&[3 * b, 3 * b + 1, 3 * b + 2]);
                if b >= a {
                    let first = if b == a { i } else { 0 };
                    row_idx.extend((first..3).map(|j| 3 * b + j));
                }
            }
            full_col_ptr.push(full_row_idx.len());
            col_ptr.push(row_idx.len());
        }
    }
    let lower_slot = |row: usize, col: usize| -> usize {
        let (r, c) = (row.max(col), row.min(col));
        let rows = &row_idx[col_ptr[c]..col_ptr[c + 1]];
        col_ptr[c] + rows.binary_search(&r).unwrap_or(0)
    };
    let mut full_to_lower = Vec::with_capacity(full_row_idx.len());
    for col in 0..n {
        for &row in &full_row_idx[full_col_ptr[col]..full_col_ptr[col + 1]] {
            full_to_lower.push(lower_slot(row, col));
        }
    }
    let mut pos = Vec::with_capacity(d.n_elements * nl * nl);
    for e in 0..d.n_elements {
        let c = &d.conn[e * nl..(e + 1) * nl];
        for &a in c {
            // `a`'s coupled points `>= a` start at its own position.
            let own = nb[a].binary_search(&a).unwrap_or(0);
            for &b in c {
                let q = if b >= a {
                    nb[a].binary_search(&b).unwrap_or(own) - own
                } else {
                    u32::MAX as usize
                };
                pos.push(q as u32);
            }
        }
    }
    let mut bc_slots = Vec::new();
    let mut bc_diag = Vec::new();
    let mut diag = Vec::with_capacity(n);
    for col in 0..n {
        for s in col_ptr[col]..col_ptr[col + 1] {
            let row = row_idx[s];
            if row == col {
                diag.push(s);
            }
            if fixed[row] || fixed[col] {
                bc_slots.push(s);
                if row == col {
                    bc_diag.push(s);
                }
            }
        }
    }
    let threads = assembly_threads(d.n_elements);
    let mut owned = vec![false; d.n_elements];
    let parts = (0..threads)
        .map(|t| {
            let points = t * d.n_points / threads..(t + 1) * d.n_points / threads;
            let elements: Vec<usize> = (0..d.n_elements)
                .filter(|&e| {
                    d.conn[e * nl..(e + 1) * nl]
                        .iter()
                        .any(|a| points.contains(a))
                })
                .collect();
            let mut owns = vec![false; d.n_elements];
            for &e in &elements {
                if !owned[e] {
                    owned[e] = true;
                    owns[e] = true;
                }
            }
            Part {
                points,
                elements,
                owns,
            }
        })
        .collect();
    Pattern {
        col_ptr,
        row_idx,
        pos,
        full_col_ptr,
        full_row_idx,
        full_to_lower,
        bc_slots,
        bc_diag,
        diag,
        parts,
    }
}

/// A unit cube `[0, L]^3` as a NURBS solid of degree `p` with `n` equal spans per direction
/// (optionally with its interior control points moved and weights changed, for patch tests).
pub fn block(size_m: [f64; 3], degree: usize, spans: [usize; 3]) -> Result<Solid, FemError> {
    let knots = [
        crate::nurbs::basis::open_uniform_knots(degree, spans[0]),
        crate::nurbs::basis::open_uniform_knots(degree, spans[1]),
        crate::nurbs::basis::open_uniform_knots(degree, spans[2]),
    ];
    let g: Vec<Vec<f64>> = knots
        .iter()
        .map(|k| crate::nurbs::basis::greville(degree, k))
        .collect();
    let mut pts = Vec::new();
    for &z in &g[2] {
        for &y in &g[1] {
            for &x in &g[0] {
                pts.push([x * size_m[0], y * size_m[1], z * size_m[2]]);
            }
        }
    }
    let w = vec![1.0; pts.len()];
    Solid::new([degree; 3], knots, &pts, &w).map_err(|e| FemError::InvalidGeometry(e.to_string()))
}
