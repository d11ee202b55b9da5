//! Posture prediction solves: one cold solve of a [`PostureProblem`] and the real-time
//! [`IkSession`] the app re-solves every frame (the founding paper's "advanced IK"; the app's
//! own damped-least-squares "standard IK" is contrasted with it).

use glam::DVec3;
use serde::{Deserialize, Serialize};
use skeleton::Data;

use crate::posture::{
    HARD_WEIGHT, MeasureValues, PlaneSide, PointRef, PostureConstraint, PostureProblem, Priority,
    RowOwner,
};
use crate::sqp::{NlpProblem, SolveReport, SqpOptions, SqpSolver, SqpStart, SqpStatus};

/// The posture problem as the SQP sees it: only the DOF that some constraint or coupled
/// measure depends on are variables. Every other DOF enters the objective alone (joint
/// displacement and discomfort are sums over DOF), so its optimum is found once, exactly, by a
/// one-dimensional search ([`separable_optimum`]), and frozen DOF keep their value. For the
/// body with its hands free of constraints this removes the 50 finger DOF from the QP.
#[derive(Debug, Clone)]
pub struct ReducedPosture {
    /// The full problem.
    pub problem: PostureProblem,
    /// Full DOF index of each variable.
    active: Vec<usize>,
    /// The full posture; inactive DOF hold their fixed or separable-optimal value.
    q: Vec<f64>,
    grad: Vec<f64>,
    jac_eq: Vec<f64>,
    jac_ineq: Vec<f64>,
    lb: Vec<f64>,
    ub: Vec<f64>,
}

impl ReducedPosture {
    /// Wraps `problem` at posture `q0` (length `nv`; invalid input falls back to neutral) and
    /// chooses the variables. Call [`ReducedPosture::restructure`] after changing the
    /// problem's constraints, weights, frozen DOF or options.
    pub fn new(problem: PostureProblem, q0: &[f64]) -> Self {
        let n = problem.n();
        let q = if q0.len() == n && q0.iter().all(|v| v.is_finite()) {
            q0.to_vec()
        } else {
            problem.model.neutral.clone()
        };
        let mut r = ReducedPosture {
            problem,
            active: Vec::with_capacity(n),
            q,
            grad: vec![0.0; n],
            jac_eq: Vec::new(),
            jac_ineq: Vec::new(),
            lb: vec![0.0; n],
            ub: vec![0.0; n],
        };
        r.restructure();
        r
    }

    /// Re-chooses the variables and the values of the others, and lays out the rows from the
    /// current posture (allocates).
    pub fn restructure(&mut self) {
        let p = &mut self.problem;
        let m = &*p.model;
        let n = m.nv();
        let mut needed = vec![false; n];
        let mark = |j: usize, needed: &mut Vec<bool>| {
            let mut k = j;
            while k != skeleton::model::NO_PARENT && !needed[k] {
                needed[k] = true;
                k = m.parents[k];
            }
        };
        for c in &p.constraints {
            match c {
                PostureConstraint::Target { point, .. }
                | PostureConstraint::Plane { point, .. } => mark(point.joint, &mut needed),
                PostureConstraint::Axis { joint, .. } => mark(*joint, &mut needed),
            }
        }
        if p.options.self_collision || !p.obstacles.is_empty() {
            for s in &m.spheres {
                mark(s.joint, &mut needed);
            }
        }
        if let (Some(_), true) = (p.look_at, p.weights.vision != 0.0)
            && let Some(g) = crate::measures::Gaze::of_body(m)
        {
            mark(g.head_joint, &mut needed);
        }
        if p.weights.potential_energy != 0.0 {
            needed.iter_mut().for_each(|x| *x = true);
        }
        if p.balance.is_some() {
            // The centre of pressure depends on every segment's mass and the loads' points.
            // The DOF that carry only light segments (under 1 % of the body: the fingers,
            // 0.1-0.3 % each) stay out of the QP; moving them across their whole range moves
            // the centre of mass by well under a millimetre, and the rows' value still counts
            // them at their fixed values (exact, only not a variable).
            let light = 0.01 * m.total_mass_kg();
            for j in 0..n {
                if m.mass_kg[j] >= light {
                    mark(j, &mut needed);
                }
            }
            if let Some(b) = &p.balance {
                for pt in b.loads.iter().map(|l| &l.0).chain(&b.hull) {
                    mark(pt.joint, &mut needed);
                }
            }
        }
        p.bounds(&mut self.lb, &mut self.ub);
        self.active.clear();
        for i in 0..n {
            if p.frozen[i] {
                self.q[i] = p.frozen_values[i];
            } else if needed[i] {
                self.active.push(i);
                self.q[i] = self.q[i].clamp(self.lb[i], self.ub[i]);
            } else {
                self.q[i] = separable_optimum(p, i, self.lb[i], self.ub[i]);
            }
        }
        let _ = p.prepare(&self.q);
        let mut held = vec![true; n];
        for &i in &self.active {
            held[i] = false;
        }
        p.hold_constant(&held, &self.q);
        let na = self.active.len();
        self.jac_eq = vec![0.0; p.m_eq() * n];
        self.jac_ineq = vec![0.0; p.m_ineq() * n];
        debug_assert!(na <= n);
    }

