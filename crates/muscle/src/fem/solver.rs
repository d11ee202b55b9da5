//! Assembly of the residual and tangent, and the load-stepped Newton-Raphson solver.
//!
//! Residual (total Lagrangian, reference configuration):
//! `R_ai = int P_iK dR_a/dX_K dV + [p_e int cof(F)_iK dR_a/dX_K dV] - t f_ext`,
//! tangent `K = dR/du` (exact, symmetric). With the mean-dilatation volumetric form the
//! element pressure `p_e` and dilatation `theta_e` are unknowns of their own (the
//! three-field form of Simo, Taylor & Pister 1985, condensed element by element, see
//! `assemble_part`): in a Newton iterate that violates incompressibility to second order,
//! the pressure is the linearised one, not `kappa` times the violation, so the tangent's
//! pressure term stays physical. Sparse storage: the CSC pattern of the model is fixed, each
//! element's 3x3 blocks go straight to their slots (no triplets per iteration); the symbolic
//! factorisation is computed once and reused, and the numeric one is `L D L^T`, which serves
//! the indefinite tangents of the activated muscle (soft modes near the solution) as well as
//! the positive definite ones.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::cholesky::{
    LdltRef, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Par, Side};

use super::material::{Mat3, Tangent, add_d2j, cofactor, det3, piola_and_tangent};
use super::split_ldlt::{self, SplitLdlt};
use super::{FemModel, MAX_PARTS, Part, Volumetric};

/// Target of a solve: prescribed displacements, activation, external load factor.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadCase {
    /// Displacements (m) of all `3 n_points` DOFs; only the fixed ones are used.
    pub prescribed_m: Vec<f64>,
    /// Activation in [0, 1], uniform over the solid.
    pub activation: f64,
    /// Factor on the external force vector [`FemWorkspace::f_ext`].
    pub load_factor: f64,
}

/// Outcome of a solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum SolveStatus {
    /// Every load step converged.
    Converged,
    /// A load step did not converge after all step halvings.
    NotConverged,
    /// Inputs out of range (activation outside [0, 1], wrong lengths, non-finite values).
    InvalidInput,
}

/// Solver statistics.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SolveReport {
    /// Outcome.
    pub status: SolveStatus,
    /// Accepted load steps.
    pub load_steps: usize,
    /// Newton iterations (tangent assemblies and factorisations) of each accepted step.
    pub iterations_per_step: Vec<usize>,
    /// Chord iterations (residual assemblies and solves with the last factorisation) of
    /// each accepted step.
    pub chord_iterations_per_step: Vec<usize>,
    /// Free-DOF residual norms (N) of the last accepted step, one per iteration, the
    /// first being the residual after the step's first Newton update.
    pub last_step_residuals: Vec<f64>,
    /// Final free-DOF residual norm (N).
    pub residual_n: f64,
    /// Load-step halvings.
    pub cuts: usize,
    /// Residual norms (N) of the last failed attempt of a step (empty if none failed).
    pub failed_step_residuals: Vec<f64>,
    /// Steps that used the LU fallback (tangent not positive definite).
    pub lu_factorisations: usize,
    /// Iterations whose exact tangent was not positive definite and that used the tangent
    /// without the pressure's geometric term instead.
    pub modified_tangents: usize,
    /// Factorisations with a Levenberg-Marquardt diagonal shift.
    pub shifted_factorisations: usize,
    /// Iterations whose exact tangent was indefinite, solved by `L D L^T`.
    pub indefinite_factorisations: usize,
}

impl SolveReport {
    /// Total Newton iterations.
    pub fn newton_iterations(&self) -> usize {
        self.iterations_per_step.iter().sum()
    }

    /// Total chord iterations.
    pub fn chord_iterations(&self) -> usize {
        self.chord_iterations_per_step.iter().sum()
    }
}

/// State and scratch of a model, allocated once.
pub struct FemWorkspace {
    /// Displacements of the control points (m), `3 n_points`.
    pub u: Vec<f64>,
    /// Current activation.
    pub activation: f64,
    /// Current external load factor.
    pub load_factor: f64,
    /// External forces at load factor 1 (N), `3 n_points` (zero by default).
    pub f_ext: Vec<f64>,
    /// Residual `f_int - t f_ext` of the last assembly (N); at fixed DOFs it is the
    /// reaction of the supports on the solid.
    pub residual: Vec<f64>,
    /// Tangent values in the model's CSC pattern (its lower triangle).
    pub values: Vec<f64>,
    /// The lower triangle's pattern (of `values`) and the full one (for the symbolic
    /// analyses and LU).
    symbolic: SymbolicSparseColMat<usize>,
    full_symbolic: SymbolicSparseColMat<usize>,
    cholesky: Cholesky,
    lu: Option<SymbolicLu<usize>>,
    scratch: Vec<ElementScratch>,
    du: Vec<f64>,
    u_trial: Vec<f64>,
    r_trial: Vec<f64>,
    ddu: Vec<f64>,
    rhs: Vec<f64>,
    /// Element dilatations `theta_e` and pressures `p_e` of the three-field form (mean
    /// dilatation only), and their trial values.
    theta: Vec<f64>,
    pressure: Vec<f64>,
    theta_trial: Vec<f64>,
    pressure_trial: Vec<f64>,
    d_theta: Vec<f64>,
    d_pressure: Vec<f64>,
    /// The steps taken since the last factorisation (the Newton step, then the accepted
    /// chord steps), [`BROYDEN_STEPS`] at most: Broyden's updates of the chord iteration.
    broyden: Vec<Vec<f64>>,
    broyden_len: usize,
}

/// Most steps of Broyden's updates kept ([`chord_iteration`]); past them the chord iterations
/// go on without the updates.
const BROYDEN_STEPS: usize = 8;

/// The sparse Cholesky factorisation, symbolic part computed once: the fill-reducing
/// ordering is the better (fewer non-zeros in `L`) of approximate minimum degree and the
/// model's own control-point order, which is banded for the long, thin muscle solids (the
/// axial index varies slowest). `L`'s values and the scratch are allocated here, once.
/// Where the tangent splits into two domains at a narrow separator and the larger domain's
/// factorisation costs at most 3/4 of the whole's, `L D L^T` runs on the two domains side
/// by side ([`SplitLdlt`]).
struct Cholesky {
    symbolic: Option<SymbolicCholesky<usize>>,
    split: Option<SplitLdlt>,
    l_values: Vec<f64>,
    /// Which factors `l_values` holds, if any.
    factored: Option<Factored>,
    stack: MemBuffer,
    /// Right-hand side, residual and scratch of the iterative refinement.
    b: Vec<f64>,
    r: Vec<f64>,
    t: Vec<f64>,
}

