//! Force-extension curves of a muscle solid (the founding paper's Fig. 18): the insertion is
//! moved along the axis to each stretch `L / L0` with the origin fixed (both end faces
//! clamped), passively and at an activation, by quasi-static solves with continuation from
//! one stretch to the next.

use super::fusiform::{FIBRE_DIRECTION, MuscleSolid};
use super::output::{face_reaction, sample_stress};
use super::solver::{
    FemWorkspace, LoadCase, SolveReport, SolveStatus, assemble_residual, solve,
    solve_with_load_steps,
};
use super::{FemError, FemModel, FemOptions, MuscleMaterial, Volumetric};

/// One point of the curves.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ForceLengthPoint {
    /// Stretch `L / L0` of the muscle (insertion-origin distance over rest length).
    pub stretch: f64,
    /// Length (m).
    pub length_m: f64,
    /// Muscle tension of the passive muscle (N): the insertion reaction along the axis.
    pub passive_force_n: f64,
    /// Muscle tension at the activation (N).
    pub active_force_n: f64,
    /// Newton iterations of the passive solve.
    pub passive_iterations: usize,
    /// Newton iterations of the active solve.
    pub active_iterations: usize,
    /// Largest von Mises stress of the active solid (Pa), over a parametric sample grid.
    pub active_max_von_mises_pa: f64,
    /// Largest fibre stress of the active solid (Pa), same samples.
    pub active_max_fibre_stress_pa: f64,
    /// Both solves converged.
    pub converged: bool,
}

/// Parametric sample grid of the stress summaries of [`force_length_curves`].
pub const SUMMARY_GRID: [usize; 3] = [5, 5, 11];

/// A compiled muscle problem: model, end faces and axis.
#[derive(Debug, Clone)]
pub struct MuscleProblem {
    /// The model (origin and insertion faces fixed).
    pub model: FemModel,
    /// The solid it was built from.
    pub muscle: MuscleSolid,
}

impl MuscleProblem {
    /// Compiles `muscle` with both end faces clamped.
    pub fn new(
        muscle: MuscleSolid,
        material: MuscleMaterial,
        options: FemOptions,
    ) -> Result<Self, FemError> {
        let fixed: Vec<usize> = muscle
            .origin_face
            .iter()
            .chain(&muscle.insertion_face)
            .copied()
            .collect();
        let model = FemModel::new(
            muscle.solid.clone(),
            FIBRE_DIRECTION,
            material,
            options,
            &fixed,
        )?;
        Ok(Self { model, muscle })
    }

    /// The load case of stretch `stretch` at `activation`: insertion face moved by
    /// `(stretch - 1) L0` along the axis, origin face fixed.
    pub fn load_case(&self, stretch: f64, activation: f64) -> LoadCase {
        let mut prescribed = vec![0.0; self.model.n_dofs()];
        let d = (stretch - 1.0) * self.muscle.rest_length_m;
        for &a in &self.muscle.insertion_face {
            for c in 0..3 {
                prescribed[3 * a + c] = d * self.muscle.axis[c];
            }
        }
        LoadCase {
            prescribed_m: prescribed,
            activation,
            load_factor: 0.0,
        }
    }

    /// The fibre-bundle prediction of the state at `stretch` and `activation` (see
    /// [`BundlePrediction`]); `None` if the inputs are not finite or the stretch is out of
    /// the range [`BUNDLE_STRETCH_RANGE`] the bundle's sections can reach.
    pub fn predict(&self, stretch: f64, activation: f64) -> Option<BundlePrediction> {
        predict_bundle(self, stretch, activation)
    }

    /// One quasi-static solve of the state at `stretch` and `activation` from scratch
    /// (whatever the workspace held), by two starts, the second tried if the first fails:
    ///
    /// - from the fibre-bundle prediction ([`Self::predict`]), by
    ///   [`Self::solve_from_prediction`];
    /// - from the rest state, by [`solve`]'s load stepping.
    ///
    /// With the pointwise volumetric penalty ([`Volumetric::Pointwise`]) the prediction comes
    /// first: from rest, the first load step's linearisation meets fibres at the top of the
    /// active force-length curve and at the passive curve's foot, where the fibres' own
    /// stiffness vanishes, and on the 2,000-control-point biceps the load step fails however
    /// far it is halved. With the mean dilatation the rest state comes first: the element
    /// pressure leaves the volume inside an element free, the solution's `det F` strays far
    /// from the prediction's 1, and Newton's method does not reach it from there.
    ///
    /// If both fail, the report is the last one's and the workspace is left at rest.
    pub fn solve_state(&self, ws: &mut FemWorkspace, stretch: f64, activation: f64) -> SolveReport {
        let from_rest = |ws: &mut FemWorkspace| {
            ws.reset();
            solve(&self.model, ws, &self.load_case(stretch, activation))
        };
        let predicted = |ws: &mut FemWorkspace| self.solve_from_prediction(ws, stretch, activation);
        let converged = |r: &SolveReport| r.status == SolveStatus::Converged;
        let report = if self.model.options.volumetric == Volumetric::Pointwise {
            match predicted(ws) {
                Some(r) if converged(&r) => return r,
                _ => from_rest(ws),
            }
        } else {
            let r = from_rest(ws);
            if converged(&r) {
                return r;
            }
            match predicted(ws) {
                Some(p) if converged(&p) => return p,
                Some(p) => p,
                None => r,
            }
        };
        ws.reset();
        report
    }