    /// Re-chooses the collision pairs near the current posture (per frame; no allocation).
    pub fn prepare(&mut self) {
        let _ = self.problem.prepare(&self.q);
    }

    /// The full posture (inactive DOF included).
    pub fn posture(&self) -> &[f64] {
        &self.q
    }

    /// Full DOF index of each variable.
    pub fn active(&self) -> &[usize] {
        &self.active
    }

    /// Sets the active DOF of the full posture from the variables `x`.
    pub fn set_variables(&mut self, x: &[f64]) {
        for (k, &i) in self.active.iter().enumerate() {
            if let Some(v) = x.get(k) {
                self.q[i] = *v;
            }
        }
    }

    /// Writes the variables of the full posture `q` (or of the current posture, when `q` has
    /// the wrong length) into `x`.
    pub fn variables(&self, q: &[f64], x: &mut [f64]) {
        let src = if q.len() == self.q.len() { q } else { &self.q };
        for (k, &i) in self.active.iter().enumerate() {
            if let Some(v) = x.get_mut(k) {
                *v = src[i].clamp(self.lb[i], self.ub[i]);
            }
        }
    }

    /// Moves each variable of `x` (the variables, [`ReducedPosture::variables`]) that sits on
    /// a joint limit, where its discomfort penalty `Q` is at its flat maximum, a tenth of its
    /// range into the range (where `Q` has fallen to about 2e-3); returns whether any moved.
    /// On the limit `Q` is about 1 with a slope near 0 and a large negative curvature, so a
    /// posture held there by the constraints' multipliers can be stationary without being a
    /// minimum, which a quasi-Newton solver cannot tell: a knee straight in a standing
    /// posture cost about 1 of discomfort where a slight bend costs almost nothing.
    pub fn move_off_limit_maxima(&self, x: &mut [f64]) -> bool {
        let p = &self.problem;
        if p.weights.discomfort.is_nan() || p.weights.discomfort <= 0.0 {
            return false;
        }
        let m = &*p.model;
        let mut moved = false;
        for (k, &i) in self.active.iter().enumerate() {
            let (Some(v), Some(&w)) = (x.get_mut(k), p.dof_weights.get(i)) else {
                continue;
            };
            let range = m.upper[i] - m.lower[i];
            if range.is_nan() || range <= 0.0 || w.is_nan() || w <= 0.0 {
                continue;
            }
            let (lower, upper) = ((*v - m.lower[i]) / range, (m.upper[i] - *v) / range);
            let inside = if lower < LIMIT_MAXIMUM_X {
                m.lower[i] + LIMIT_ESCAPE_FRACTION * range
            } else if upper < LIMIT_MAXIMUM_X {
                m.upper[i] - LIMIT_ESCAPE_FRACTION * range
            } else {
                continue;
            };
            if inside >= self.lb[i] && inside <= self.ub[i] {
                *v = inside;
                moved = true;
            }
        }
        moved
    }

    /// Replaces the full posture (inactive DOF keep their fixed values).
    pub fn set_posture(&mut self, q: &[f64]) {
        if q.len() == self.q.len() && q.iter().all(|v| v.is_finite()) {
            for &i in &self.active {
                self.q[i] = q[i].clamp(self.lb[i], self.ub[i]);
            }
        }
    }
}

/// The minimizer over `[lb, ub]` of the part of the objective that depends on DOF `i` alone
/// (weighted joint displacement and discomfort): neutral where no limit penalty reaches it,
/// else a scan of 16 points of the interval around neutral that can hold the minimum, refined
/// by golden section: exact to about 1e-8 of that interval, and global for these smooth
/// terms.
pub fn separable_optimum(p: &PostureProblem, i: usize, lb: f64, ub: f64) -> f64 {
    let m = &*p.model;
    let w = p.dof_weights[i];
    let range = m.upper[i] - m.lower[i];
    if w == 0.0 || range <= 0.0 || ub <= lb {
        return m.neutral[i].clamp(lb, ub);
    }
    let wd = p.weights.joint_displacement;
    let wc = p.weights.discomfort;
    // Where both limit penalties vanish at neutral (to 1e-30, see `limit_penalty`), neutral is
    // the minimum: the displacement term is zero there and every term is non-negative.
    let xn = (m.neutral[i] - m.lower[i]) / range;
    let (lo, hi) = crate::measures::PENALTY_NEGLIGIBLE;
    if (wd + wc / crate::measures::DISCOMFORT_G) * w > 0.0
        && xn >= lo
        && 1.0 - xn >= lo
        && xn <= hi
        && (lb..=ub).contains(&m.neutral[i])
    {
        return m.neutral[i];
    }
    let phi = |q: f64| {
        let d = (q - m.neutral[i]) / range;
        let mut f = wd * w * d * d;
        if wc != 0.0 {
            let qu = crate::measures::limit_penalty((m.upper[i] - q) / range).0;
            let ql = crate::measures::limit_penalty((q - m.lower[i]) / range).0;
            f += wc * (w * d * d / crate::measures::DISCOMFORT_G + qu + ql);
        }
        f
    };
    // phi(q) >= c (q - qN)^2 with c the displacement curvature, so the minimum is within
    // sqrt(phi(qN) / c) of neutral: scan only there.
    let c = (wd + wc / crate::measures::DISCOMFORT_G) * w / (range * range);
    let qn = m.neutral[i];
    let (lo, hi) = if c > 0.0 && (lb..=ub).contains(&qn) {
        let r = (phi(qn) / c).sqrt() * (1.0 + 1e-9);
        ((qn - r).max(lb), (qn + r).min(ub))
    } else {
        (lb, ub)
    };
    let samples = 16;
    let h = (hi - lo) / samples as f64;
    let (mut best, mut best_f) = (lo, phi(lo));
    for k in 1..=samples {
        let q = lo + h * k as f64;
        let f = phi(q);
        if f < best_f {
            best = q;
            best_f = f;
        }
    }
    let (mut a, mut b) = ((best - h).max(lo), (best + h).min(hi));
    let g = 0.618_033_988_749_894_9;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (phi(c), phi(d));
    for _ in 0..36 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = phi(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = phi(d);
        }
    }
    let q = 0.5 * (a + b);
    if phi(q) <= best_f { q } else { best }
}