impl Cholesky {
    /// For the full (both triangles) pattern `a` of a matrix whose values are stored as
    /// its lower triangle, `full_to_lower` mapping `a`'s slots to the stored ones.
    fn new(a: &SymbolicSparseColMat<usize>, full_to_lower: &[usize], allow_split: bool) -> Self {
        let candidates = [SymmetricOrdering::Amd, SymmetricOrdering::Identity]
            .into_iter()
            .filter_map(|ord| {
                factorize_symbolic_cholesky(a.as_ref(), Side::Lower, ord, Default::default()).ok()
            });
        let symbolic = candidates.min_by_key(|s| s.len_val());
        let (l_values, stack) = match &symbolic {
            Some(s) => {
                let req = s
                    .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
                    .or(s.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()))
                    .or(s.solve_in_place_scratch::<f64>(1, Par::Seq));
                (vec![0.0; s.len_val()], MemBuffer::new(req))
            }
            None => (Vec::new(), MemBuffer::new(StackReq::EMPTY)),
        };
        let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
        // Split where the larger domain's factorisation costs at most 3/4 of the whole's.
        let split = match &symbolic {
            Some(whole) if allow_split && threads >= 2 => SplitLdlt::new(
                a.col_ptr(),
                a.row_idx(),
                full_to_lower,
                split_ldlt::MIN_DOFS,
            )
            .filter(|s| s.largest_domain_flops() <= 0.75 * split_ldlt::flops(whole)),
            _ => None,
        };
        let n = a.nrows();
        Self {
            symbolic,
            split,
            l_values,
            factored: None,
            stack,
            b: vec![0.0; n],
            r: vec![0.0; n],
            t: vec![0.0; n],
        }
    }

    /// Factorises `a` and solves `a x = rhs` in place; `false` if `a` is not numerically
    /// positive definite (then `rhs` is unchanged).
    fn factor_solve(&mut self, a: SparseColMatRef<'_, usize, f64>, rhs: &mut [f64]) -> bool {
        let Some(sym) = &self.symbolic else {
            return false;
        };
        self.factored = None;
        if sym
            .factorize_numeric_llt(
                &mut self.l_values,
                a,
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut self.stack),
                Default::default(),
            )
            .is_err()
        {
            return false;
        }
        self.factored = Some(Factored::Llt);
        self.solve_again(rhs)
    }

    /// Solves with the factors of the last successful [`Self::factor_solve`] or
    /// [`Self::factor_solve_ldlt`] (whichever ran last), in place; `false` if there are none.
    fn solve_again(&mut self, rhs: &mut [f64]) -> bool {
        let (Some(sym), Some(kind)) = (&self.symbolic, self.factored) else {
            return false;
        };
        let n = rhs.len();
        let stack = MemStack::new(&mut self.stack);
        match (kind, &mut self.split) {
            (Factored::Llt, _) => LltRef::new(sym, &self.l_values).solve_in_place_with_conj(
                Conj::No,
                faer::MatMut::from_column_major_slice_mut(rhs, n, 1),
                Par::Seq,
                stack,
            ),
            (Factored::Ldlt, _) => LdltRef::new(sym, &self.l_values).solve_in_place_with_conj(
                Conj::No,
                faer::MatMut::from_column_major_slice_mut(rhs, n, 1),
                Par::Seq,
                stack,
            ),
            (Factored::Split, Some(split)) => split.solve(rhs),
            (Factored::Split, None) => return false,
        }
        true
    }

    /// Factorises `a` by `L D L^T` without pivoting and solves `a x = rhs` in place, for a
    /// symmetric matrix that may be indefinite (a tangent with a few soft modes of negative
    /// curvature). Returns the number of negative pivots (the matrix's negative eigenvalues,
    /// by Sylvester's law of inertia), or `None` if a pivot vanishes or the solve is
    /// inaccurate. Without pivoting the factors of an indefinite matrix can lose accuracy,
    /// so where a pivot is negative the solution's residual is checked and, if need be,
    /// improved by iterative refinement.
    fn factor_solve_ldlt(
        &mut self,
        a: SparseColMatRef<'_, usize, f64>,
        rhs: &mut [f64],
    ) -> Option<usize> {
        self.factored = None;
        let negative = if let Some(split) = &mut self.split {
            let negative = split.factor(a.val())?;
            self.factored = Some(Factored::Split);
            negative
        } else {
            let sym = self.symbolic.as_ref()?;
            sym.factorize_numeric_ldlt(
                &mut self.l_values,
                a,
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut self.stack),
                Default::default(),
            )
            .ok()?;
            self.factored = Some(Factored::Ldlt);
            count_negative_pivots(sym, &self.l_values)
        };
        // With no negative pivot the matrix is positive definite, and `L D L^T` without
        // pivoting is then as stable as Cholesky (Higham, *Accuracy and Stability of
        // Numerical Algorithms*, 2nd ed., 2002, Sec. 10.1): the check is for the
        // indefinite case.
        if negative == 0 {
            self.solve_again(rhs);
            return Some(0);
        }
        self.b.copy_from_slice(rhs);
        self.solve_again(rhs);
        let (col_ptr, row_idx, val) = (a.col_ptr(), a.row_idx(), a.val());
        let b_norm = self.b.iter().map(|v| v * v).sum::<f64>().sqrt();
        let mut accurate = false;
        for _ in 0..3 {
            symmetric_residual(
                col_ptr,
                row_idx,
                val,
                rhs,
                &self.b,
                &mut self.r,
                &mut self.t,
            );
            let r_norm = self.r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if r_norm <= 1e-10 * b_norm {
                accurate = true;
                break;
            }
            let mut r = std::mem::take(&mut self.r);
            self.solve_again(&mut r);
            for (x, d) in rhs.iter_mut().zip(&r) {
                *x += d;
            }
            self.r = r;
        }
        if !accurate {
            self.factored = None;
            return None;
        }
        Some(negative)
    }
}

/// `r = b - A x` for a symmetric `A` stored as its lower triangle (CSC): `A x` is the
/// product with the stored columns (a gather into row `j` of the upper triangle, column
/// `j` read as row `j`) plus that with the strictly lower triangle (a scatter), the two on
/// two threads, the scatter into the scratch `t`.
fn symmetric_residual(
    col_ptr: &[usize],
    row_idx: &[usize],
    val: &[f64],
    x: &[f64],
    b: &[f64],
    r: &mut [f64],
    t: &mut [f64],
) {
    rayon_core::join(
        || {
            t.iter_mut().for_each(|v| *v = 0.0);
            for (col, &xc) in x.iter().enumerate() {
                for s in col_ptr[col]..col_ptr[col + 1] {
                    let row = row_idx[s];
                    if row != col {
                        t[row] += val[s] * xc;
                    }
                }
            }
        },
        || {
            for (col, ri) in r.iter_mut().enumerate() {
                let mut acc = b[col];
                for s in col_ptr[col]..col_ptr[col + 1] {
                    acc -= val[s] * x[row_idx[s]];
                }
                *ri = acc;
            }
        },
    );
    for (ri, ti) in r.iter_mut().zip(t.iter()) {
        *ri -= ti;
    }
}

/// The kind of factors held by [`Cholesky`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Factored {
    Llt,
    Ldlt,
    /// `L D L^T` of the two domains and the separator ([`SplitLdlt`]).
    Split,
}

/// Negative entries of `D` in the `L D L^T` factors `l_values` (faer stores `D` on the
/// diagonal of each column, simplicial, or of each supernode's diagonal block).
fn count_negative_pivots(sym: &SymbolicCholesky<usize>, l_values: &[f64]) -> usize {
    match sym.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            let col_ptr = s.col_ptr();
            (0..s.nrows())
                .filter(|&j| l_values[col_ptr[j]] < 0.0)
                .count()
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let mut count = 0;
            for k in 0..s.n_supernodes() {
                let begin = s.supernode_begin()[k];
                let end = s.supernode_end()[k];
                let ncols = end - begin;
                let col_start = s.col_ptr_for_val()[k];
                let nrows = (s.col_ptr_for_val()[k + 1] - col_start) / ncols.max(1);
                for j in 0..ncols {
                    if l_values[col_start + j * nrows + j] < 0.0 {
                        count += 1;
                    }
                }
            }
            count
        }
    }
}

/// Per-thread element scratch. The element tangent is kept as the six blocks
/// `K^ij[a][b] = K[(a, i), (b, j)]`, `i <= j` (the others are their transposes,
/// `K^ji = (K^ij)^T`), each `n_local x n_pad` with rows contiguous in `b`. It is computed
/// per element as one small matrix product per block,
/// `K^ij = T^ij G` with `T^ij[a][(q, L)] = dv_q sum_K dR_a/dX_K A_iKjL(q)` and
/// `G[(q, L)][b] = dR_b/dX_L(q)`, the sum running over the element's quadrature points
/// and the three reference axes at once (rather than one rank-3 update per point), so
/// that the element tangent stays in registers and cache while the products run.
struct ElementScratch {
    ue: Vec<f64>,
    re: Vec<f64>,
    ke: Vec<f64>,
    ge: Vec<f64>,
    f: Vec<Mat3>,
    /// `T^ij`, six blocks of `n_local x 3 n_qp`.
    tq: Vec<f64>,
    /// `G`, `3 n_qp x n_pad`, zero-padded columns.
    gq: Vec<f64>,
    /// The volume gradient by component, `get[j][a] = ge[3 a + j]`.
    get: Vec<f64>,
    /// Per element of the part (in its order), at the last assembly: the volume
    /// gradient `int cof(F) : grad R_a dV` and the mean dilatation `J_bar`.
    ge_store: Vec<f64>,
    jbar_store: Vec<f64>,
}

/// The `(i, j)`, `i <= j`, of the six stored blocks of the element tangent.
const UPPER_BLOCKS: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];

/// Row length of the element tangent's blocks: `n_local` rounded up to a multiple of 4
/// (whole SIMD lanes in the products).
fn padded(nl: usize) -> usize {
    nl.div_ceil(4) * 4
}

impl ElementScratch {
    fn new(nl: usize, n_qp: usize) -> Self {
        let np = padded(nl);
        Self {
            ue: vec![0.0; 3 * nl],
            re: vec![0.0; 3 * nl],
            ke: vec![0.0; 6 * nl * np],
            ge: vec![0.0; 3 * nl],
            f: vec![[[0.0; 3]; 3]; n_qp],
            tq: vec![0.0; 6 * nl * 3 * n_qp],
            gq: vec![0.0; 3 * n_qp * np],
            get: vec![0.0; 3 * nl],
            ge_store: Vec::new(),
            jbar_store: Vec::new(),
        }
    }

    fn for_part(nl: usize, n_qp: usize, part: &Part) -> Self {
        let mut s = Self::new(nl, n_qp);
        s.ge_store = vec![0.0; 3 * nl * part.elements.len()];
        s.jbar_store = vec![0.0; part.elements.len()];
        s
    }
}