    /// One quasi-static solve of the state at `stretch` and `activation`, started from the
    /// fibre-bundle prediction ([`Self::predict`]); `None` if there is no prediction or an
    /// element is inverted in it. If the solve fails, the workspace is left at rest.
    ///
    /// The prediction's residual `R(u_0)` is taken out at first and brought back in one
    /// load step: a residual homotopy, `R(u) - s R(u_0) = 0` from `s = 1`, which `u_0` solves,
    /// to `s = 0`, through the load factor of the workspace's external forces, so that a
    /// start too far for Newton's method is met by halving that step like any other. The
    /// workspace's own external forces are put back afterwards (the muscle's load cases do
    /// not use them).
    pub fn solve_from_prediction(
        &self,
        ws: &mut FemWorkspace,
        stretch: f64,
        activation: f64,
    ) -> Option<SolveReport> {
        let model = &self.model;
        let target = self.load_case(stretch, activation);
        let prediction = self.predict(stretch, activation);
        ws.reset();
        let prediction = prediction?;
        ws.u.copy_from_slice(&prediction.u);
        ws.activation = activation;
        let own_forces = std::mem::replace(&mut ws.f_ext, vec![0.0; model.n_dofs()]);
        ws.load_factor = 0.0;
        let report = if assemble_residual(model, ws) {
            for (i, f) in ws.f_ext.iter_mut().enumerate() {
                *f = if model.fixed[i] { 0.0 } else { ws.residual[i] };
            }
            ws.load_factor = 1.0;
            Some(solve_with_load_steps(model, ws, &target, 1))
        } else {
            None
        };
        ws.f_ext = own_forces;
        // A failed solve would leave the last converged state of the homotopy, which means
        // nothing without the homotopy's forces.
        if report
            .as_ref()
            .is_none_or(|r| r.status != SolveStatus::Converged)
        {
            ws.reset();
        }
        ws.load_factor = target.load_factor;
        report
    }

    /// Muscle tension (N): the support reaction on the insertion face along the axis
    /// (positive when the muscle pulls the insertion towards the origin).
    pub fn tension_n(&self, ws: &FemWorkspace) -> f64 {
        let r = face_reaction(ws, &self.muscle.insertion_face);
        r[0] * self.muscle.axis[0] + r[1] * self.muscle.axis[1] + r[2] * self.muscle.axis[2]
    }
}

/// Muscle stretches the fibre-bundle prediction covers: its sections' fibre stretches are
/// sought in this range.
pub const BUNDLE_STRETCH_RANGE: (f64, f64) = (0.3, 2.5);

/// The state of a fusiform muscle predicted by a fibre-bundle model: each cross-section,
/// at axial parameter `w` (proportional to the rest arc length, see
/// [`super::fusiform`]), is a bundle of parallel fibres in incompressible uniaxial tension,
/// with fibre stretch `lambda(w)` and lateral stretch `lambda(w)^(-1/2)`.
///
/// - Nominal stress of a section: `P(lambda) = mu (lambda - lambda^-2) + dW_f/dlambda`, the
///   neo-Hookean matrix's and the fibre term's (the along-fibre shear term vanishes in
///   uniaxial tension, and so does the volumetric one at `J = 1`).
/// - Equilibrium: the tension `T = A_0(w) P(lambda(w))` is the same in every section, with
///   `A_0(w) = pi r(w)^2` the rest area of the solid's circular section.
/// - Compatibility: `int_0^1 lambda(w) dw` is the muscle's stretch.
/// - `lambda(w)` is the smallest root of `P(lambda) = T / A_0(w)` (where `P` is not monotonic,
///   on the active curve's descending limb at high activation, the branch reached from
///   shorter fibres), which grows with `T`, so `T` is found by bisection.
///
/// The control points of the layer at Greville abscissa `w` move to `z(w) = L_0 int_0^w
/// lambda` along the axis, and their offsets from the axis are scaled by `lambda(w)^(-1/2)`;
/// the end faces take the supports' displacements. The zones next to the clamped end faces,
/// which hold the section's size, are not modelled; the prediction's residual lies mostly
/// there. On the 2,000-control-point biceps at 110 % stretch and 50 % activation it predicts
/// 137.3 N against the finite-element solution's 136.0 N, and belly fibres at 0.83 against
/// 0.84-0.90.
#[derive(Debug, Clone, PartialEq)]
pub struct BundlePrediction {
    /// Predicted muscle tension `T` (N).
    pub tension_n: f64,
    /// Predicted fibre stretch of the section at `w = 1/2`.
    pub belly_fibre_stretch: f64,
    /// Predicted fibre stretch of the end sections (`w = 0`, `1`).
    pub end_fibre_stretch: f64,
    /// Displacements of the control points (m), `3 n_points`.
    pub u: Vec<f64>,
}