impl NlpProblem for ReducedPosture {
    fn dims(&self) -> (usize, usize, usize) {
        (
            self.active.len(),
            self.problem.m_eq(),
            self.problem.m_ineq(),
        )
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        for (k, &i) in self.active.iter().enumerate() {
            if let (Some(l), Some(u)) = (lb.get_mut(k), ub.get_mut(k)) {
                *l = self.lb[i];
                *u = self.ub[i];
            }
        }
    }

    fn eval(
        &mut self,
        x: &[f64],
        want_derivatives: bool,
        f: &mut f64,
        grad: &mut [f64],
        c_eq: &mut [f64],
        jac_eq: &mut [f64],
        c_ineq: &mut [f64],
        jac_ineq: &mut [f64],
    ) {
        self.set_variables(x);
        let n = self.q.len();
        let na = self.active.len();
        let ok = self.problem.evaluate(
            &self.q,
            want_derivatives,
            f,
            &mut self.grad,
            c_eq,
            &mut self.jac_eq,
            c_ineq,
            &mut self.jac_ineq,
        );
        if ok.is_err() {
            *f = f64::NAN;
            return;
        }
        if want_derivatives {
            for (k, &i) in self.active.iter().enumerate() {
                grad[k] = self.grad[i];
            }
            for (full, reduced) in [
                (&self.jac_eq, &mut *jac_eq),
                (&self.jac_ineq, &mut *jac_ineq),
            ] {
                for (row_full, row) in full
                    .chunks_exact(n)
                    .zip(reduced.chunks_exact_mut(na.max(1)))
                {
                    for (k, &i) in self.active.iter().enumerate() {
                        row[k] = row_full[i];
                    }
                }
            }
        }
    }

    fn elastic_weights(&mut self, w_eq: &mut [f64], w_ineq: &mut [f64]) -> bool {
        let p = &self.problem;
        let (eq, ineq) = p.row_owners();
        let weight = |o: &RowOwner| match o {
            RowOwner::Constraint(k) => match p.constraints.get(*k) {
                Some(PostureConstraint::Target { priority, .. }) => priority.weight(),
                _ => HARD_WEIGHT,
            },
            RowOwner::Unused => 1.0,
            RowOwner::SelfCollision(..) | RowOwner::Obstacle(..) | RowOwner::Balance(_) => {
                HARD_WEIGHT
            }
        };
        for (w, o) in w_eq.iter_mut().zip(eq) {
            *w = weight(o);
        }
        for (w, o) in w_ineq.iter_mut().zip(ineq) {
            *w = weight(o);
        }
        true
    }

    fn known_curvature(&mut self, x: &[f64], diag: &mut [f64]) -> bool {
        // The joint displacement and discomfort of each variable (their walls near the joint
        // limits change curvature by orders of magnitude within a tenth of the range).
        self.set_variables(x);
        self.problem
            .separable_curvature(&self.q, &self.active, diag);
        true
    }

    fn initial_hessian_diagonal(&mut self, x: &[f64], diag: &mut [f64]) -> bool {
        // The curvature of the range-normalized joint displacement, 2 w / R^2, with a floor
        // that gives the root DOF (no objective curvature) a sensible step scale, plus that
        // of the released targets' distances. (Measured and left out: the discomfort walls'
        // curvature max(0, Q'') / R^2 and the constraints' |λ ∂²c|, which made the cold
        // benchmark take 27 and 38 iterations (median of 40 seeds) instead of 23.)
        self.grad.fill(0.0);
        if self.problem.released.iter().any(|&r| r) {
            self.set_variables(x);
            if self
                .problem
                .released_curvature(&self.q, &mut self.grad)
                .is_err()
            {
                return false;
            }
        }
        let p = &self.problem;
        let m = &p.model;
        let wd =
            p.weights.joint_displacement + p.weights.discomfort / crate::measures::DISCOMFORT_G;
        for (d, &i) in diag.iter_mut().zip(&self.active) {
            let range = (m.upper[i] - m.lower[i]).max(1e-3);
            *d = (2.0 * wd * p.dof_weights[i] / (range * range)).max(0.05) + self.grad[i];
        }
        true
    }
}

