//! `L D L^T` of a banded symmetric matrix in two domains factorised side by side, one per
//! thread (`rayon_core::join` on the pool's persistent threads): one-way dissection (George & Liu, *Computer Solution of Large Sparse Positive
//! Definite Systems*, Prentice-Hall 1981, ch. 6).
//!
//! The tangent of a long, thin muscle solid in its own control-point order (the axial index
//! slowest) is banded, its elimination tree is a chain, and a supernodal factorisation of it
//! runs on one core. Here its DOFs are cut into two domains, `D_1 = [0, s_0)` and
//! `D_2 = [s_1, n)`, and the separator `S = [s_0, s_1)` between them, the narrowest range
//! near the middle that no entry of the pattern crosses (`A_12 = 0`). Each domain with the
//! separator appended, `M_d = [A_dd A_ds; A_sd A_ss]`, is factorised by faer's supernodal
//! `L D L^T` without pivoting, in an order that keeps it banded (domain 2 reversed) and the
//! separator last, so that the separator's trailing block of the factors is the Schur
//! complement `S_d = A_ss - A_sd A_dd^-1 A_ds`. The whole matrix's Schur complement is then
//! `S = S_1 + S_2 - A_ss`, a small dense matrix factorised by dense `L D L^T`.
//!
//! A solve `A x = b` reads each domain's factors `M_d = L D L^T`,
//! `L = [L_dd 0; L_sd L_ss]`, once, the domains side by side:
//! - forward substitution `z = L^-1 [b_d; 0]`, whose separator part gives
//!   `g_d = A_sd A_dd^-1 b_d = L_sd z_d = -L_ss z_s`;
//! - the separator's unknowns solve `S x_s = b_s - g_1 - g_2` (dense);
//! - backward substitution `L^T x = y` from `y_d = D_dd^-1 z_d` (the interior's forward
//!   substitution does not depend on the separator's right-hand side) and
//!   `y_s = L_ss^T x_s` (which the substitution turns back into `x_s`), giving
//!   `x_d = A_dd^-1 (b_d - A_ds x_s)`.
//!
//! The inertia of `A` is that of `A_11`, `A_22` and `S` together (Haynsworth's inertia
//! additivity of the Schur complement), so the negative pivots of the domains' interior
//! columns and of `S` count the negative eigenvalues of `A`, as the pivots of a single
//! `L D L^T` do.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::{factor as dense_ldlt, solve as dense_ldlt_solve};
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_unit_lower_triangular_in_place, solve_unit_upper_triangular_in_place,
};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Accum, Conj, MatMut, MatRef, Par, Side};

/// Matrices smaller than this are factorised whole (the split's fixed costs would not pay).
pub(crate) const MIN_DOFS: usize = 1500;

/// The largest separator, as a fraction of the matrix's size, worth splitting at.
const MAX_SEPARATOR_FRACTION: f64 = 0.125;

/// One domain with the separator appended, in its factorisation order: the interior first,
/// the separator last.
struct Domain {
    /// Global index of each local DOF.
    global: Vec<usize>,
    /// Interior DOFs (the separator's come after).
    n_int: usize,
    /// Lower-triangle pattern of `M_d`, and the slot of each entry in the global values.
    pattern: SymbolicSparseColMat<usize>,
    src: Vec<usize>,
    vals: Vec<f64>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    stack: MemBuffer,
    /// Local right-hand side and solution.
    x: Vec<f64>,
    /// `S_d`, dense column-major, and the scratch of its computation: `L_ss` and
    /// `L_ss D_ss`.
    s_d: Vec<f64>,
    l_ss: Vec<f64>,
    w: Vec<f64>,
    /// `g_d` of the last solve's first pass.
    g: Vec<f64>,
    /// Scratch of the substitutions, one value per row of the largest supernode's pattern.
    tmp: Vec<f64>,
    /// Negative pivots of the interior columns at the last factorisation.
    negative: usize,
}