/// `c[a][..] = sum_k t[a][k] g[k][..]` for `a < rows`: `t` is `rows x kq`, `g` is
/// `kq x np` and `c` is `rows x np`, all row-major. Rows of `c` are accumulated two at a
/// time in SIMD registers (each vector of `g` loaded once for both), up to seven vectors
/// wide, with fused multiply-adds.
#[inline(always)]
fn small_matmul<S: pulp::Simd>(
    simd: S,
    c: &mut [f64],
    t: &[f64],
    g: &[f64],
    rows: usize,
    kq: usize,
    np: usize,
) {
    let lanes = std::mem::size_of::<S::f64s>() / std::mem::size_of::<f64>();
    let (gv, _) = S::as_simd_f64s(g);
    if lanes == 0 || !np.is_multiple_of(lanes) || gv.len() * lanes < kq * np {
        for a in 0..rows {
            for b in 0..np {
                c[a * np + b] = (0..kq).map(|k| t[a * kq + k] * g[k * np + b]).sum();
            }
        }
        return;
    }
    let nv = np / lanes;
    let mut a = 0;
    while a < rows {
        let pair = rows - a >= 2;
        let mut v0 = 0;
        while v0 < nv {
            let w = (nv - v0).min(7);
            if pair {
                match w {
                    1 => row_pair_block::<S, 1, 2>(simd, c, t, gv, a, kq, nv, v0, lanes),
                    2 => row_pair_block::<S, 2, 2>(simd, c, t, gv, a, kq, nv, v0, lanes),
                    3 => row_pair_block::<S, 3, 2>(simd, c, t, gv, a, kq, nv, v0, lanes),
                    4 => row_pair_block::<S, 4, 2>(simd, c, t, gv, a, kq, nv, v0, lanes),
                    5 => row_pair_block::<S, 5, 2>(simd, c, t, gv, a, kq, nv, v0, lanes),
                    6 => row_pair_block::<S, 6, 2>(simd, c, t, gv, a, kq, nv, v0, lanes),
                    _ => row_pair_block::<S, 7, 2>(simd, c, t, gv, a, kq, nv, v0, lanes),
                }
            } else {
                match w {
                    1 => row_pair_block::<S, 1, 1>(simd, c, t, gv, a, kq, nv, v0, lanes),
                    2 => row_pair_block::<S, 2, 1>(simd, c, t, gv, a, kq, nv, v0, lanes),
                    3 => row_pair_block::<S, 3, 1>(simd, c, t, gv, a, kq, nv, v0, lanes),
                    4 => row_pair_block::<S, 4, 1>(simd, c, t, gv, a, kq, nv, v0, lanes),
                    5 => row_pair_block::<S, 5, 1>(simd, c, t, gv, a, kq, nv, v0, lanes),
                    6 => row_pair_block::<S, 6, 1>(simd, c, t, gv, a, kq, nv, v0, lanes),
                    _ => row_pair_block::<S, 7, 1>(simd, c, t, gv, a, kq, nv, v0, lanes),
                }
            }
            v0 += w;
        }
        a += if pair { 2 } else { 1 };
    }
}

/// `W` vectors of `R` (1 or 2) consecutive rows of [`small_matmul`] from row `a`, from
/// vector `v0` on.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn row_pair_block<S: pulp::Simd, const W: usize, const R: usize>(
    simd: S,
    c: &mut [f64],
    t: &[f64],
    gv: &[S::f64s],
    a: usize,
    kq: usize,
    nv: usize,
    v0: usize,
    lanes: usize,
) {
    let np = nv * lanes;
    let mut acc = [[simd.splat_f64s(0.0); W]; R];
    let trows: [&[f64]; R] = std::array::from_fn(|r| &t[(a + r) * kq..(a + r + 1) * kq]);
    for k in 0..kq {
        let gk = &gv[k * nv + v0..k * nv + v0 + W];
        let tk: [S::f64s; R] = std::array::from_fn(|r| simd.splat_f64s(trows[r][k]));
        for v in 0..W {
            for r in 0..R {
                acc[r][v] = simd.mul_add_e_f64s(tk[r], gk[v], acc[r][v]);
            }
        }
    }
    for (r, acc) in acc.iter().enumerate() {
        let row = &mut c[(a + r) * np + v0 * lanes..(a + r) * np + (v0 + W) * lanes];
        let (cv, _) = S::as_mut_simd_f64s(row);
        cv.copy_from_slice(acc);
    }
}

impl FemWorkspace {
    /// Workspace of `model` in the reference state (zero displacement, activation 0).
    /// Computes the symbolic Cholesky factorisation of the tangent's pattern.
    pub fn new(model: &FemModel) -> Self {
        let n = model.n_dofs();
        let nl = model.disc.n_local;
        let pat = &model.pattern;
        let symbolic =
            SymbolicSparseColMat::new_checked(n, n, pat.col_ptr.clone(), None, pat.row_idx.clone());
        let full_symbolic = SymbolicSparseColMat::new_checked(
            n,
            n,
            pat.full_col_ptr.clone(),
            None,
            pat.full_row_idx.clone(),
        );
        let cholesky = Cholesky::new(
            &full_symbolic,
            &pat.full_to_lower,
            model.options.split_factorisation,
        );
        Self {
            u: vec![0.0; n],
            activation: 0.0,
            load_factor: 0.0,
            f_ext: vec![0.0; n],
            residual: vec![0.0; n],
            values: vec![0.0; model.nnz()],
            symbolic,
            full_symbolic,
            cholesky,
            lu: None,
            scratch: (0..model.pattern.parts.len())
                .zip(&model.pattern.parts)
                .map(|(_, part)| ElementScratch::for_part(nl, model.disc.n_qp, part))
                .collect(),
            du: vec![0.0; n],
            u_trial: vec![0.0; n],
            r_trial: vec![0.0; n],
            ddu: vec![0.0; n],
            rhs: vec![0.0; n],
            theta: vec![1.0; model.disc.n_elements],
            pressure: vec![0.0; model.disc.n_elements],
            theta_trial: vec![1.0; model.disc.n_elements],
            pressure_trial: vec![0.0; model.disc.n_elements],
            d_theta: vec![0.0; model.disc.n_elements],
            d_pressure: vec![0.0; model.disc.n_elements],
            broyden: vec![vec![0.0; n]; BROYDEN_STEPS],
            broyden_len: 0,
        }
    }

    /// Whether the tangent's `L D L^T` runs in two domains side by side (see
    /// [`FemOptions::split_factorisation`](super::FemOptions::split_factorisation)).
    pub fn splits_factorisation(&self) -> bool {
        self.cholesky.split.is_some()
    }

    /// Resets to the reference state.
    pub fn reset(&mut self) {
        self.u.iter_mut().for_each(|v| *v = 0.0);
        self.activation = 0.0;
        self.load_factor = 0.0;
        self.theta.iter_mut().for_each(|v| *v = 1.0);
        self.pressure.iter_mut().for_each(|v| *v = 0.0);
    }
}

/// Which tangent the assembly builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TangentMode {
    /// The exact `dR/du`.
    Exact,
    /// The exact tangent less the pressure's geometric term `p d2J/dF2`, which is
    /// indefinite; the fallback when `L D L^T` of the exact tangent fails.
    WithoutPressureGeometric,
}

/// [`assemble`]'s residual at the workspace's displacements, activation and load factor,
/// into `ws.residual`, with the workspace's scratch (no allocation).
pub(crate) fn assemble_residual(model: &FemModel, ws: &mut FemWorkspace) -> bool {
    assemble_with(
        model,
        &ws.u,
        None,
        ws.activation,
        ws.load_factor,
        &ws.f_ext,
        &mut ws.residual,
        None,
        TangentMode::Exact,
        &mut ws.scratch,
    )
}

/// Assembles the residual (into `residual`) and, if `values` is given, the tangent (in the
/// model's CSC pattern, the lower triangle of the symmetric tangent, before boundary
/// conditions; see [`FemModel::tangent_times`]) at displacement `u`. Returns `false` if
/// an element is inverted (`J <= 0` or `theta <= 0`) or a value is not finite.
pub fn assemble(
    model: &FemModel,
    u: &[f64],
    activation: f64,
    load_factor: f64,
    f_ext: &[f64],
    residual: &mut [f64],
    values: Option<&mut [f64]>,
) -> bool {
    let mut scratch: Vec<ElementScratch> = model
        .pattern
        .parts
        .iter()
        .map(|part| ElementScratch::for_part(model.disc.n_local, model.disc.n_qp, part))
        .collect();
    assemble_with(
        model,
        u,
        None,
        activation,
        load_factor,
        f_ext,
        residual,
        values,
        TangentMode::Exact,
        &mut scratch,
    )
}