/// How far a solved posture is from meeting one constraint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConstraintResidual {
    /// Index of the constraint in [`PostureProblem::constraints`].
    pub constraint: usize,
    /// `target`, `plane` or `axis`.
    pub kind: String,
    /// Distance to the target (m), signed distance outside the plane's feasible side (m,
    /// positive = violated), or angle from the direction (rad).
    pub residual: f64,
}

/// How far the posture held in `data` (after forward kinematics) is from meeting `c`: the
/// distance to a target (m), the signed distance outside a plane's feasible side (m, positive =
/// violated), or the angle of an axis from its direction (rad). Allocates nothing.
pub fn constraint_residual(c: &PostureConstraint, data: &Data) -> f64 {
    let at = |p: &PointRef| {
        data.world_from_joint
            .get(p.joint)
            .map_or(DVec3::splat(f64::NAN), |t| {
                t.transform_point3(p.point_in_joint)
            })
    };
    match c {
        PostureConstraint::Target { point, target, .. } => at(point).distance(*target),
        PostureConstraint::Plane {
            point,
            normal,
            offset,
            side,
        } => {
            let v = normal.dot(at(point)) - offset;
            match side {
                PlaneSide::On => v.abs(),
                PlaneSide::Above => (-v).max(0.0),
            }
        }
        PostureConstraint::Axis {
            joint,
            axis_in_joint,
            direction,
        } => match data.world_from_joint.get(*joint) {
            Some(t) => (t.matrix3 * *axis_in_joint)
                .dot(*direction)
                .clamp(-1.0, 1.0)
                .acos(),
            None => f64::NAN,
        },
    }
}

/// The kind of a constraint as the residual lists name it: `target`, `plane` or `axis`.
pub fn constraint_kind(c: &PostureConstraint) -> &'static str {
    match c {
        PostureConstraint::Target { .. } => "target",
        PostureConstraint::Plane { .. } => "plane",
        PostureConstraint::Axis { .. } => "axis",
    }
}

/// The residual of every user constraint at the posture held in `problem.data` (after FK).
pub fn constraint_residuals(problem: &PostureProblem) -> Vec<ConstraintResidual> {
    problem
        .constraints
        .iter()
        .enumerate()
        .map(|(k, c)| ConstraintResidual {
            constraint: k,
            kind: constraint_kind(c).into(),
            residual: constraint_residual(c, &problem.data),
        })
        .collect()
}

/// Result of a posture solve.
#[derive(Debug, Clone)]
pub struct PostureSolution {
    /// The posture (length `nv`).
    pub q: Vec<f64>,
    /// Solver report.
    pub report: SolveReport,
    /// Every measure at `q`.
    pub measures: MeasureValues,
    /// Residual of every user constraint at `q`.
    pub residuals: Vec<ConstraintResidual>,
    /// Multipliers at `q` in the convention of [`crate::sqp`]: over all DOF,
    /// `∇f = J_E^T λ_E + J_I^T λ_I + z_l - z_u` with the rows of
    /// [`PostureProblem::evaluate`]. `lambda_eq` and `lambda_ineq` and the bound multipliers
    /// of the solved DOF come from the SQP; the DOF the SQP does not see (frozen, or
    /// separable and solved in one dimension) get the bound multiplier their gradient needs
    /// when they sit on a bound, zero otherwise. For an [`SqpStatus::Unreachable`] result they
    /// belong to the problem with the released targets.
    pub multipliers: Multipliers,
}

/// Lagrange multipliers of a posture solution (see [`PostureSolution::multipliers`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Multipliers {
    /// Equality rows (length `m_eq`).
    pub eq: Vec<f64>,
    /// Inequality rows (length `m_ineq`, `>= 0`).
    pub ineq: Vec<f64>,
    /// Lower bounds of the DOF (length `nv`, `>= 0`).
    pub lower: Vec<f64>,
    /// Upper bounds of the DOF (length `nv`, `>= 0`).
    pub upper: Vec<f64>,
}

impl Multipliers {
    /// The solver's multipliers, the bound ones scattered to the full DOF of `reduced`.
    fn of(solver: &SqpSolver, reduced: &ReducedPosture) -> Multipliers {
        let n = reduced.posture().len();
        let (mut lower, mut upper) = (vec![0.0; n], vec![0.0; n]);
        for (k, &i) in reduced.active().iter().enumerate() {
            lower[i] = solver.lambda_lower()[k];
            upper[i] = solver.lambda_upper()[k];
        }
        Multipliers {
            eq: solver.lambda_eq().to_vec(),
            ineq: solver.lambda_ineq().to_vec(),
            lower,
            upper,
        }
    }