impl Domain {
    /// The domain whose local DOFs are `global` (interior first, then the `ns` separator
    /// DOFs), with the entries of the global pattern `col_ptr`, `row_idx` among them, their
    /// values read from the slots `value_slot[slot]`.
    fn new(
        global: Vec<usize>,
        ns: usize,
        col_ptr: &[usize],
        row_idx: &[usize],
        value_slot: &[usize],
    ) -> Option<Self> {
        let n = col_ptr.len() - 1;
        let nd = global.len();
        let mut local = vec![usize::MAX; n];
        for (l, &g) in global.iter().enumerate() {
            local[g] = l;
        }
        let mut lcol_ptr = Vec::with_capacity(nd + 1);
        let mut lrow_idx = Vec::new();
        let mut src = Vec::new();
        let mut column: Vec<(usize, usize)> = Vec::new();
        lcol_ptr.push(0);
        for (jl, &j) in global.iter().enumerate() {
            column.clear();
            for slot in col_ptr[j]..col_ptr[j + 1] {
                let il = local[row_idx[slot]];
                if il != usize::MAX && il >= jl {
                    column.push((il, slot));
                }
            }
            column.sort_unstable();
            for &(il, slot) in &column {
                lrow_idx.push(il);
                src.push(value_slot[slot]);
            }
            lcol_ptr.push(lrow_idx.len());
        }
        // The symbolic analysis without a permutation reads the upper triangle (the
        // numeric factorisation, the lower one): the transposed pattern.
        let mut ucol_ptr = vec![0usize; nd + 1];
        for &i in &lrow_idx {
            ucol_ptr[i + 1] += 1;
        }
        for i in 0..nd {
            ucol_ptr[i + 1] += ucol_ptr[i];
        }
        let mut next = ucol_ptr.clone();
        let mut urow_idx = vec![0usize; lrow_idx.len()];
        for j in 0..nd {
            for &i in &lrow_idx[lcol_ptr[j]..lcol_ptr[j + 1]] {
                urow_idx[next[i]] = j;
                next[i] += 1;
            }
        }
        let upper = SymbolicSparseColMat::new_checked(nd, nd, ucol_ptr, None, urow_idx);
        let pattern = SymbolicSparseColMat::new_checked(nd, nd, lcol_ptr, None, lrow_idx);
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        let symbolic = factorize_symbolic_cholesky(
            upper.as_ref(),
            Side::Upper,
            SymmetricOrdering::Identity,
            params,
        )
        .ok()?;
        if symbolic.perm().is_some()
            || !matches!(symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_))
        {
            return None;
        }
        let req = symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default());
        let nvals = src.len();
        Some(Self {
            global,
            n_int: nd - ns,
            pattern,
            src,
            vals: vec![0.0; nvals],
            l_values: vec![0.0; symbolic.len_val()],
            symbolic,
            stack: MemBuffer::new(req),
            x: vec![0.0; nd],
            s_d: vec![0.0; ns * ns],
            l_ss: vec![0.0; ns * ns],
            w: vec![0.0; ns * ns],
            g: vec![0.0; ns],
            tmp: vec![0.0; nd],
            negative: 0,
        })
    }

    /// Factorises `M_d` with the global values `values` and forms `S_d`; `false` if a
    /// pivot vanishes.
    fn factor(&mut self, values: &[f64]) -> bool {
        for (v, &s) in self.vals.iter_mut().zip(&self.src) {
            *v = values[s];
        }
        if self
            .symbolic
            .factorize_numeric_ldlt(
                &mut self.l_values,
                SparseColMatRef::new(self.pattern.as_ref(), &self.vals),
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
        if !matches!(self.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_)) {
            return false;
        }
        let ns = self.g.len();
        let n_int = self.n_int;
        let (mut l_ss, mut w) = (std::mem::take(&mut self.l_ss), std::mem::take(&mut self.w));
        l_ss.iter_mut().for_each(|v| *v = 0.0);
        let mut negative = 0;
        for (begin, end, top, bot, below) in self.supernodes() {
            for j in begin..end {
                let jl = j - begin;
                let d = top[(jl, jl)];
                if j < n_int {
                    if d < 0.0 {
                        negative += 1;
                    }
                    continue;
                }
                // Column `j - n_int` of `L_ss` (unit diagonal) and of `L_ss D_ss`; all its
                // rows are separator rows (they follow `j`).
                let js = j - n_int;
                let col = &mut l_ss[js * ns..(js + 1) * ns];
                col[js] = 1.0;
                for i in j + 1..end {
                    col[i - n_int] = top[(i - begin, jl)];
                }
                for (t, &i) in below.iter().enumerate() {
                    col[i - n_int] = bot[(t, jl)];
                }
                for (a, b) in w[js * ns..(js + 1) * ns].iter_mut().zip(col.iter()) {
                    *a = b * d;
                }
            }
        }
        (self.l_ss, self.w, self.negative) = (l_ss, w, negative);
        if ns > 0 {
            matmul(
                MatMut::from_column_major_slice_mut(&mut self.s_d, ns, ns),
                Accum::Replace,
                MatRef::from_column_major_slice(&self.w, ns, ns),
                MatRef::from_column_major_slice(&self.l_ss, ns, ns).transpose(),
                1.0,
                Par::Seq,
            );
        }
        true
    }

    /// The supernodes of the factors: their columns `begin..end`, the diagonal block (`D` on
    /// its diagonal, `L`'s unit diagonal implied) and the block below it, and the rows of
    /// that block.
    fn supernodes(
        &self,
    ) -> impl DoubleEndedIterator<Item = (usize, usize, MatRef<'_, f64>, MatRef<'_, f64>, &[usize])>
    {
        let sn = match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sn) => Some(sn),
            SymbolicCholeskyRaw::Simplicial(_) => None,
        };
        (0..sn.map_or(0, |sn| sn.n_supernodes())).filter_map(move |k| {
            let sn = sn?;
            let (begin, end) = (sn.supernode_begin()[k], sn.supernode_end()[k]);
            let ncols = end - begin;
            let vals = &self.l_values[sn.col_ptr_for_val()[k]..sn.col_ptr_for_val()[k + 1]];
            let nrows = vals.len() / ncols.max(1);
            let (top, bot) =
                MatRef::from_column_major_slice(vals, nrows, ncols).split_at_row(ncols);
            let below = &sn.row_idx()[sn.col_ptr_for_row_idx()[k]..sn.col_ptr_for_row_idx()[k + 1]];
            Some((begin, end, top, bot, below))
        })
    }

    /// First pass: `z = L^-1 [b_d; 0]` (forward substitution) in `self.x`, then
    /// `g_d = A_sd A_dd^-1 b_d = L_sd z_d = -L_ss z_s`.
    fn first_pass(&mut self, b: &[f64]) {
        let n_int = self.n_int;
        let mut x = std::mem::take(&mut self.x);
        for (x, &g) in x.iter_mut().zip(&self.global[..n_int]) {
            *x = b[g];
        }
        x[n_int..].iter_mut().for_each(|v| *v = 0.0);
        let mut tmp = std::mem::take(&mut self.tmp);
        for (begin, end, top, bot, below) in self.supernodes() {
            let mut x_top = MatMut::from_column_major_slice_mut(&mut x[begin..end], end - begin, 1);
            solve_unit_lower_triangular_in_place(top, x_top.rb_mut(), Par::Seq);
            let t = &mut tmp[..below.len()];
            matmul(
                MatMut::from_column_major_slice_mut(t, below.len(), 1),
                Accum::Replace,
                bot,
                x_top.rb(),
                1.0,
                Par::Seq,
            );
            for (&i, v) in below.iter().zip(t.iter()) {
                x[i] -= v;
            }
        }
        self.tmp = tmp;
        let ns = self.g.len();
        let zs = &x[n_int..];
        self.g.iter_mut().for_each(|v| *v = 0.0);
        // `g = -L_ss z_s`, `L_ss` unit lower, column-major.
        for (j, &zj) in zs.iter().enumerate() {
            for (gi, lij) in self.g[j..]
                .iter_mut()
                .zip(&self.l_ss[j * ns + j..(j + 1) * ns])
            {
                *gi -= lij * zj;
            }
        }
        self.x = x;
    }

    /// Second pass, from the forward substitution of the first: `y = D^-1 z` on the
    /// interior, `y_s = L_ss^T x_s` on the separator (so that the backward substitution
    /// reproduces `x_s`), then `x = L^-T y` (backward substitution), which solves
    /// `M_d [x_d; x_s] = [b_d; r_s]` for the `r_s` that gives this `x_s`, i.e.
    /// `x_d = A_dd^-1 (b_d - A_ds x_s)`; the interior's solution is left in
    /// `self.x[..n_int]`.
    fn second_pass(&mut self, xs: &[f64]) {
        let n_int = self.n_int;
        let ns = xs.len();
        let mut x = std::mem::take(&mut self.x);
        for (begin, end, top, _, _) in self.supernodes() {
            for j in begin..end.min(n_int) {
                x[j] /= top[(j - begin, j - begin)];
            }
        }
        for j in 0..ns {
            let col = &self.l_ss[j * ns + j..(j + 1) * ns];
            x[n_int + j] = col.iter().zip(&xs[j..]).map(|(l, v)| l * v).sum();
        }
        let mut tmp = std::mem::take(&mut self.tmp);
        for (begin, end, top, bot, below) in self.supernodes().rev() {
            let ncols = end - begin;
            let t = &mut tmp[..below.len()];
            for (v, &i) in t.iter_mut().zip(below) {
                *v = x[i];
            }
            let mut x_top = MatMut::from_column_major_slice_mut(&mut x[begin..end], ncols, 1);
            matmul(
                x_top.rb_mut(),
                Accum::Add,
                bot.transpose(),
                MatRef::from_column_major_slice(t, below.len(), 1),
                -1.0,
                Par::Seq,
            );
            solve_unit_upper_triangular_in_place(top.transpose(), x_top, Par::Seq);
        }
        self.tmp = tmp;
        self.x = x;
    }
}