#[allow(clippy::too_many_arguments)]
fn assemble_with(
    model: &FemModel,
    u: &[f64],
    state: Option<(&[f64], &[f64])>,
    activation: f64,
    load_factor: f64,
    f_ext: &[f64],
    residual: &mut [f64],
    values: Option<&mut [f64]>,
    mode: TangentMode,
    scratch: &mut [ElementScratch],
) -> bool {
    let parts = &model.pattern.parts;
    let cp = &model.pattern.col_ptr;
    // Split the residual and the values by the parts' control-point ranges: each part
    // writes only the rows (residual) and columns (tangent) of its own control points.
    let mut r_slices = Vec::with_capacity(parts.len());
    let mut v_slices: Vec<Option<&mut [f64]>> = Vec::with_capacity(parts.len());
    let mut r_rest = residual;
    let mut v_rest = values;
    let mut r_offset = 0;
    let mut v_offset = 0;
    for part in parts {
        let (r_head, r_tail) = r_rest.split_at_mut(3 * part.points.end - r_offset);
        r_slices.push(r_head);
        r_rest = r_tail;
        r_offset = 3 * part.points.end;
        match v_rest {
            Some(v) => {
                let end = cp[3 * part.points.end];
                let (v_head, v_tail) = v.split_at_mut(end - v_offset);
                v_slices.push(Some(v_head));
                v_rest = Some(v_tail);
                v_offset = end;
            }
            None => {
                v_slices.push(None);
                v_rest = None;
            }
        }
    }
    let arch = pulp::Arch::new();
    let run = |part: &Part, r: &mut [f64], v: Option<&mut [f64]>, s: &mut ElementScratch| {
        arch.dispatch(AssemblePart {
            model,
            part,
            u,
            state,
            activation,
            load_factor,
            f_ext,
            residual: r,
            values: v,
            mode,
            s,
        })
    };
    if parts.len() == 1 {
        let (r, v) = (r_slices.pop(), v_slices.pop());
        return match (r, v, scratch.first_mut()) {
            (Some(r), Some(v), Some(s)) => run(&parts[0], r, v, s),
            _ => false,
        };
    }
    // The parts on the thread pool's persistent threads (a thread spawned per part and
    // assembly cost 16-50 us on this machine, and several hundred when the other core is
    // busy; a pool's job, a few).
    let mut ok = [true; MAX_PARTS];
    rayon_core::scope(|scope| {
        for ((((part, r), v), s), ok) in parts
            .iter()
            .zip(r_slices)
            .zip(v_slices)
            .zip(scratch.iter_mut())
            .zip(ok.iter_mut())
        {
            let run = &run;
            scope.spawn(move |_| *ok = run(part, r, v, s));
        }
    });
    ok.iter().all(|&k| k)
}

/// The assembly of one part, compiled for the best instruction set the processor offers
/// (`pulp` dispatch: the loops below are written for auto-vectorisation).
struct AssemblePart<'a> {
    model: &'a FemModel,
    part: &'a Part,
    u: &'a [f64],
    /// Element dilatations and pressures of the three-field form; `None` for the
    /// displacement form (`theta_e = J_bar_e(u)`, `p_e = U'(theta_e)`).
    state: Option<(&'a [f64], &'a [f64])>,
    activation: f64,
    load_factor: f64,
    f_ext: &'a [f64],
    residual: &'a mut [f64],
    values: Option<&'a mut [f64]>,
    mode: TangentMode,
    s: &'a mut ElementScratch,
}

impl pulp::WithSimd for AssemblePart<'_> {
    type Output = bool;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> bool {
        assemble_part(simd, self)
    }
}

#[inline(always)]
fn assemble_part<S: pulp::Simd>(simd: S, job: AssemblePart<'_>) -> bool {
    let AssemblePart {
        model,
        part,
        u,
        state,
        activation,
        load_factor,
        f_ext,
        residual,
        mut values,
        mode,
        s,
    } = job;
    let d = &model.disc;
    let nl = d.n_local;
    let nn = nl * nl;
    let np = padded(nl);
    let mat = &model.material;
    let md = model.options.volumetric == Volumetric::MeanDilatation;
    let p0 = part.points.start;
    let owned = |cp: usize| part.points.contains(&cp);
    for (k, r) in residual.iter_mut().enumerate() {
        *r = -load_factor * f_ext[3 * p0 + k];
    }
    let want_k = values.is_some();
    if let Some(v) = values.as_deref_mut() {
        v.iter_mut().for_each(|x| *x = 0.0);
    }
    let v_base = model.pattern.col_ptr[3 * p0];
    let mut p = [[0.0; 3]; 3];
    let mut a: Tangent = [0.0; 81];
    for (idx, &e) in part.elements.iter().enumerate() {
        let conn = &d.conn[e * nl..(e + 1) * nl];
        for (l, &cp) in conn.iter().enumerate() {
            s.ue[3 * l..3 * l + 3].copy_from_slice(&u[3 * cp..3 * cp + 3]);
        }
        s.re.iter_mut().for_each(|x| *x = 0.0);
        // Deformation gradients and the element's mean dilatation.
        let mut vj = 0.0;
        for q in 0..d.n_qp {
            let iq = e * d.n_qp + q;
            let g = &d.grads[iq * nl..(iq + 1) * nl];
            let mut f = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
            for l in 0..nl {
                let gl = g[l];
                for i in 0..3 {
                    let ui = s.ue[3 * l + i];
                    f[i][0] += ui * gl[0];
                    f[i][1] += ui * gl[1];
                    f[i][2] += ui * gl[2];
                }
            }
            let j = det3(&f);
            if j.is_nan() || j <= 0.0 {
                return false;
            }
            vj += j * d.dv[iq];
            s.f[q] = f;
        }
        let jbar = vj / d.element_volume[e];
        // Three-field form (Simo, Taylor & Pister 1985): the pressure acting on the element
        // is its own unknown `p_e`, the dilatation `theta_e` another, tied to `J_bar_e(u)`
        // and to `U'` by the linearised constraints, condensed here element by element:
        // `dp = c0 + U''(theta) grad(J_bar) . du` with
        // `c0 = U'(theta) - p + U''(theta) (J_bar - theta)`. With `theta = J_bar` and
        // `p = U'(J_bar)` this is the displacement form's exact tangent.
        let (p_md, c0, ddu_md) = if md {
            let (theta, p_e) = match state {
                Some((th, pr)) => (th[e], pr[e]),
                None => (jbar, mat.volumetric(jbar).0),
            };
            if theta.is_nan() || theta <= 0.0 {
                return false;
            }
            let (du, ddu) = mat.volumetric(theta);
            (p_e, du - p_e + ddu * (jbar - theta), ddu)
        } else {
            (0.0, 0.0, 0.0)
        };
        let du_md = p_md;
        if md {
            s.ge.iter_mut().for_each(|x| *x = 0.0);
        }
        for q in 0..d.n_qp {
            let iq = e * d.n_qp + q;
            let g = &d.grads[iq * nl..(iq + 1) * nl];
            let dv = d.dv[iq];
            let f = s.f[q];
            let ok = piola_and_tangent(
                mat,
                &f,
                &d.fibre[iq],
                activation,
                !md,
                &mut p,
                if want_k { Some(&mut a) } else { None },
            );
            if !ok {
                return false;
            }
            if md {
                let cof = cofactor(&f);
                for i in 0..3 {
                    for k in 0..3 {
                        p[i][k] += du_md * cof[i][k];
                    }
                }
                if want_k && mode == TangentMode::Exact {
                    add_d2j(&mut a, &cof, det3(&f), du_md);
                }
                for l in 0..nl {
                    let gl = g[l];
                    for i in 0..3 {
                        s.ge[3 * l + i] +=
                            dv * (cof[i][0] * gl[0] + cof[i][1] * gl[1] + cof[i][2] * gl[2]);
                    }
                }
            }
            for l in 0..nl {
                let gl = g[l];
                for i in 0..3 {
                    s.re[3 * l + i] += dv * (p[i][0] * gl[0] + p[i][1] * gl[1] + p[i][2] * gl[2]);
                }
            }
            if !want_k {
                continue;
            }
            // This point's columns of `T^ij` and rows of `G`.
            let kq = 3 * d.n_qp;
            for l in 0..nl {
                let gl = g[l];
                for (c, &gc) in gl.iter().enumerate() {
                    s.gq[(3 * q + c) * np + l] = gc;
                }
                for (blk, &(i, j)) in UPPER_BLOCKS.iter().enumerate() {
                    let t = &mut s.tq[(blk * nl + l) * kq + 3 * q..(blk * nl + l) * kq + 3 * q + 3];
                    for (ll, tl) in t.iter_mut().enumerate() {
                        *tl = dv
                            * (gl[0] * a[(3 * i) * 9 + 3 * j + ll]
                                + gl[1] * a[(3 * i + 1) * 9 + 3 * j + ll]
                                + gl[2] * a[(3 * i + 2) * 9 + 3 * j + ll]);
                    }
                }
            }
        }
        if want_k {
            // K^ij = T^ij G over all the element's points at once.
            let kq = 3 * d.n_qp;
            for blk in 0..6 {
                small_matmul(
                    simd,
                    &mut s.ke[blk * nl * np..(blk + 1) * nl * np],
                    &s.tq[blk * nl * kq..(blk + 1) * nl * kq],
                    &s.gq,
                    nl,
                    kq,
                    np,
                );
            }
        }
        if md {
            for (r, g) in s.re.iter_mut().zip(&s.ge) {
                *r += c0 * g;
            }
            // Stored at every assembly, for the pressure step of the next Newton or chord
            // iteration (the last assembly is that of the current point) and for
            // `sync_pressure`.
            if part.owner_of(e) {
                s.ge_store[idx * 3 * nl..(idx + 1) * 3 * nl].copy_from_slice(&s.ge);
                s.jbar_store[idx] = jbar;
            }
        }
        if md && want_k {
            // The condensed pressure's rank-one term `U'' / V_e grad(J_bar) grad(J_bar)^T`.
            let c = ddu_md / d.element_volume[e];
            for l in 0..nl {
                for j in 0..3 {
                    s.get[j * nl + l] = s.ge[3 * l + j];
                }
            }
            for (blk, &(i, j)) in UPPER_BLOCKS.iter().enumerate() {
                let gj = &s.get[j * nl..(j + 1) * nl];
                for la in 0..nl {
                    let gi = c * s.ge[3 * la + i];
                    let row = &mut s.ke[(blk * nl + la) * np..(blk * nl + la) * np + nl];
                    for (k, &g) in row.iter_mut().zip(gj) {
                        *k += gi * g;
                    }
                }
            }
        }
        // Scatter the owned rows of the residual and the owned columns of the tangent.
        for (l, &cp) in conn.iter().enumerate() {
            if owned(cp) {
                for i in 0..3 {
                    residual[3 * (cp - p0) + i] += s.re[3 * l + i];
                }
            }
        }
        if let Some(vals) = values.as_deref_mut() {
            let pos = &model.pattern.pos[e * nn..(e + 1) * nn];
            let cp_ = &model.pattern.col_ptr;
            for la in 0..nl {
                let ca = conn[la];
                if !owned(ca) {
                    continue;
                }
                // Column (a, i), rows (b, j) of the lower triangle (`b > a`, or `b = a`
                // and `j >= i`), at offset `3 q + j - i` (see `Pattern`):
                // K[(b, j), (a, i)] = K[(a, i), (b, j)], read from the stored block (i, j)
                // or, for i > j, the transpose of (j, i). The three columns of `a` are
                // consecutive in `vals`; `start[i] - i` is where column `i`'s offsets count
                // from.
                let prow = &pos[la * nl..(la + 1) * nl];
                let first = cp_[3 * ca];
                let cols = &mut vals[first - v_base..cp_[3 * ca + 3] - v_base];
                let start = [0, cp_[3 * ca + 1] - first - 1, cp_[3 * ca + 2] - first - 2];
                let blk = |b: usize, r: usize, c: usize| s.ke[(b * nl + r) * np + c];
                for (lb, &q) in prow.iter().enumerate() {
                    if q == u32::MAX {
                        continue;
                    }
                    let o = 3 * q as usize;
                    let (k00, k01, k02) = (blk(0, la, lb), blk(1, la, lb), blk(2, la, lb));
                    let (k11, k12, k22) = (blk(3, la, lb), blk(4, la, lb), blk(5, la, lb));
                    if q == 0 {
                        // The point's own 3 x 3 block: its lower triangle.
                        cols[start[0] + o] += k00;
                        cols[start[0] + o + 1] += k01;
                        cols[start[0] + o + 2] += k02;
                        cols[start[1] + o + 1] += k11;
                        cols[start[1] + o + 2] += k12;
                        cols[start[2] + o + 2] += k22;
                        continue;
                    }
                    let (k10, k20, k21) = (blk(1, lb, la), blk(2, lb, la), blk(4, lb, la));
                    for (i, row) in [[k00, k01, k02], [k10, k11, k12], [k20, k21, k22]]
                        .into_iter()
                        .enumerate()
                    {
                        let c = &mut cols[start[i] + o..start[i] + o + 3];
                        c[0] += row[0];
                        c[1] += row[1];
                        c[2] += row[2];
                    }
                }
            }
        }
    }
    residual.iter().all(|v| v.is_finite())
}