    /// Bound multipliers of the DOF that are not variables (`active`), from the gradient of
    /// the Lagrangian at `q`: `z_l = max(0, r)` on a lower bound, `z_u = max(0, -r)` on an
    /// upper one, `r = ∂f/∂q_i - (J^T λ)_i`.
    fn complete(&mut self, active: &[usize], problem: &mut PostureProblem, q: &[f64]) {
        let (n, me, mi) = (problem.n(), problem.m_eq(), problem.m_ineq());
        if self.eq.len() != me || self.ineq.len() != mi {
            return;
        }
        let mut f = 0.0;
        let (mut g, mut ce, mut ci) = (vec![0.0; n], vec![0.0; me], vec![0.0; mi]);
        let (mut je, mut ji) = (vec![0.0; me * n], vec![0.0; mi * n]);
        if problem
            .evaluate(q, true, &mut f, &mut g, &mut ce, &mut je, &mut ci, &mut ji)
            .is_err()
        {
            return;
        }
        let (mut lb, mut ub) = (vec![0.0; n], vec![0.0; n]);
        problem.bounds(&mut lb, &mut ub);
        let mut is_var = vec![false; n];
        for &i in active {
            is_var[i] = true;
        }
        for i in (0..n).filter(|&i| !is_var[i]) {
            let mut r = g[i];
            for (j, l) in self.eq.iter().enumerate() {
                r -= l * je[j * n + i];
            }
            for (j, l) in self.ineq.iter().enumerate() {
                r -= l * ji[j * n + i];
            }
            self.lower[i] = if q[i] <= lb[i] { r.max(0.0) } else { 0.0 };
            self.upper[i] = if q[i] >= ub[i] { (-r).max(0.0) } else { 0.0 };
        }
    }
}

/// Re-evaluates the problem at `q` (so `problem.measures` and `problem.data` match it);
/// returns the objective and the largest constraint violation.
fn refresh(problem: &mut PostureProblem, q: &[f64]) -> (f64, f64) {
    let (n, me, mi) = (problem.n(), problem.m_eq(), problem.m_ineq());
    let mut f = 0.0;
    let (mut g, mut ce, mut ci) = (vec![0.0; n], vec![0.0; me], vec![0.0; mi]);
    let _ = problem.evaluate(q, false, &mut f, &mut g, &mut ce, &mut [], &mut ci, &mut []);
    let viol = ce
        .iter()
        .map(|c| c.abs())
        .chain(ci.iter().map(|c| -c))
        .fold(0.0, f64::max);
    (f, viol)
}

/// Distance of target constraint `k` from its target at the posture of the last FK in
/// `problem.data` (`None` for other constraints).
fn target_distance(problem: &PostureProblem, k: usize) -> Option<f64> {
    match problem.constraints.get(k) {
        Some(PostureConstraint::Target { point, target, .. }) => Some(
            problem.data.world_from_joint[point.joint]
                .transform_point3(point.point_in_joint)
                .distance(*target),
        ),
        _ => None,
    }
}

/// Soft targets farther than this from their target (m) after a failed solve are released.
const RELEASE_DISTANCE_M: f64 = 1e-6;

/// One more solve of `solve_posture`'s phases, within what is left of the time budget; adds
/// its counts to `total`.
fn solve_phase(
    solver: &mut SqpSolver,
    reduced: &mut ReducedPosture,
    x: &mut [f64],
    start: SqpStart,
    budget_us: Option<u64>,
    total: &mut SolveReport,
) -> SolveReport {
    if let Some(us) = budget_us {
        let spent = (total.secs * 1e6) as u64;
        solver.options.time_budget_us = Some(us.saturating_sub(spent).max(1));
    }
    let r = solver.solve(reduced, x, start);
    total.secs += r.secs;
    total.iterations += r.iterations;
    total.evaluations += r.evaluations;
    total.qp_iterations += r.qp_iterations;
    r
}

/// Solves the posture problem from `q0` (cold start). Allocates the solver; for per-frame
/// solves use [`IkSession`].
///
/// When the constraints cannot all be met, the soft targets ([`Priority::Soft`]) still away
/// from their targets are released ([`PostureProblem::released`]: their distances become
/// part of the objective) and the problem is solved again from `q0`: the result is the
/// closest posture with the hard constraints kept, reported as [`SqpStatus::Unreachable`]
/// with each constraint's residual. A last solve from there with the targets as constraints
/// again tells targets that only seemed unreachable (phase 1 stopped early) from those that
/// are. When only hard constraints are violated, the SQP's elastic mode
/// ([`SqpOptions::elastic_mode`]) returns the point closest to meeting them.
///
/// The collision pairs follow the solve: the pairs near `q0` become constraints
/// ([`PostureProblem::prepare`]); when the solution overlaps a pair that was not one of
/// them (a sphere inside an obstacle far from `q0`, which no constraint near `q0` saw, or a
/// self-collision pair), those pairs are required ([`PostureProblem::require_pairs`]) and the
/// problem is solved again, from that solution with its quasi-Newton matrix when the solve
/// converged (from `q0` otherwise), until the solution overlaps nothing new (at most
/// [`MAX_PAIR_ROUNDS`] solves; a solution that still overlaps is a
/// [`SqpStatus::NumericalFailure`]). The report counts the iterations and the time of every
/// solve.
pub fn solve_posture(
    problem: PostureProblem,
    q0: &[f64],
    options: SqpOptions,
) -> (PostureSolution, PostureProblem) {
    let mut problem = problem;
    let (mut required_self, mut required_obstacle) = (Vec::new(), Vec::new());
    let (mut found_self, mut found_obstacle) = (Vec::new(), Vec::new());
    let (mut iterations, mut evaluations, mut qp_iterations, mut secs) = (0, 0, 0, 0.0);
    let mut round = 0;
    let mut seed: Option<(SqpSolver, Vec<f64>)> = None;
    loop {
        problem.require_pairs(&required_self, &required_obstacle);
        let (mut sol, p, carried) = solve_posture_once(problem, q0, options, seed.take());
        seed = carried;
        problem = p;
        round += 1;
        iterations += sol.report.iterations;
        evaluations += sol.report.evaluations;
        qp_iterations += sol.report.qp_iterations;
        secs += sol.report.secs;
        found_self.clear();
        found_obstacle.clear();
        let _ = problem.overlapping_pairs(&sol.q, &mut found_self, &mut found_obstacle);
        found_self.retain(|p| !required_self.contains(p));
        found_obstacle.retain(|p| !required_obstacle.contains(p));
        let done = found_self.is_empty() && found_obstacle.is_empty();
        if done || round >= MAX_PAIR_ROUNDS {
            sol.report.iterations = iterations;
            sol.report.evaluations = evaluations;
            sol.report.qp_iterations = qp_iterations;
            sol.report.secs = secs;
            if !done {
                // Still overlapping after the last round: not a solution.
                sol.report.status = SqpStatus::NumericalFailure;
            }
            // The last check ran forward kinematics at the solution: the problem's data holds
            // its kinematics, as the callers read them.
            return (sol, problem);
        }
        required_self.extend_from_slice(&found_self);
        required_obstacle.extend_from_slice(&found_obstacle);
    }
}