/// Multiply-adds of a numeric factorisation of the structure `symbolic`: the sum of the
/// squared column counts of `L` (below the diagonal).
pub(crate) fn flops(symbolic: &SymbolicCholesky<usize>) -> f64 {
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            let col_ptr = s.col_ptr();
            (0..s.nrows())
                .map(|j| {
                    ((col_ptr[j + 1] - col_ptr[j]) as f64 - 1.0)
                        .max(0.0)
                        .powi(2)
                })
                .sum()
        }
        SymbolicCholeskyRaw::Supernodal(s) => (0..s.n_supernodes())
            .map(|k| {
                let ncols = s.supernode_end()[k] - s.supernode_begin()[k];
                let nrows = (s.col_ptr_for_val()[k + 1] - s.col_ptr_for_val()[k]) / ncols.max(1);
                (0..ncols)
                    .map(|j| ((nrows - j - 1) as f64).powi(2))
                    .sum::<f64>()
            })
            .sum(),
    }
}

/// The two-domain factorisation of a symmetric matrix of fixed pattern.
pub(crate) struct SplitLdlt {
    domains: [Domain; 2],
    /// The separator's global DOFs `[s_0, s_1)`.
    sep: std::ops::Range<usize>,
    /// `(dense index, global slot)` of the entries of `A_ss`.
    ass: Vec<(usize, usize)>,
    /// `S`, dense column-major; after the factorisation its `L D L^T` factors (`D` on the
    /// diagonal).
    s: Vec<f64>,
    s_stack: MemBuffer,
    /// The separator's right-hand side and solution.
    xs: Vec<f64>,
}