fn norm_free(v: &[f64], fixed: &[bool]) -> f64 {
    v.iter()
        .zip(fixed)
        .filter(|(_, f)| !**f)
        .map(|(x, _)| x * x)
        .sum::<f64>()
        .sqrt()
}

fn norm_fixed(v: &[f64], fixed: &[bool]) -> f64 {
    v.iter()
        .zip(fixed)
        .filter(|(_, f)| **f)
        .map(|(x, _)| x * x)
        .sum::<f64>()
        .sqrt()
}

/// Factorises the tangent (after boundary conditions) and solves `K du = rhs` in place.
/// Cholesky first; LU if the matrix is not positive definite. Returns `None` on failure,
/// `Some(used_lu)` otherwise.
fn factor_solve(
    model: &FemModel,
    ws: &mut FemWorkspace,
    allow_shift: bool,
    exact: bool,
    report: &mut SolveReport,
) -> Option<bool> {
    let n = ws.du.len();
    {
        let mat = SparseColMatRef::new(ws.symbolic.as_ref(), &ws.values);
        if exact {
            // L D L^T serves a positive definite tangent as well as Cholesky, at its cost,
            // and an indefinite one (most iterations of an activated muscle) too.
            match ws.cholesky.factor_solve_ldlt(mat, &mut ws.du) {
                Some(negative) if ws.du.iter().all(|v| v.is_finite()) => {
                    if negative > 0 {
                        report.indefinite_factorisations += 1;
                    }
                    return Some(false);
                }
                _ => ws.du.copy_from_slice(&ws.rhs),
            }
        } else if ws.cholesky.factor_solve(mat, &mut ws.du) {
            return ws.du.iter().all(|v| v.is_finite()).then_some(false);
        }
    }
    if !allow_shift {
        return None;
    }
    // Levenberg-Marquardt: the smallest shift `tau d` of the free diagonal (d its mean
    // magnitude, tau = 1e-6, 1e-5, ... 1e-1) that makes the tangent positive definite; the
    // step is then one of descent, shortened along the soft modes.
    let pat = &model.pattern;
    let free_diag = || {
        pat.diag
            .iter()
            .enumerate()
            .filter(|(i, _)| !model.fixed[*i])
    };
    let count = free_diag().count().max(1);
    let d_mean = free_diag().map(|(_, &s)| ws.values[s].abs()).sum::<f64>() / count as f64;
    let mut tau = 1e-6;
    let mut added = 0.0;
    while tau <= 0.11 {
        let shift = tau * d_mean - added;
        for (_, &s) in free_diag() {
            ws.values[s] += shift;
        }
        added += shift;
        ws.du.copy_from_slice(&ws.rhs);
        let mat = SparseColMatRef::new(ws.symbolic.as_ref(), &ws.values);
        if ws.cholesky.factor_solve(mat, &mut ws.du) && ws.du.iter().all(|v| v.is_finite()) {
            report.shifted_factorisations += 1;
            return Some(false);
        }
        tau *= 10.0;
    }
    for (_, &s) in free_diag() {
        ws.values[s] -= added;
    }
    ws.du.copy_from_slice(&ws.rhs);
    // LU reads the whole matrix: both triangles, from the stored lower one (this last
    // resort allocates).
    let full: Vec<f64> = pat.full_to_lower.iter().map(|&s| ws.values[s]).collect();
    let mat = SparseColMatRef::new(ws.full_symbolic.as_ref(), &full);
    if ws.lu.is_none() {
        ws.lu = SymbolicLu::try_new(ws.full_symbolic.as_ref()).ok();
    }
    let sym = ws.lu.clone()?;
    let lu = Lu::try_new_with_symbolic(sym, mat).ok()?;
    let rhs = faer::MatMut::from_column_major_slice_mut(&mut ws.du, n, 1);
    lu.solve_in_place(rhs);
    ws.du.iter().all(|v| v.is_finite()).then_some(true)
}

/// Boundary conditions on the assembled tangent: fixed rows and columns zeroed, their
/// diagonal set to the mean diagonal magnitude.
fn apply_bc(model: &FemModel, values: &mut [f64]) {
    let pat = &model.pattern;
    let diag_sum: f64 = pat.diag.iter().map(|&s| values[s].abs()).sum();
    let count = pat.diag.len();
    let scale = if count > 0 && diag_sum > 0.0 {
        diag_sum / count as f64
    } else {
        1.0
    };
    for &s in &pat.bc_slots {
        values[s] = 0.0;
    }
    for &s in &pat.bc_diag {
        values[s] = scale;
    }
}

/// Drives the workspace from its current state to `target` by load stepping (the
/// prescribed displacements, activation and load factor interpolated linearly), with
/// Newton-Raphson and a backtracking line search on the residual norm in each step; a
/// failed step is halved up to `options.max_cuts` times. On failure the workspace holds the
/// last converged state.
pub fn solve(model: &FemModel, ws: &mut FemWorkspace, target: &LoadCase) -> SolveReport {
    solve_with_load_steps(model, ws, target, model.options.load_steps)
}