/// Within this fraction of its range from a joint limit a variable counts as on the limit's
/// flat maximum of the discomfort penalty ([`ReducedPosture::move_off_limit_maxima`]).
pub const LIMIT_MAXIMUM_X: f64 = 1e-3;
/// How far into its range [`ReducedPosture::move_off_limit_maxima`] moves such a variable.
pub const LIMIT_ESCAPE_FRACTION: f64 = 0.1;

/// Most iterations phase 1 of a cold solve spends in elastic mode before phase 2 relaxes the
/// soft targets instead.
pub const PHASE1_ELASTIC_ITERATIONS: usize = 30;

/// Most solves of [`solve_posture`] while it adds the collision pairs a solution crossed.
pub const MAX_PAIR_ROUNDS: usize = 6;

/// One solve of [`solve_posture`] with the pairs the problem has.
fn solve_posture_once(
    problem: PostureProblem,
    q0: &[f64],
    options: SqpOptions,
    seed: Option<(SqpSolver, Vec<f64>)>,
) -> (
    PostureSolution,
    PostureProblem,
    Option<(SqpSolver, Vec<f64>)>,
) {
    let mut reduced = ReducedPosture::new(problem, q0);
    let mut x = vec![0.0; reduced.active().len()];
    reduced.variables(&[], &mut x);
    let x0 = x.clone();
    // Phase 1 solves the problem as it is, through elastic mode where the linearised
    // constraints are inconsistent (from the standing start they can be at the first step,
    // e.g. an elbow held on a plane with the hand turned: stopping there declared a reachable
    // target unreachable), leaving it once they are consistent again; at most
    // [`PHASE1_ELASTIC_ITERATIONS`] in it (an unreachable target would otherwise converge
    // there first, in the l1 sense phase 2 improves on). Where it ends violated,
    // phase 2 relaxes the soft targets itself from the start (Euclidean distances give a
    // better closest posture than the l1 elastic mode) and keeps elastic mode for the hard
    // constraints.
    let phase1 = SqpOptions {
        elastic_iterations: PHASE1_ELASTIC_ITERATIONS,
        ..options
    };
    // A later round starts where the last converged, with its quasi-Newton matrix: the
    // posture there differs from the optimum with the new pairs by the overlap they remove.
    let (mut solver, start) = match seed {
        Some((mut s, x1)) if s.dims() == reduced.dims() && x1.len() == x.len() => {
            s.options = phase1;
            x.copy_from_slice(&x1);
            (s, SqpStart::WarmWithHessian)
        }
        _ => (SqpSolver::for_problem(&reduced, phase1), SqpStart::Cold),
    };
    let mut report = solver.solve(&mut reduced, &mut x, start);
    solver.options.elastic_iterations = options.elastic_iterations;
    let mut multipliers = Multipliers::of(&solver, &reduced);
    let failed = !matches!(
        report.status,
        SqpStatus::Converged | SqpStatus::InvalidInput | SqpStatus::TimeLimit
    );
    if failed && report.max_violation > options.feas_tol {
        reduced.set_variables(&x);
        let q = reduced.posture().to_vec();
        refresh(&mut reduced.problem, &q);
        let p = &reduced.problem;
        let released: Vec<bool> = (0..p.constraints.len())
            .map(|k| {
                matches!(
                    p.constraints[k],
                    PostureConstraint::Target {
                        priority: Priority::Soft,
                        ..
                    }
                ) && target_distance(p, k).is_some_and(|d| d > RELEASE_DISTANCE_M)
            })
            .collect();
        if released.iter().any(|&r| r) {
            let count = released.iter().filter(|&&r| r).count() as f64;
            reduced.problem.released = released;
            let mut x2 = x0.clone();
            // The released distances add about w to the objective's gradient, and the closest
            // posture needs no 1e-6 stationarity: the test is 100 (1 + w k) times looser.
            let w = reduced.problem.release_weight;
            solver.options.opt_tol = options.opt_tol * 100.0 * (1.0 + w * count);
            let r2 = solve_phase(
                &mut solver,
                &mut reduced,
                &mut x2,
                SqpStart::Cold,
                options.time_budget_us,
                &mut report,
            );
            solver.options.opt_tol = options.opt_tol;
            if matches!(r2.status, SqpStatus::Converged | SqpStatus::Unreachable) {
                x.copy_from_slice(&x2);
                multipliers = Multipliers::of(&solver, &reduced);
                report.status = SqpStatus::Unreachable;
                report.kkt_residual = r2.kkt_residual;
                report.elastic = r2.elastic;
                // Phase 3: the targets as constraints again, from the closest posture: a
                // target only seemed unreachable when phase 1 stopped for another reason (a
                // poor first quasi-Newton model); for a truly unreachable one the linearised
                // constraints are inconsistent again within a few iterations.
                if r2.status == SqpStatus::Converged {
                    reduced.problem.released.clear();
                    solver.options.elastic_mode = false;
                    let r3 = solve_phase(
                        &mut solver,
                        &mut reduced,
                        &mut x2,
                        SqpStart::Cold,
                        options.time_budget_us,
                        &mut report,
                    );
                    solver.options.elastic_mode = options.elastic_mode;
                    if r3.status == SqpStatus::Converged {
                        x.copy_from_slice(&x2);
                        multipliers = Multipliers::of(&solver, &reduced);
                        report.status = SqpStatus::Converged;
                        report.kkt_residual = r3.kkt_residual;
                        report.elastic = false;
                    }
                }
            } else if r2.status != SqpStatus::InvalidInput {
                report.status = r2.status;
            }
            reduced.problem.released.clear();
        } else if options.elastic_mode {
            // Only hard constraints are violated: the SQP's own elastic mode finds the point
            // closest to them (in the weighted l1 sense).
            let mut x2 = x0.clone();
            let r = solve_phase(
                &mut solver,
                &mut reduced,
                &mut x2,
                SqpStart::Cold,
                options.time_budget_us,
                &mut report,
            );
            if r.status != SqpStatus::InvalidInput {
                x.copy_from_slice(&x2);
                multipliers = Multipliers::of(&solver, &reduced);
                report.status = r.status;
                report.kkt_residual = r.kkt_residual;
                report.elastic = r.elastic;
            }
        }
    }
    // A converged posture with a variable on a limit's flat penalty maximum may be a saddle:
    // solved again from there with those variables inside their ranges, the lower objective
    // is kept (never a worse posture, one more solve where it applies).
    if report.status == SqpStatus::Converged && reduced.problem.released.is_empty() {
        let mut y = x.clone();
        if reduced.move_off_limit_maxima(&mut y) {
            reduced.set_variables(&x);
            let q = reduced.posture().to_vec();
            let (f0, _) = refresh(&mut reduced.problem, &q);
            // From the converged solve's quasi-Newton matrix and multipliers: the rest of the
            // posture is where it was.
            let r = solve_phase(
                &mut solver,
                &mut reduced,
                &mut y,
                SqpStart::WarmWithHessian,
                options.time_budget_us,
                &mut report,
            );
            reduced.set_variables(&y);
            let q = reduced.posture().to_vec();
            let (f1, v1) = refresh(&mut reduced.problem, &q);
            if r.status == SqpStatus::Converged
                && v1 <= options.feas_tol.max(1e-9)
                && f1 < f0 - 1e-9 * (1.0 + f0.abs())
            {
                x.copy_from_slice(&y);
                multipliers = Multipliers::of(&solver, &reduced);
                report.kkt_residual = r.kkt_residual;
            }
        }
    }
    reduced.set_variables(&x);
    let q = reduced.posture().to_vec();
    let active = std::mem::take(&mut reduced.active);
    let mut problem = reduced.problem;
    multipliers.complete(&active, &mut problem, &q);
    let (f, viol) = refresh(&mut problem, &q);
    report.objective = f;
    report.max_violation = viol;
    (
        PostureSolution {
            measures: problem.measures,
            residuals: constraint_residuals(&problem),
            q,
            report,
            multipliers,
        },
        problem,
        (report.status == SqpStatus::Converged).then_some((solver, x)),
    )
}