impl SplitLdlt {
    /// The split of the `n x n` symmetric pattern `col_ptr`, `row_idx` (both triangles,
    /// rows sorted) of a matrix whose values are stored elsewhere, entry `slot` of the
    /// pattern at `value_slot[slot]` (e.g. the lower triangle only), or `None` if it has
    /// fewer than `min_dofs` DOFs or no narrow separator near its middle.
    pub(crate) fn new(
        col_ptr: &[usize],
        row_idx: &[usize],
        value_slot: &[usize],
        min_dofs: usize,
    ) -> Option<Self> {
        let n = col_ptr.len().checked_sub(1)?;
        if n < min_dofs {
            return None;
        }
        // `reach[s]`: one past the largest row coupled to any column before `s`.
        let mut reach = vec![0usize; n + 1];
        for j in 0..n {
            let last = row_idx[col_ptr[j]..col_ptr[j + 1]]
                .iter()
                .max()
                .map_or(j, |&r| r);
            reach[j + 1] = reach[j].max(last + 1).max(j + 1);
        }
        // The narrowest separator with its start in the middle fifth, the most balanced
        // among equals.
        let (lo, hi) = (2 * n / 5, 3 * n / 5);
        let (s0, s1) = (lo..=hi)
            .map(|s0| (s0, reach[s0].max(s0)))
            .min_by_key(|&(s0, s1)| (s1 - s0, s0.abs_diff(n - s1)))?;
        let ns = s1 - s0;
        if ns as f64 > MAX_SEPARATOR_FRACTION * n as f64 || s0 == 0 || s1 >= n {
            return None;
        }
        // No entry may couple the two domains.
        for j in 0..s0 {
            if row_idx[col_ptr[j]..col_ptr[j + 1]].iter().any(|&r| r >= s1) {
                return None;
            }
        }
        let sep: Vec<usize> = (s0..s1).collect();
        let first: Vec<usize> = (0..s0).chain(sep.iter().copied()).collect();
        let second: Vec<usize> = (s1..n).rev().chain(sep.iter().copied()).collect();
        let d1 = Domain::new(first, ns, col_ptr, row_idx, value_slot)?;
        let d2 = Domain::new(second, ns, col_ptr, row_idx, value_slot)?;
        let mut ass = Vec::new();
        for j in s0..s1 {
            for slot in col_ptr[j]..col_ptr[j + 1] {
                let i = row_idx[slot];
                if (s0..s1).contains(&i) {
                    ass.push(((j - s0) * ns + (i - s0), value_slot[slot]));
                }
            }
        }
        let s_stack = MemBuffer::new(dense_ldlt::cholesky_in_place_scratch::<f64>(
            ns,
            Par::Seq,
            Default::default(),
        ));
        Some(Self {
            domains: [d1, d2],
            sep: s0..s1,
            ass,
            s: vec![0.0; ns * ns],
            s_stack,
            xs: vec![0.0; ns],
        })
    }