/// [`solve`] starting with `load_steps` load steps (at least 1) in place of
/// [`FemOptions::load_steps`](super::FemOptions::load_steps): e.g. one, from a start that is
/// already close to the target's equilibrium (each step may still be halved on failure).
///
/// The solve runs on a thread of the `rayon` pool, whose other threads take the parallel
/// halves of its assemblies and factorisations: the calling thread waits, and no third
/// thread competes for the cores with the serial parts.
pub fn solve_with_load_steps(
    model: &FemModel,
    ws: &mut FemWorkspace,
    target: &LoadCase,
    load_steps: usize,
) -> SolveReport {
    rayon_core::scope(|_| solve_on_pool(model, ws, target, load_steps))
}

fn solve_on_pool(
    model: &FemModel,
    ws: &mut FemWorkspace,
    target: &LoadCase,
    load_steps: usize,
) -> SolveReport {
    let mut report = SolveReport {
        status: SolveStatus::InvalidInput,
        load_steps: 0,
        iterations_per_step: Vec::new(),
        chord_iterations_per_step: Vec::new(),
        last_step_residuals: Vec::new(),
        residual_n: f64::NAN,
        cuts: 0,
        failed_step_residuals: Vec::new(),
        lu_factorisations: 0,
        modified_tangents: 0,
        shifted_factorisations: 0,
        indefinite_factorisations: 0,
    };
    let n = model.n_dofs();
    if target.prescribed_m.len() != n
        || !(0.0..=1.0).contains(&target.activation)
        || !target.load_factor.is_finite()
        || target.prescribed_m.iter().any(|v| !v.is_finite())
    {
        return report;
    }
    let opts = model.options;
    if !sync_pressure(model, ws) {
        report.status = SolveStatus::NotConverged;
        return report;
    }
    let start_u: Vec<f64> = ws.u.clone();
    let (a0, l0) = (ws.activation, ws.load_factor);
    let mut t_done = 0.0f64;
    let mut dt = 1.0 / load_steps.max(1) as f64;
    let mut cuts_in_row = 0;
    while t_done < 1.0 - 1e-12 {
        let t = (t_done + dt).min(1.0);
        let saved_u = ws.u.clone();
        let saved_state = (ws.theta.clone(), ws.pressure.clone());
        let saved = (ws.activation, ws.load_factor);
        ws.activation = a0 + t * (target.activation - a0);
        ws.load_factor = l0 + t * (target.load_factor - l0);
        match newton_step(model, ws, target, &start_u, t, &mut report) {
            Ok((iters, history)) => {
                t_done = t;
                report.load_steps += 1;
                report.iterations_per_step.push(iters.newton);
                report.chord_iterations_per_step.push(iters.chord);
                report.residual_n = history.last().copied().unwrap_or(0.0);
                report.last_step_residuals = history;
                cuts_in_row = 0;
                // Grow the step back after a success.
                dt = (dt * 1.5).min(1.0 - t_done).max(1e-6);
            }
            Err(history) => {
                report.failed_step_residuals = history;
                ws.u.copy_from_slice(&saved_u);
                ws.theta.copy_from_slice(&saved_state.0);
                ws.pressure.copy_from_slice(&saved_state.1);
                (ws.activation, ws.load_factor) = saved;
                report.cuts += 1;
                cuts_in_row += 1;
                if cuts_in_row > opts.max_cuts {
                    report.status = SolveStatus::NotConverged;
                    // Leave the residual (reactions) of the restored state.
                    assemble_with(
                        model,
                        &ws.u,
                        Some((&ws.theta, &ws.pressure)),
                        ws.activation,
                        ws.load_factor,
                        &ws.f_ext,
                        &mut ws.residual,
                        None,
                        TangentMode::Exact,
                        &mut ws.scratch,
                    );
                    return report;
                }
                dt *= 0.5;
            }
        }
    }
    report.status = SolveStatus::Converged;
    report
}

/// Line-search step below which a Newton iteration counts as short.
const SHORT_STEP: f64 = 0.2;

/// Short Newton iterations in a row after which a load step is given up (and halved).
const MAX_SHORT_STEPS: usize = 3;

/// Iterations of one load step: Newton iterations (each with a tangent assembly and a
/// factorisation) and chord iterations (with the last factorisation).
#[derive(Debug, Clone, Copy, Default)]
struct StepIterations {
    newton: usize,
    chord: usize,
}

/// One load step to load fraction `t`; returns the iteration counts and residual history.
///
/// Each Newton iteration assembles the residual and the exact tangent at the current point
/// and solves with `L D L^T` of it (exact Newton, whether or not the tangent is definite).
/// Where that fails (a vanishing pivot), the tangent is assembled again without the
/// pressure's geometric term ([`TangentMode::WithoutPressureGeometric`]) and factorised by
/// Cholesky, with a Levenberg-Marquardt shift if need be; LU is the last resort. The step is
/// damped by a backtracking line search on the free residual's norm, whose trials assemble
/// the residual only; the first iterate of a load step and those that move the supports
/// take any finite residual.
///
/// Between Newton iterations, once the supports are in place, a chord iteration is tried
/// first: the step from the last factorisation, kept if it reduces the residual's norm by
/// the factor [`FemOptions::chord_ratio`] at least; it costs a residual assembly and a
/// triangular solve, against a tangent assembly and a factorisation. Near the solution the
/// tangent changes little from one iterate to the next, and chord steps do most of the work
/// (the method of tangent reuse of Shamanskii; Kelley, *Solving Nonlinear Equations with
/// Newton's Method*, SIAM 2003, Sec. 2.3). With the pointwise penalty the chord steps after a
/// whole Newton step are Broyden's ([`broyden_step`]), and once one of them has been kept the
/// next are kept on the laxer [`FemOptions::broyden_ratio`].
fn newton_step(
    model: &FemModel,
    ws: &mut FemWorkspace,
    target: &LoadCase,
    start_u: &[f64],
    t: f64,
    report: &mut SolveReport,
) -> Result<(StepIterations, Vec<f64>), Vec<f64>> {
    let opts = model.options;
    let fixed = &model.fixed;
    let n = model.n_dofs();
    let mut history = Vec::new();
    // The force scale starts at the matrix's: `mu V^(2/3)` (a floor for problems whose own
    // forces vanish, e.g. a solid held at rest, where round-off is all that is left).
    let volume: f64 = model.disc.element_volume.iter().sum();
    let mut scale = model.material.mu_pa.max(1e-12) * volume.cbrt().powi(2);
    let mut short_steps = 0;
    let mut iters = StepIterations::default();
    // Whether the factors in the workspace are of a tangent of this load step (LU is not
    // reused).
    let mut have_factors = false;
    // Norm of the last accepted step on the free DOFs (for the chord iterations' test).
    let mut last_step = f64::INFINITY;
    // Iterations in all (Newton and chord), bounded in case chord steps keep succeeding by
    // tiny margins.
    for it in 0..4 * opts.max_newton {
        if iters.newton >= opts.max_newton {
            break;
        }
        // The supports' remaining way to their targets, entered through the linearisation:
        // `K_ff du_f = -(R_f + K_fd du_d)`. The line search scales the whole step, supports
        // included, so a step cut short leaves part of the way for the next iteration.
        for i in 0..n {
            ws.ddu[i] = if fixed[i] {
                start_u[i] + t * (target.prescribed_m[i] - start_u[i]) - ws.u[i]
            } else {
                0.0
            };
        }
        let moves_supports = ws.ddu.iter().any(|v| v.abs() > 1e-15);
        // After the first iteration, `ws.residual` is the residual at `ws.u` (the accepted
        // trial of the last line search).
        if it > 0 {
            let r_norm = norm_free(&ws.residual, fixed);
            scale = scale.max(r_norm).max(norm_fixed(&ws.residual, fixed));
            history.push(r_norm);
            if !moves_supports && r_norm <= opts.rtol * scale {
                return Ok((iters, history));
            }
            if !moves_supports
                && have_factors
                && opts.chord_ratio > 0.0
                && let Some(step) = chord_iteration(model, ws, r_norm, last_step)
            {
                iters.chord += 1;
                last_step = step;
                continue;
            }
        }
        let mut mode = TangentMode::Exact;
        let mut r_norm = 0.0;
        let mut solved = None;
        for attempt in 0..2 {
            if !assemble_with(
                model,
                &ws.u,
                Some((&ws.theta, &ws.pressure)),
                ws.activation,
                ws.load_factor,
                &ws.f_ext,
                &mut ws.residual,
                Some(&mut ws.values),
                mode,
                &mut ws.scratch,
            ) {
                history.push(f64::INFINITY);
                return Err(history);
            }
            if attempt == 0 {
                r_norm = norm_free(&ws.residual, fixed);
                scale = scale.max(r_norm).max(norm_fixed(&ws.residual, fixed));
            }
            // Right-hand side.
            for i in 0..n {
                ws.rhs[i] = if fixed[i] { 0.0 } else { -ws.residual[i] };
            }
            if moves_supports {
                // Columns of the moving supports, both triangles (the full pattern's slots
                // mapped to the stored lower triangle).
                let pat = &model.pattern;
                for col in 0..n {
                    if ws.ddu[col] == 0.0 {
                        continue;
                    }
                    for s in pat.full_col_ptr[col]..pat.full_col_ptr[col + 1] {
                        let row = pat.full_row_idx[s];
                        if !fixed[row] {
                            ws.rhs[row] -= ws.values[pat.full_to_lower[s]] * ws.ddu[col];
                        }
                    }
                }
            }
            apply_bc(model, &mut ws.values);
            ws.du.copy_from_slice(&ws.rhs);
            // Near the solution the exact tangent is kept even if it is indefinite (by
            // L D L^T): the equilibrium may have a few soft modes of slightly negative
            // curvature, and the modified tangent would only converge linearly there.
            let last = attempt == 1;
            solved = factor_solve(model, ws, last, mode == TangentMode::Exact, report);
            if solved.is_some() {
                break;
            }
            mode = TangentMode::WithoutPressureGeometric;
            report.modified_tangents += 1;
        }
        let Some(used_lu) = solved else {
            history.push(f64::NAN);
            return Err(history);
        };
        iters.newton += 1;
        if used_lu {
            report.lu_factorisations += 1;
        }
        have_factors = !used_lu;
        for i in 0..n {
            if fixed[i] {
                ws.du[i] = ws.ddu[i];
            }
        }
        pressure_step(model, ws);
        // Backtracking line search on |R_free|.
        let mut step = 1.0;
        let mut accepted = false;
        for _ in 0..=opts.max_line_search {
            let ok = residual_trial(model, ws, step, mode);
            if ok {
                let rt = norm_free(&ws.r_trial, fixed);
                // The load step's first iterate (the predictor of the new load) and the
                // iterates that move the supports take any finite residual: the residual's
                // norm may rise on the way to the new equilibrium.
                if it == 0 || moves_supports || rt <= (1.0 - 1e-4 * step) * r_norm || step < 1e-2 {
                    accepted = true;
                    break;
                }
            }
            step *= 0.5;
        }
        if !accepted {
            return Err(history);
        }
        // A step that keeps needing short line-search steps is far from its solution:
        // give it up early, so that the load step is halved instead.
        short_steps = if step < SHORT_STEP {
            short_steps + 1
        } else {
            0
        };
        if short_steps >= MAX_SHORT_STEPS {
            return Err(history);
        }
        last_step = step * norm_free(&ws.du, fixed);
        // A whole Newton step from the factorised tangent is the first of Broyden's steps.
        ws.broyden_len = 0;
        if opts.broyden_ratio > 0.0
            && opts.volumetric == Volumetric::Pointwise
            && step == 1.0
            && !used_lu
            && !moves_supports
        {
            ws.broyden[0].copy_from_slice(&ws.du);
            ws.broyden_len = 1;
        }
        accept_trial(ws);
    }
    Err(history)
}