/// The real-time posture solver behind dragging hot points: targets change each frame, each
/// frame's solve is warm-started from the previous one (posture, multipliers, Hessian) and
/// time-boxed, and the session always holds the best posture found so far.
///
/// Per frame: [`IkSession::set_target`] for the dragged points, then [`IkSession::solve_frame`].
/// After construction nothing allocates unless the problem's structure changes
/// ([`IkSession::structure_changed`]), which rebuilds the solver.
#[derive(Debug)]
pub struct IkSession {
    reduced: ReducedPosture,
    solver: SqpSolver,
    x: Vec<f64>,
    trial: Vec<f64>,
    prev_rows: Vec<crate::posture::RowOwner>,
    lam_eq: Vec<f64>,
    lam_ineq: Vec<f64>,
    warm: bool,
    /// Report of the last frame.
    pub last_report: Option<SolveReport>,
}

impl IkSession {
    /// A session on `problem` starting at posture `q0`. `options.time_budget_us` is the
    /// per-frame budget (default 1000 us when `None`).
    pub fn new(problem: PostureProblem, q0: &[f64], mut options: SqpOptions) -> Self {
        if options.time_budget_us.is_none() {
            options.time_budget_us = Some(1000);
        }
        let reduced = ReducedPosture::new(problem, q0);
        let solver = SqpSolver::for_problem(&reduced, options);
        let mut x = vec![0.0; reduced.active().len()];
        reduced.variables(&[], &mut x);
        let rows = reduced.problem.m_ineq();
        IkSession {
            trial: x.clone(),
            x,
            solver,
            prev_rows: Vec::with_capacity(rows),
            lam_eq: vec![0.0; reduced.problem.m_eq()],
            lam_ineq: vec![0.0; rows],
            warm: false,
            last_report: None,
            reduced,
        }
    }