    /// Multiply-adds of the larger domain's numeric factorisation.
    pub(crate) fn largest_domain_flops(&self) -> f64 {
        self.domains
            .iter()
            .map(|d| flops(&d.symbolic))
            .fold(0.0, f64::max)
    }

    /// Factorises the matrix of global values `values`; the number of negative pivots (the
    /// matrix's negative eigenvalues), or `None` if a pivot vanishes.
    pub(crate) fn factor(&mut self, values: &[f64]) -> Option<usize> {
        let [d1, d2] = &mut self.domains;
        let (ok1, ok2) = rayon_core::join(|| d1.factor(values), || d2.factor(values));
        if !(ok1 && ok2) {
            return None;
        }
        let ns = self.xs.len();
        for ((s, a), b) in self.s.iter_mut().zip(&d1.s_d).zip(&d2.s_d) {
            *s = a + b;
        }
        for &(k, slot) in &self.ass {
            self.s[k] -= values[slot];
        }
        let mut negative = d1.negative + d2.negative;
        if ns > 0 {
            dense_ldlt::cholesky_in_place(
                MatMut::from_column_major_slice_mut(&mut self.s, ns, ns),
                Default::default(),
                Par::Seq,
                MemStack::new(&mut self.s_stack),
                Default::default(),
            )
            .ok()?;
            for k in 0..ns {
                let d = self.s[k * ns + k];
                if d == 0.0 || !d.is_finite() {
                    return None;
                }
                if d < 0.0 {
                    negative += 1;
                }
            }
        }
        Some(negative)
    }