/// Assembles the residual at the trial point `u + step du` (with the three-field state
/// moved alike) into `ws.r_trial`; `false` if an element inverts there.
fn residual_trial(model: &FemModel, ws: &mut FemWorkspace, step: f64, mode: TangentMode) -> bool {
    for i in 0..ws.u.len() {
        ws.u_trial[i] = ws.u[i] + step * ws.du[i];
    }
    for e in 0..ws.theta.len() {
        ws.theta_trial[e] = ws.theta[e] + step * ws.d_theta[e];
        ws.pressure_trial[e] = ws.pressure[e] + step * ws.d_pressure[e];
    }
    assemble_with(
        model,
        &ws.u_trial,
        Some((&ws.theta_trial, &ws.pressure_trial)),
        ws.activation,
        ws.load_factor,
        &ws.f_ext,
        &mut ws.r_trial,
        None,
        mode,
        &mut ws.scratch,
    )
}

/// Makes the trial point of the last [`residual_trial`] the current one.
fn accept_trial(ws: &mut FemWorkspace) {
    std::mem::swap(&mut ws.u, &mut ws.u_trial);
    std::mem::swap(&mut ws.residual, &mut ws.r_trial);
    std::mem::swap(&mut ws.theta, &mut ws.theta_trial);
    std::mem::swap(&mut ws.pressure, &mut ws.pressure_trial);
}

/// One chord iteration (supports in place): the step `-K_old^-1 R` from the factors of the
/// last Newton iteration, corrected by Broyden's updates of the steps taken since, taken
/// whole if it reduces the residual's norm below `chord_ratio r_norm`; returns the step's
/// norm on the free DOFs if it was taken (if not, the state is unchanged). A step no shorter
/// than the last accepted one, `last_step`, is refused before its residual is assembled:
/// the iteration does not contract there (the monotonicity test of the simplified Newton
/// correction, Deuflhard, *Newton Methods for Nonlinear Problems*, Springer 2004, Sec. 2.1).
///
/// With the steps `s_0 .. s_n` of the iterations since the factorisation (the Newton step
/// first) the step is Broyden's ([`broyden_step`]), for a few vector products more than the
/// plain chord step: where that converges linearly, Broyden's method converges
/// superlinearly.
fn chord_iteration(
    model: &FemModel,
    ws: &mut FemWorkspace,
    r_norm: f64,
    last_step: f64,
) -> Option<f64> {
    let fixed = &model.fixed;
    for i in 0..ws.du.len() {
        ws.du[i] = if fixed[i] { 0.0 } else { -ws.residual[i] };
    }
    if !ws.cholesky.solve_again(&mut ws.du) || ws.du.iter().any(|v| !v.is_finite()) {
        return None;
    }
    for i in 0..ws.du.len() {
        if fixed[i] {
            ws.du[i] = 0.0;
        }
    }
    let len = ws.broyden_len;
    if len > 0 && !broyden_step(&mut ws.du, &ws.broyden[..len]) {
        return None;
    }
    let step = norm_free(&ws.du, fixed);
    if !step.is_finite() || step >= last_step {
        return None;
    }
    pressure_step(model, ws);
    if !residual_trial(model, ws, 1.0, TangentMode::Exact) {
        return None;
    }
    // Once a corrected step has been taken since the factorisation, the iteration has shown
    // that it contracts, and the next steps are kept on a laxer test.
    let ratio = if len >= 2 {
        model.options.broyden_ratio
    } else {
        model.options.chord_ratio
    };
    if norm_free(&ws.r_trial, fixed) > ratio * r_norm {
        return None;
    }
    // The history grows while there is room; past it, the chord steps go on from the
    // factors alone.
    if len > 0 && len < BROYDEN_STEPS {
        ws.broyden[len].copy_from_slice(&ws.du);
        ws.broyden_len = len + 1;
    } else {
        ws.broyden_len = 0;
    }
    accept_trial(ws);
    Some(step)
}

/// Broyden's "good" method with `B_0 = K_old`, the tangent factorised at the last Newton
/// iteration, whose whole step is `s_0`, and the steps `s_0 .. s_n` taken since with full
/// length: turns the chord step `z = -B_0^-1 R(x_(n+1))` (in place) into the step
/// `s_(n+1) = -B_(n+1)^-1 R(x_(n+1))` of the Jacobians updated by the secant condition
/// `B_(k+1) s_k = R(x_(k+1)) - R(x_k)`, `B_(k+1) = B_k + (y_k - B_k s_k) s_k^T / |s_k|^2`,
/// without forming them: `z += s_(j+1) (s_j . z) / |s_j|^2` for `j < n`, then
/// `s_(n+1) = z / (1 - s_n . z / |s_n|^2)` (Kelley, *Iterative Methods for Linear and
/// Nonlinear Equations*, SIAM 1995, Sec. 7.3, Algorithm `brsol`, by the Sherman-Morrison
/// formula). `false` (and `z` meaningless) if an update is singular or a step vanishes.
fn broyden_step(z: &mut [f64], steps: &[Vec<f64>]) -> bool {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let Some(last) = steps.last() else {
        return true;
    };
    for pair in steps.windows(2) {
        let (sj, sj1) = (&pair[0], &pair[1]);
        let norm2 = dot(sj, sj);
        if norm2.is_nan() || norm2 <= 0.0 {
            return false;
        }
        let c = dot(sj, z) / norm2;
        for (zi, v) in z.iter_mut().zip(sj1) {
            *zi += c * v;
        }
    }
    let norm2 = dot(last, last);
    let denom = 1.0 - dot(last, z) / norm2;
    if norm2.is_nan() || norm2 <= 0.0 || denom.is_nan() || denom.abs() <= 1e-8 {
        return false;
    }
    z.iter_mut().for_each(|zi| *zi /= denom);
    true
}