    /// The problem (read).
    pub fn problem(&self) -> &PostureProblem {
        &self.reduced.problem
    }

    /// The problem (edit its constraints, weights or options, then call
    /// [`IkSession::structure_changed`] unless only targets or weights changed).
    pub fn problem_mut(&mut self) -> &mut PostureProblem {
        &mut self.reduced.problem
    }

    /// The current (best) posture, all DOF.
    pub fn posture(&self) -> &[f64] {
        self.reduced.posture()
    }

    /// Replaces the posture (e.g. after undo); the next frame starts cold from it.
    pub fn set_posture(&mut self, q: &[f64]) {
        self.reduced.set_posture(q);
        self.reduced.variables(&[], &mut self.x);
        self.warm = false;
    }

    /// Moves the target of constraint `k` (a [`PostureConstraint::Target`]). Non-finite
    /// targets and other constraint kinds are ignored and reported as `false`.
    pub fn set_target(&mut self, k: usize, target: DVec3) -> bool {
        if !target.is_finite() {
            return false;
        }
        match self.reduced.problem.constraints.get_mut(k) {
            Some(PostureConstraint::Target { target: t, .. }) => {
                *t = target;
                true
            }
            _ => false,
        }
    }

    /// Call after adding or removing constraints or obstacles, freezing DOF or changing
    /// options or weights that switch a measure on or off (allocates).
    pub fn structure_changed(&mut self) {
        self.reduced.restructure();
        let options = self.solver.options;
        self.solver = SqpSolver::for_problem(&self.reduced, options);
        self.x = vec![0.0; self.reduced.active().len()];
        self.reduced.variables(&[], &mut self.x);
        self.trial = self.x.clone();
        self.prev_rows = Vec::with_capacity(self.reduced.problem.m_ineq());
        self.lam_eq = vec![0.0; self.reduced.problem.m_eq()];
        self.lam_ineq = vec![0.0; self.reduced.problem.m_ineq()];
        self.warm = false;
    }

    /// Per-frame time budget in microseconds.
    pub fn set_budget_us(&mut self, us: u64) {
        self.solver.options.time_budget_us = Some(us.max(1));
    }

    /// Solves one frame from the current posture, warm-started and time-boxed. The posture is
    /// replaced only by a finite result, so it is always the best posture found so far.
    pub fn solve_frame(&mut self) -> SolveReport {
        // Re-choose the collision pairs near the current posture.
        self.prev_rows.clear();
        self.prev_rows
            .extend_from_slice(self.reduced.problem.row_owners().1);
        self.reduced.prepare();
        let rows = self.reduced.problem.row_owners().1;
        let same_rows = self.prev_rows == rows;
        if self.warm && !same_rows {
            // Pairs keep their slots while they stay chosen, so only the rows that changed
            // owner lose their multipliers; the curvature of those rows (mostly inactive
            // pairs entering or leaving the margin) is left to the updates.
            self.lam_ineq.copy_from_slice(self.solver.lambda_ineq());
            for (l, (a, b)) in self
                .lam_ineq
                .iter_mut()
                .zip(self.prev_rows.iter().zip(rows))
            {
                if a != b {
                    *l = 0.0;
                }
            }
            self.lam_eq.copy_from_slice(self.solver.lambda_eq());
            self.solver.set_multipliers(&self.lam_eq, &self.lam_ineq);
        }
        let start = if self.warm {
            SqpStart::WarmWithHessian
        } else {
            SqpStart::Cold
        };
        self.trial.copy_from_slice(&self.x);
        let report = self.solver.solve(&mut self.reduced, &mut self.trial, start);
        let usable = !matches!(report.status, SqpStatus::InvalidInput)
            && self.trial.iter().all(|v| v.is_finite());
        if usable {
            self.x.copy_from_slice(&self.trial);
            self.warm = !matches!(report.status, SqpStatus::NumericalFailure);
        } else {
            self.warm = false;
        }
        self.reduced.set_variables(&self.x);
        let mut report = report;
        // A frame converges with the pairs chosen at its start; a posture that moved into a
        // pair none of them covered (a sphere entering an obstacle it was far from) is not a
        // solution yet: the next frame chooses that pair and goes on.
        if report.status == SqpStatus::Converged {
            let r = &mut self.reduced;
            if r.problem.overlaps_uncovered_pair(&r.q).unwrap_or(true) {
                report.status = SqpStatus::MaxIterations;
            }
        }
        self.last_report = Some(report);
        report
    }

    /// Residuals of the user constraints at the current posture.
    pub fn residuals(&mut self) -> Vec<ConstraintResidual> {
        let q = self.reduced.posture().to_vec();
        refresh(&mut self.reduced.problem, &q);
        constraint_residuals(&self.reduced.problem)
    }
}