    /// Solves `A x = b` in place with the factors of the last successful
    /// [`Self::factor`].
    pub(crate) fn solve(&mut self, x: &mut [f64]) {
        let [d1, d2] = &mut self.domains;
        let b: &[f64] = x;
        rayon_core::join(|| d1.first_pass(b), || d2.first_pass(b));
        let ns = self.xs.len();
        for (k, xs) in self.xs.iter_mut().enumerate() {
            *xs = b[self.sep.start + k] - d1.g[k] - d2.g[k];
        }
        if ns > 0 {
            let s = MatRef::from_column_major_slice(&self.s, ns, ns);
            dense_ldlt_solve::solve_in_place_with_conj(
                s,
                s.diagonal(),
                Conj::No,
                MatMut::from_column_major_slice_mut(&mut self.xs, ns, 1),
                Par::Seq,
                MemStack::new(&mut self.s_stack),
            );
        }
        let xs: &[f64] = &self.xs;
        rayon_core::join(|| d1.second_pass(xs), || d2.second_pass(xs));
        for d in [&*d1, &*d2] {
            for (&g, &v) in d.global[..d.n_int].iter().zip(&d.x) {
                x[g] = v;
            }
        }
        x[self.sep.clone()].copy_from_slice(&self.xs);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The full CSC pattern and values of a symmetric matrix on an `nx x ny x nz` grid of
    /// nodes with three DOFs each, the node index `x` fastest, every node coupled to those
    /// within two steps in each direction (as quadratic B-spline control points are):
    /// pseudo-random off-diagonal entries and a diagonal of the row's absolute sum plus
    /// 0.5, negated on the DOFs listed in `negative_dofs`. The matrix is strictly
    /// diagonally dominant, so it has as many negative eigenvalues as negative diagonal
    /// entries (its inertia cannot change as the off-diagonal entries are scaled from 0 to
    /// 1, since it stays non-singular).
    fn grid_matrix(
        [nx, ny, nz]: [usize; 3],
        negative_dofs: &[usize],
    ) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let n = 3 * nx * ny * nz;
        let node = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
        let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        let hash = |a: usize, b: usize| {
            let (a, b) = (a.min(b) as u64, a.max(b) as u64);
            let h = (a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xC2B2_AE3D_27D4_EB4F))
                .rotate_left(29);
            (h % 2001) as f64 / 1000.0 - 1.0
        };
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let a = node(i, j, k);
                    for kk in k.saturating_sub(2)..(k + 3).min(nz) {
                        for jj in j.saturating_sub(2)..(j + 3).min(ny) {
                            for ii in i.saturating_sub(2)..(i + 3).min(nx) {
                                let b = node(ii, jj, kk);
                                for c in 0..3 {
                                    for d in 0..3 {
                                        let (r, s) = (3 * b + d, 3 * a + c);
                                        if r != s {
                                            cols[s].push((r, 0.1 * hash(r, s)));
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        for (s, col) in cols.iter_mut().enumerate() {
            let sum: f64 = col.iter().map(|(_, v)| v.abs()).sum();
            let d = (sum + 0.5)
                * if negative_dofs.contains(&s) {
                    -1.0
                } else {
                    1.0
                };
            col.push((s, d));
            col.sort_by_key(|e| e.0);
        }
        let mut col_ptr = vec![0];
        let (mut row_idx, mut val) = (Vec::new(), Vec::new());
        for col in &cols {
            for &(r, v) in col {
                row_idx.push(r);
                val.push(v);
            }
            col_ptr.push(row_idx.len());
        }
        (col_ptr, row_idx, val)
    }

    fn matvec(col_ptr: &[usize], row_idx: &[usize], val: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        for j in 0..x.len() {
            for s in col_ptr[j]..col_ptr[j + 1] {
                y[row_idx[s]] += val[s] * x[j];
            }
        }
        y
    }

    /// Negative eigenvalues of the matrix, counted (Sylvester's law of inertia) by the
    /// pivots of a plain dense `L D L^T` of the whole, in the natural order.
    fn dense_negative(col_ptr: &[usize], row_idx: &[usize], val: &[f64]) -> usize {
        let n = col_ptr.len() - 1;
        let mut a = vec![0.0; n * n];
        for j in 0..n {
            for s in col_ptr[j]..col_ptr[j + 1] {
                a[row_idx[s] * n + j] = val[s];
            }
        }
        let mut negative = 0;
        for k in 0..n {
            let d = a[k * n + k];
            assert!(d.abs() > 1e-12, "a pivot of the reference vanishes");
            if d < 0.0 {
                negative += 1;
            }
            for i in k + 1..n {
                let l = a[i * n + k] / d;
                if l == 0.0 {
                    continue;
                }
                for j in k + 1..=i {
                    a[i * n + j] -= l * a[j * n + k];
                }
            }
        }
        negative
    }

    fn check(dims: [usize; 3], negative_dofs: &[usize]) -> usize {
        let (col_ptr, row_idx, val) = grid_matrix(dims, negative_dofs);
        let n = col_ptr.len() - 1;
        let identity: Vec<usize> = (0..row_idx.len()).collect();
        let mut split = SplitLdlt::new(&col_ptr, &row_idx, &identity, 0).expect("a split");
        // Two layers of nodes separate the domains.
        assert_eq!(split.sep.len(), 2 * 3 * dims[0] * dims[1]);
        let negative = split.factor(&val).expect("no vanishing pivot");
        assert_eq!(negative, dense_negative(&col_ptr, &row_idx, &val));
        let x_true: Vec<f64> = (0..n)
            .map(|i| ((i * 7919) % 113) as f64 / 50.0 - 1.0)
            .collect();
        let mut x = matvec(&col_ptr, &row_idx, &val, &x_true);
        split.solve(&mut x);
        let err = x
            .iter()
            .zip(&x_true)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-9, "largest error {err:e}");
        negative
    }

    #[test]
    fn split_ldlt_solves_a_definite_banded_system() {
        assert_eq!(check([3, 3, 24], &[]), 0);
    }

    #[test]
    fn split_ldlt_solves_an_indefinite_system_and_counts_its_negative_eigenvalues() {
        let n = 3 * 3 * 3 * 24;
        // Negative diagonal entries in both domains and in the separator (the middle of
        // the axis).
        let negative = [3, 200, n / 2 - 5, n / 2 + 3, n - 40, n - 2];
        assert_eq!(check([3, 3, 24], &negative), negative.len());
    }

    #[test]
    fn split_ldlt_declines_small_or_unsplittable_patterns() {
        let (col_ptr, row_idx, _) = grid_matrix([3, 3, 24], &[]);
        let identity: Vec<usize> = (0..row_idx.len()).collect();
        assert!(
            SplitLdlt::new(&col_ptr, &row_idx, &identity, MIN_DOFS).is_none(),
            "too small"
        );
        // A cube: any separator near the middle is wide.
        let (col_ptr, row_idx, _) = grid_matrix([6, 6, 6], &[]);
        let identity: Vec<usize> = (0..row_idx.len()).collect();
        assert!(
            SplitLdlt::new(&col_ptr, &row_idx, &identity, 0).is_none(),
            "no narrow separator"
        );
    }
}