/// Cells of the bundle's integrals over `w`.
const BUNDLE_CELLS: usize = 2000;

/// Step of the table of `P(lambda)` (stretch units).
const BUNDLE_TABLE_STEP: f64 = 1e-3;

fn predict_bundle(
    problem: &MuscleProblem,
    stretch: f64,
    activation: f64,
) -> Option<BundlePrediction> {
    let (lo, hi) = BUNDLE_STRETCH_RANGE;
    let valid =
        stretch.is_finite() && stretch > lo && stretch < hi && (0.0..=1.0).contains(&activation);
    if !valid {
        return None;
    }
    let mat = &problem.model.material;
    let spec = problem.muscle.spec;
    let l0 = problem.muscle.rest_length_m;
    let area = |w: f64| {
        let r = spec.end_radius_m
            + (spec.belly_radius_m - spec.end_radius_m) * (std::f64::consts::PI * w).sin();
        std::f64::consts::PI * r * r
    };
    // P(lambda) on a table, with its running maximum (non-decreasing), whose first entry at
    // or above a stress is where the smallest root of P(lambda) = stress lies.
    let n_table = ((hi - lo) / BUNDLE_TABLE_STEP).round() as usize + 1;
    let lambdas: Vec<f64> = (0..n_table)
        .map(|i| lo + i as f64 * BUNDLE_TABLE_STEP)
        .collect();
    let stress: Vec<f64> = lambdas
        .iter()
        .map(|&l| mat.mu_pa * (l - 1.0 / (l * l)) + mat.fibre_dw(l, activation).0)
        .collect();
    let mut running_max = stress.clone();
    for i in 1..n_table {
        running_max[i] = running_max[i].max(running_max[i - 1]);
    }
    let dw = 1.0 / BUNDLE_CELLS as f64;
    // The cells' sections: `1 / A_0` at their midpoints.
    let inv_area: Vec<f64> = (0..BUNDLE_CELLS)
        .map(|q| 1.0 / area((q as f64 + 0.5) * dw))
        .collect();
    let stretch_at_stress = |s: f64| -> f64 {
        let i = running_max.partition_point(|&m| m < s);
        if i == 0 {
            return lambdas[0];
        }
        if i >= n_table {
            return lambdas[n_table - 1];
        }
        let f = ((s - stress[i - 1]) / (stress[i] - stress[i - 1])).clamp(0.0, 1.0);
        lambdas[i - 1] + f * BUNDLE_TABLE_STEP
    };
    let mean_stretch = |tension: f64| -> f64 {
        inv_area
            .iter()
            .map(|ia| stretch_at_stress(tension * ia))
            .sum::<f64>()
            * dw
    };
    // Bracket: every section at the table's shortest stretch, and at its longest.
    let a_max = area(0.5).max(area(0.0));
    let (mut t_lo, mut t_hi) = (a_max * stress[0], a_max * running_max[n_table - 1]);
    if !(mean_stretch(t_lo) <= stretch && mean_stretch(t_hi) >= stretch) {
        return None;
    }
    // Bisection to the tension's round-off (or 60 halvings).
    for _ in 0..60 {
        if t_hi - t_lo <= 1e-13 * t_hi {
            break;
        }
        let mid = 0.5 * (t_lo + t_hi);
        if mean_stretch(mid) < stretch {
            t_lo = mid;
        } else {
            t_hi = mid;
        }
    }
    let tension = 0.5 * (t_lo + t_hi);
    let fibre_stretch = |tension: f64, w: f64| stretch_at_stress(tension / area(w));
    // z(w) / L0 at the cells' ends.
    let mut z_cells = Vec::with_capacity(BUNDLE_CELLS + 1);
    z_cells.push(0.0);
    for (q, ia) in inv_area.iter().enumerate() {
        let last = z_cells[q];
        z_cells.push(last + stretch_at_stress(tension * ia) * dw);
    }
    let z_at = |w: f64| -> f64 {
        let x = (w.clamp(0.0, 1.0) * BUNDLE_CELLS as f64).min(BUNDLE_CELLS as f64);
        let q = (x.floor() as usize).min(BUNDLE_CELLS - 1);
        z_cells[q] + (x - q as f64) * (z_cells[q + 1] - z_cells[q])
    };
    let solid = &problem.model.solid;
    let [nu, nv, nw] = solid.counts;
    let axis = problem.muscle.axis;
    let origin = spec.origin_m;
    let along = |x: [f64; 3]| -> f64 { (0..3).map(|c| (x[c] - origin[c]) * axis[c]).sum() };
    let mut u = vec![0.0; 3 * solid.n_points()];
    for k in 0..nw {
        let w = (along(solid.point(solid.index([nu / 2, nv / 2, k]))) / l0).clamp(0.0, 1.0);
        let (z, lateral) = if k == 0 {
            (0.0, 1.0)
        } else if k == nw - 1 {
            (stretch * l0, 1.0)
        } else {
            (z_at(w) * l0, 1.0 / fibre_stretch(tension, w).sqrt())
        };
        for j in 0..nv {
            for i in 0..nu {
                let a = solid.index([i, j, k]);
                let x = solid.point(a);
                let za = along(x);
                for c in 0..3 {
                    let offset = x[c] - origin[c] - za * axis[c];
                    u[3 * a + c] = origin[c] + z * axis[c] + lateral * offset - x[c];
                }
            }
        }
    }
    Some(BundlePrediction {
        tension_n: tension,
        belly_fibre_stretch: fibre_stretch(tension, 0.5),
        end_fibre_stretch: fibre_stretch(tension, 0.0),
        u,
    })
}