/// The element updates of the three-field form from a displacement step `du`:
/// `d_theta = J_bar - theta + grad(J_bar) . du`, `d_p = U'(theta) - p + U''(theta) d_theta`
/// (zero for the pointwise volumetric form).
fn pressure_step(model: &FemModel, ws: &mut FemWorkspace) {
    ws.d_theta.iter_mut().for_each(|v| *v = 0.0);
    ws.d_pressure.iter_mut().for_each(|v| *v = 0.0);
    if model.options.volumetric != Volumetric::MeanDilatation {
        return;
    }
    let d = &model.disc;
    let nl = d.n_local;
    for (part, s) in model.pattern.parts.iter().zip(&ws.scratch) {
        for (idx, &e) in part.elements.iter().enumerate() {
            if !part.owner_of(e) {
                continue;
            }
            let ge = &s.ge_store[idx * 3 * nl..(idx + 1) * 3 * nl];
            let mut gdu = 0.0;
            for (l, &a) in d.conn[e * nl..(e + 1) * nl].iter().enumerate() {
                for c in 0..3 {
                    gdu += ge[3 * l + c] * ws.du[3 * a + c];
                }
            }
            let (du, ddu) = model.material.volumetric(ws.theta[e]);
            let dth = s.jbar_store[idx] - ws.theta[e] + gdu / d.element_volume[e];
            ws.d_theta[e] = dth;
            ws.d_pressure[e] = du - ws.pressure[e] + ddu * dth;
        }
    }
}

/// Makes the three-field state consistent with the displacements: `theta_e = J_bar_e(u)`,
/// `p_e = U'(theta_e)` (at the start of a solve, whatever set `u`).
fn sync_pressure(model: &FemModel, ws: &mut FemWorkspace) -> bool {
    let ok = assemble_residual(model, ws);
    if !ok || model.options.volumetric != Volumetric::MeanDilatation {
        return ok;
    }
    for (part, s) in model.pattern.parts.iter().zip(&ws.scratch) {
        for (idx, &e) in part.elements.iter().enumerate() {
            if part.owner_of(e) {
                ws.theta[e] = s.jbar_store[idx];
                ws.pressure[e] = model.material.volumetric(ws.theta[e]).0;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::fusiform::{FIBRE_DIRECTION, MuscleEntry, build_fusiform};
    use crate::fem::{FemOptions, MuscleMaterial};

    /// Dense `n x n` solve by Gaussian elimination with partial pivoting (for the test).
    fn dense_solve(a: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
        let n = b.len();
        let mut m: Vec<Vec<f64>> = a
            .iter()
            .zip(b)
            .map(|(row, &bi)| row.iter().copied().chain([bi]).collect())
            .collect();
        for c in 0..n {
            let p = (c..n)
                .max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))
                .expect("rows");
            m.swap(c, p);
            for r in c + 1..n {
                let f = m[r][c] / m[c][c];
                for k in c..=n {
                    m[r][k] -= f * m[c][k];
                }
            }
        }
        let mut x = vec![0.0; n];
        for r in (0..n).rev() {
            let s: f64 = (r + 1..n).map(|k| m[r][k] * x[k]).sum();
            x[r] = (m[r][n] - s) / m[r][r];
        }
        x
    }

    #[test]
    fn broyden_steps_are_those_of_the_explicitly_updated_jacobians() {
        // A smooth nonlinear system `F(x) = A x + 0.1 sin(x) - b` and `B_0` a perturbed
        // `A`: the recursion on the stored steps gives, step for step, the steps
        // `-B_k^-1 F(x_k)` of the matrices updated by Broyden's formula
        // `B_(k+1) = B_k + (y_k - B_k s_k) s_k^T / |s_k|^2`, which meet the secant condition.
        let n = 5;
        let a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        if i == j {
                            4.0 + i as f64
                        } else {
                            1.0 / (1.0 + (i + 2 * j) as f64)
                        }
                    })
                    .collect()
            })
            .collect();
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).cos()).collect();
        let f = |x: &[f64]| -> Vec<f64> {
            (0..n)
                .map(|i| (0..n).map(|j| a[i][j] * x[j]).sum::<f64>() + 0.1 * x[i].sin() - b[i])
                .collect()
        };
        let b0: Vec<Vec<f64>> = a
            .iter()
            .enumerate()
            .map(|(i, row)| {
                row.iter()
                    .enumerate()
                    .map(|(j, v)| v * (1.0 + 0.05 * ((i + j) % 3) as f64))
                    .collect()
            })
            .collect();
        let neg = |v: Vec<f64>| -> Vec<f64> { v.into_iter().map(|x| -x).collect() };
        // Explicit: B_k stored and updated.
        let mut bk = b0.clone();
        let mut x = vec![0.0; n];
        let mut fx = f(&x);
        // Recursive: only B_0's solves and the steps.
        let mut steps: Vec<Vec<f64>> = vec![neg(dense_solve(&b0, &fx))];
        for k in 0..6 {
            let s_explicit = neg(dense_solve(&bk, &fx));
            let s_k = steps.last().expect("a step").clone();
            for (e, r) in s_explicit.iter().zip(&s_k) {
                assert!(
                    (e - r).abs() <= 1e-10 * (1.0 + e.abs()),
                    "step {k}: {e} vs {r}"
                );
            }
            let x_next: Vec<f64> = x.iter().zip(&s_k).map(|(xi, si)| xi + si).collect();
            let f_next = f(&x_next);
            let y: Vec<f64> = f_next.iter().zip(&fx).map(|(p, q)| p - q).collect();
            let s2: f64 = s_k.iter().map(|v| v * v).sum();
            let bs: Vec<f64> = (0..n)
                .map(|i| (0..n).map(|j| bk[i][j] * s_k[j]).sum())
                .collect();
            for i in 0..n {
                for j in 0..n {
                    bk[i][j] += (y[i] - bs[i]) * s_k[j] / s2;
                }
            }
            // The secant condition of the updated matrix.
            for i in 0..n {
                let bsi: f64 = (0..n).map(|j| bk[i][j] * s_k[j]).sum();
                assert!((bsi - y[i]).abs() <= 1e-12 * (1.0 + y[i].abs()));
            }
            let mut z = neg(dense_solve(&b0, &f_next));
            assert!(broyden_step(&mut z, &steps));
            steps.push(z);
            (x, fx) = (x_next, f_next);
        }
        // And it converges: superlinearly, to the root.
        let r: f64 = fx.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(r < 1e-8, "residual {r}");
    }

    #[test]
    fn the_lower_triangle_and_its_full_map_hold_the_whole_symmetric_tangent() {
        let entry = MuscleEntry::by_name("biceps_long").expect("known");
        let m = build_fusiform(&entry.spec(2, 3)).expect("solid");
        let model = FemModel::new(
            m.solid.clone(),
            FIBRE_DIRECTION,
            MuscleMaterial::default(),
            FemOptions::default(),
            &[],
        )
        .expect("model");
        let n = model.n_dofs();
        let pat = &model.pattern;
        // Lower triangle, rows sorted; the full pattern maps each entry and its transpose
        // to the same stored slot.
        for col in 0..n {
            let rows = &pat.row_idx[pat.col_ptr[col]..pat.col_ptr[col + 1]];
            assert!(rows.iter().all(|&r| r >= col), "column {col}: {rows:?}");
            assert!(rows.windows(2).all(|w| w[0] < w[1]));
            assert_eq!(rows.first(), Some(&col), "the diagonal comes first");
            for s in pat.full_col_ptr[col]..pat.full_col_ptr[col + 1] {
                let row = pat.full_row_idx[s];
                let lower = pat.full_to_lower[s];
                assert_eq!(pat.row_idx[lower], row.max(col));
                assert!(
                    (pat.col_ptr[row.min(col)]..pat.col_ptr[row.min(col) + 1]).contains(&lower)
                );
            }
        }
        // Every pair of coupled DOFs, once in each triangle of the full pattern.
        let full_nnz = pat.full_row_idx.len();
        assert_eq!(full_nnz, 2 * model.nnz() - n);
        // The tangent at a stretched, activated state: `tangent_times` (lower triangle and
        // its mirror) agrees with the product of the full matrix rebuilt through the map.
        let mut u = vec![0.0; n];
        for a in 0..model.solid.n_points() {
            let p = model.solid.point(a);
            u[3 * a] = 0.02 * p[1];
            u[3 * a + 1] = -0.03 * p[0] + 0.01 * p[2];
            u[3 * a + 2] = 0.08 * p[2];
        }
        let zero = vec![0.0; n];
        let mut r = vec![0.0; n];
        let mut vals = vec![0.0; model.nnz()];
        assert!(assemble(
            &model,
            &u,
            0.5,
            0.0,
            &zero,
            &mut r,
            Some(&mut vals)
        ));
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut y = vec![0.0; n];
        model.tangent_times(&vals, &x, &mut y);
        let mut y_full = vec![0.0; n];
        for col in 0..n {
            for s in pat.full_col_ptr[col]..pat.full_col_ptr[col + 1] {
                y_full[pat.full_row_idx[s]] += vals[pat.full_to_lower[s]] * x[col];
            }
        }
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in y.iter().zip(&y_full) {
            assert!((a - b).abs() <= 1e-12 * scale, "{a} vs {b}");
        }
        // And the refinement's residual `b - A x` from the lower triangle.
        let (mut res, mut t) = (vec![0.0; n], vec![0.0; n]);
        symmetric_residual(
            &pat.col_ptr,
            &pat.row_idx,
            &vals,
            &x,
            &y_full,
            &mut res,
            &mut t,
        );
        assert!(res.iter().all(|v| v.abs() <= 1e-12 * scale));
    }
}