/// The passive and active force-extension curves at the given stretches (solved in
/// increasing order, each from the previous solution; a solve that fails so is done again
/// from scratch by [`MuscleProblem::solve_state`]).
pub fn force_length_curves(
    problem: &MuscleProblem,
    stretches: &[f64],
    activation: f64,
) -> Result<Vec<ForceLengthPoint>, FemError> {
    force_length_curves_with_progress(problem, stretches, activation, &mut |_, _, _| {})
}

/// [`force_length_curves`], calling `progress(done, total, point)` after each stretch (for
/// a progress bar over a sweep).
pub fn force_length_curves_with_progress(
    problem: &MuscleProblem,
    stretches: &[f64],
    activation: f64,
    progress: &mut dyn FnMut(usize, usize, &ForceLengthPoint),
) -> Result<Vec<ForceLengthPoint>, FemError> {
    if stretches.is_empty()
        || stretches
            .iter()
            .any(|s| !(s.is_finite() && *s > 0.3 && *s < 2.5))
    {
        return Err(FemError::InvalidInput(
            "stretches must be finite and in (0.3, 2.5)".into(),
        ));
    }
    if !(0.0..=1.0).contains(&activation) {
        return Err(FemError::InvalidInput(format!(
            "activation {activation} is outside [0, 1]"
        )));
    }
    let mut order: Vec<f64> = stretches.to_vec();
    order.sort_by(f64::total_cmp);
    let model = &problem.model;
    let mut passive = FemWorkspace::new(model);
    let mut active = FemWorkspace::new(model);
    let mut out = Vec::with_capacity(order.len());
    // A solve by continuation that fails is done again from scratch (by
    // `MuscleProblem::solve_state`, from the fibre-bundle prediction or the rest state).
    let solve_point = |ws: &mut FemWorkspace, s: f64, a: f64| {
        let r = solve(model, ws, &problem.load_case(s, a));
        if r.status == SolveStatus::Converged {
            r
        } else {
            problem.solve_state(ws, s, a)
        }
    };
    for (k, &s) in order.iter().enumerate() {
        let rp = solve_point(&mut passive, s, 0.0);
        if k == 0 {
            // Start the active branch from the passive state at the first stretch.
            active.u.copy_from_slice(&passive.u);
        }
        let ra = solve_point(&mut active, s, activation);
        let field = sample_stress(model, &active, SUMMARY_GRID);
        out.push(ForceLengthPoint {
            active_max_von_mises_pa: field.max_von_mises_pa,
            active_max_fibre_stress_pa: field.max_fibre_stress_pa,
            stretch: s,
            length_m: s * problem.muscle.rest_length_m,
            passive_force_n: problem.tension_n(&passive),
            active_force_n: problem.tension_n(&active),
            passive_iterations: rp.newton_iterations(),
            active_iterations: ra.newton_iterations(),
            converged: rp.status == SolveStatus::Converged && ra.status == SolveStatus::Converged,
        });
        if let Some(p) = out.last() {
            progress(k + 1, order.len(), p);
        }
    }
    Ok(out)
}
