//! The live stress overlay: a catalogue muscle's NURBS solid ([`muscle::fem`]) at the fibre
//! stretch and activation of the posture, solved warm from its last state, on a coarse solid
//! first and on a fine one once the posture has rested, and laid along the muscle's line on
//! the body.
//!
//! - [`StressTarget::of_session`] reads what a posture asks for: the fibre stretch of the
//!   muscle's line (path length less tendon slack length, over the optimal fibre length: an
//!   inextensible tendon) and its activation from the session's muscle solve
//!   ([`crate::muscle_overlay::MuscleOverlay`]), and where the line's ends are.
//! - [`StressSolid`] is one mesh level: the solid in its own frame (the catalogue's belly,
//!   both end faces clamped), its compiled problem and the workspace of its last solve, from
//!   which the next is made: the solid's state moves by one load step to the new stretch and
//!   activation (a few Newton iterations for a small posture change), and from scratch
//!   ([`MuscleProblem::solve_state`]) only when that fails or nothing was solved yet.
//! - [`LiveStress`] schedules the solves: each posture change asks the coarse solid again
//!   (the newest posture wins: a change while a solve runs is solved after it), and once the
//!   posture has rested [`REST_S`] the fine solid; it hands the work out as [`StressWork`]
//!   to run on a worker thread and takes the results back ([`LiveStress::finish`]). The
//!   overlay shown is the newest result, the fine one once it is in, placed rigidly along
//!   the line's ends of the newest posture: the material and the supports are objective, so
//!   a rigid motion of the solid moves its stress field with it.
//!
//! Nothing here waits: the caller (the app's frame) runs the work elsewhere and polls.

use std::time::Instant;

use glam::{DQuat, DVec3, Vec3};
use muscle::fem::force_length::MuscleProblem;
use muscle::fem::fusiform::{MUSCLES, MuscleEntry, build_fusiform};
use muscle::fem::output::sample_stress;
use muscle::fem::{FemOptions, FemWorkspace, MuscleMaterial, SolveStatus, solve_with_load_steps};

use crate::{Session, StageError};

/// The muscle-set line each catalogue muscle's solid follows on the body (right side).
pub fn path_line(muscle: &str) -> &'static str {
    match muscle {
        "biceps_short" => "r_BICshort",
        "brachialis" => "r_BRA",
        "triceps_long" => "r_TRIlong",
        _ => "r_BIClong",
    }
}

/// The catalogue entry called `muscle`, or the first one.
pub fn catalogue_entry(muscle: &str) -> MuscleEntry {
    MuscleEntry::by_name(muscle).unwrap_or(MUSCLES[0])
}

/// Fibre stretches the solids are solved at: a posture's stretch is clamped into this range,
/// inside the support of Blemker's (2005) active force-length curve (0.4 to 1.6).
pub const STRETCH_RANGE: (f64, f64) = (0.5, 1.5);

/// Seconds a posture must rest before the fine solid is solved for it.
pub const REST_S: f64 = 0.3;

/// Parametric grid of the stress samples ([`sample_stress`]).
const SAMPLE_GRID: [usize; 3] = [6, 6, 12];

/// What the overlay solves for at a posture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StressTarget {
    /// Fibre stretch `L_f / L_opt` of the muscle, clamped into [`STRETCH_RANGE`].
    pub stretch: f64,
    /// Activation in [0, 1].
    pub activation: f64,
    /// First point of the muscle's line (world, m).
    pub origin_m: DVec3,
    /// Last point of the muscle's line (world, m).
    pub insertion_m: DVec3,
}

impl StressTarget {
    /// The target of catalogue muscle `muscle` at `session`'s posture: the fibre stretch of
    /// its line, `(L_path - L_ts) / L_opt` (inextensible tendon; `L_ts` and `L_opt` the
    /// line's tendon slack and optimal fibre lengths scaled to the body), its activation in
    /// the session's muscle solve, and its ends. `None` while the session solves no muscle
    /// activations ([`Session::set_muscles_shown`]) or the body has no such line.
    /// Allocates nothing.
    pub fn of_session(session: &Session, muscle: &str) -> Option<StressTarget> {
        let m = session.analyses.muscles.as_ref()?;
        let i = m.index(path_line(muscle))?;
        let line = m.muscle(i)?;
        let length = m.path_length_m(&session.data, i);
        let fibre = (length - line.tendon_slack_length_m) / line.optimal_fibre_length_m;
        let mut points = m.path_in_world(&session.data, i);
        let origin = points.next()?.as_dvec3();
        let insertion = points.last()?.as_dvec3();
        let activation = m.activation(i);
        (fibre.is_finite() && activation.is_finite()).then(|| StressTarget {
            stretch: fibre.clamp(STRETCH_RANGE.0, STRETCH_RANGE.1),
            activation: activation.clamp(0.0, 1.0),
            origin_m: origin,
            insertion_m: insertion,
        })
    }

    /// Whether `self` and `other` ask for the same solve (stretch and activation within
    /// `1e-9`), wherever the line lies.
    pub fn same_state(&self, other: &StressTarget) -> bool {
        (self.stretch - other.stretch).abs() <= 1e-9
            && (self.activation - other.activation).abs() <= 1e-9
    }
}

/// A mesh level of the solids.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StressLevel {
    /// One knot span across, eight along (the CLI's default): a few milliseconds warm.
    Coarse,
    /// Two spans across, twenty-four along.
    Fine,
}

impl StressLevel {
    /// Knot spans (across, along) of the level's solid.
    pub fn spans(self) -> (usize, usize) {
        match self {
            StressLevel::Coarse => (1, 8),
            StressLevel::Fine => (2, 24),
        }
    }

    fn index(self) -> usize {
        match self {
            StressLevel::Coarse => 0,
            StressLevel::Fine => 1,
        }
    }
}

/// How one solve went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StressSolve {
    /// The solve converged.
    pub converged: bool,
    /// It started from the last solved state (else from scratch).
    pub warm: bool,
    /// Newton iterations (tangent factorisations), the failed warm attempt's included.
    pub newton_iterations: usize,
    /// Seconds the solve took (the worker's clock).
    pub solve_s: f64,
}

/// One mesh level of a catalogue muscle's solid: the solid in its own frame with both end
/// faces clamped, its compiled problem, and the state of its last solve.
pub struct StressSolid {
    level: StressLevel,
    entry: MuscleEntry,
    problem: MuscleProblem,
    ws: FemWorkspace,
    /// Stretch and activation of the converged state `ws` holds.
    solved: Option<(f64, f64)>,
}

impl std::fmt::Debug for StressSolid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StressSolid")
            .field("level", &self.level)
            .field("muscle", &self.entry.name)
            .field("solved", &self.solved)
            .finish()
    }
}

impl StressSolid {
    /// The solid of `entry` at `level`, at rest (compiles the model and its symbolic
    /// factorisation).
    pub fn new(entry: MuscleEntry, level: StressLevel) -> Result<StressSolid, StageError> {
        let (across, along) = level.spans();
        let solid = build_fusiform(&entry.spec(across, along))?;
        let problem = MuscleProblem::new(solid, MuscleMaterial::default(), FemOptions::default())?;
        let ws = FemWorkspace::new(&problem.model);
        Ok(StressSolid {
            level,
            entry,
            problem,
            ws,
            solved: None,
        })
    }

    /// The mesh level.
    pub fn level(&self) -> StressLevel {
        self.level
    }

    /// The compiled problem.
    pub fn problem(&self) -> &MuscleProblem {
        &self.problem
    }

    /// The workspace: the state of the last solve.
    pub fn workspace(&self) -> &FemWorkspace {
        &self.ws
    }

    /// Solves the state at `stretch` and `activation`: from the last converged state by one
    /// load step (halved if need be), or, if there is none or that fails, from scratch
    /// ([`MuscleProblem::solve_state`]). On failure the next solve starts from scratch.
    pub fn solve(&mut self, stretch: f64, activation: f64) -> StressSolve {
        let t0 = Instant::now();
        let mut newton = 0;
        if self.solved.is_some() {
            let target = self.problem.load_case(stretch, activation);
            let r = solve_with_load_steps(&self.problem.model, &mut self.ws, &target, 1);
            newton += r.newton_iterations();
            if r.status == SolveStatus::Converged {
                self.solved = Some((stretch, activation));
                return StressSolve {
                    converged: true,
                    warm: true,
                    newton_iterations: newton,
                    solve_s: t0.elapsed().as_secs_f64(),
                };
            }
        }
        let r = self.problem.solve_state(&mut self.ws, stretch, activation);
        newton += r.newton_iterations();
        let converged = r.status == SolveStatus::Converged;
        self.solved = converged.then_some((stretch, activation));
        StressSolve {
            converged,
            warm: false,
            newton_iterations: newton,
            solve_s: t0.elapsed().as_secs_f64(),
        }
    }

    /// The stress field of the state held, in the solid's own frame.
    pub fn field(&self, solve: StressSolve) -> SolidField {
        let field = sample_stress(&self.problem.model, &self.ws, SAMPLE_GRID);
        let spec = &self.problem.muscle.spec;
        let origin = DVec3::from(spec.origin_m);
        let axis = DVec3::from(self.problem.muscle.axis);
        let stretch = self.solved.map_or(1.0, |(s, _)| s);
        SolidField {
            samples: field
                .surface
                .iter()
                .map(|s| (DVec3::from(s.x_m), s.von_mises_pa))
                .collect(),
            centre_m: origin + axis * (0.5 * stretch * self.problem.muscle.rest_length_m),
            axis,
            force_n: self.problem.tension_n(&self.ws),
            solve,
        }
    }
}

/// A solved stress field in the solid's own frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SolidField {
    /// Surface samples: deformed position (solid frame, m) and von Mises stress (Pa).
    pub samples: Vec<(DVec3, f64)>,
    /// Centre of the deformed solid's axis (solid frame, m): midway between its end faces.
    pub centre_m: DVec3,
    /// The solid's axis, origin to insertion (solid frame, unit).
    pub axis: DVec3,
    /// Muscle tension at the insertion (N).
    pub force_n: f64,
    /// How the solve went.
    pub solve: StressSolve,
}

/// A stress sample on the solid's surface (world, m) and its von Mises stress (Pa).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceStress {
    /// Position (world, m).
    pub position: Vec3,
    /// Von Mises stress (Pa).
    pub von_mises_pa: f64,
}

/// The stress overlay: a solved field laid along the muscle's line.
#[derive(Debug, Clone, PartialEq)]
pub struct StressOverlay {
    /// Catalogue muscle name.
    pub muscle: String,
    /// Activation solved.
    pub activation: f64,
    /// Fibre stretch solved.
    pub stretch: f64,
    /// The mesh level solved.
    pub level: StressLevel,
    /// Whether the solve converged.
    pub converged: bool,
    /// Whether it started from the last state.
    pub warm: bool,
    /// Newton iterations of the solve.
    pub newton_iterations: usize,
    /// Seconds the solve took.
    pub solve_s: f64,
    /// Muscle force at the insertion (N).
    pub force_n: f64,
    /// Surface samples (world).
    pub samples: Vec<SurfaceStress>,
    /// Largest von Mises stress over them (Pa).
    pub max_von_mises_pa: f64,
    /// Median von Mises stress of the samples (Pa).
    pub median_von_mises_pa: f64,
    /// 95th percentile of the samples' von Mises stress (Pa): the top of the colour scale
    /// (the largest values sit at isolated points of the solid's degenerate axis and ends).
    pub p95_von_mises_pa: f64,
}

impl StressOverlay {
    /// The overlay of `field` (of catalogue muscle `muscle` at `level`, solved at `target`'s
    /// stretch and activation), its solid centred on the segment between `placement`'s line
    /// ends and turned from its own axis onto that segment's direction (the shortest arc).
    pub fn place(
        muscle: &str,
        level: StressLevel,
        solved: &StressTarget,
        field: &SolidField,
        placement: &StressTarget,
    ) -> StressOverlay {
        let mut o = StressOverlay {
            muscle: muscle.to_owned(),
            activation: solved.activation,
            stretch: solved.stretch,
            level,
            converged: field.solve.converged,
            warm: field.solve.warm,
            newton_iterations: field.solve.newton_iterations,
            solve_s: field.solve.solve_s,
            force_n: field.force_n,
            samples: Vec::with_capacity(field.samples.len()),
            max_von_mises_pa: 0.0,
            median_von_mises_pa: 0.0,
            p95_von_mises_pa: 0.0,
        };
        o.move_to(field, placement);
        let mut finite: Vec<f64> = field
            .samples
            .iter()
            .map(|s| s.1)
            .filter(|v| v.is_finite())
            .collect();
        o.max_von_mises_pa = finite.iter().copied().fold(0.0, f64::max);
        o.median_von_mises_pa = quantile(&mut finite, 0.5);
        o.p95_von_mises_pa = quantile(&mut finite, 0.95);
        o
    }

    /// Lays the samples of `field` along `placement`'s line (see [`Self::place`]), reusing
    /// the sample buffer.
    pub fn move_to(&mut self, field: &SolidField, placement: &StressTarget) {
        let axis = (placement.insertion_m - placement.origin_m)
            .try_normalize()
            .unwrap_or(DVec3::NEG_Z);
        let mid = 0.5 * (placement.origin_m + placement.insertion_m);
        let turn = DQuat::from_rotation_arc(field.axis, axis);
        self.samples.clear();
        self.samples
            .extend(field.samples.iter().map(|&(x, vm)| SurfaceStress {
                position: (mid + turn * (x - field.centre_m)).as_vec3(),
                von_mises_pa: vm,
            }));
    }

    /// Centre of the samples (world, m).
    pub fn center(&self) -> Vec3 {
        self.samples.iter().map(|s| s.position).sum::<Vec3>() / self.samples.len().max(1) as f32
    }
}

/// The `q` quantile (0..1) of `values` (NaN-free, sorted here).
fn quantile(values: &mut [f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let k = ((values.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    values[k]
}

/// A solve handed out by [`LiveStress::next_work`], to run on a worker thread.
#[derive(Debug)]
pub struct StressWork {
    solid: StressSolid,
    target: StressTarget,
    revision: u64,
}

impl StressWork {
    /// The level it solves.
    pub fn level(&self) -> StressLevel {
        self.solid.level
    }

    /// The target it solves.
    pub fn target(&self) -> &StressTarget {
        &self.target
    }

    /// Solves (warm where it can) and samples the stress field.
    pub fn run(mut self) -> StressDone {
        let solve = self
            .solid
            .solve(self.target.stretch, self.target.activation);
        let field = self.solid.field(solve);
        StressDone {
            solid: self.solid,
            target: self.target,
            revision: self.revision,
            field,
        }
    }
}

/// A finished [`StressWork`], for [`LiveStress::finish`].
#[derive(Debug)]
pub struct StressDone {
    solid: StressSolid,
    target: StressTarget,
    revision: u64,
    field: SolidField,
}

impl StressDone {
    /// The field solved.
    pub fn field(&self) -> &SolidField {
        &self.field
    }

    /// The target solved.
    pub fn target(&self) -> &StressTarget {
        &self.target
    }
}

/// The live overlay's schedule: the coarse and fine solids of one catalogue muscle, the
/// newest posture's target and the results shown (see the module docs).
#[derive(Debug)]
pub struct LiveStress {
    entry: MuscleEntry,
    /// The solids by level, `None` while lent to a worker.
    solids: [Option<StressSolid>; 2],
    /// The newest target, its revision (one more per change of stretch or activation) and
    /// when it changed (the caller's clock, s).
    latest: Option<StressTarget>,
    revision: u64,
    changed_at_s: f64,
    /// The revision each level was last asked to solve.
    asked: [Option<u64>; 2],
    /// The field shown: its level, target and revision.
    shown: Option<(StressLevel, StressTarget, u64, SolidField)>,
    overlay: Option<StressOverlay>,
}

impl LiveStress {
    /// The live overlay of catalogue muscle `muscle` (compiles its coarse and fine solids).
    pub fn new(muscle: &str) -> Result<LiveStress, StageError> {
        let entry = catalogue_entry(muscle);
        Ok(LiveStress {
            entry,
            solids: [
                Some(StressSolid::new(entry, StressLevel::Coarse)?),
                Some(StressSolid::new(entry, StressLevel::Fine)?),
            ],
            latest: None,
            revision: 0,
            changed_at_s: 0.0,
            asked: [None, None],
            shown: None,
            overlay: None,
        })
    }

    /// The catalogue muscle.
    pub fn muscle(&self) -> &'static str {
        self.entry.name
    }

    /// The newest posture's target (`None` for a posture without muscle activations).
    /// Returns whether the overlay moved (its line's ends changed). Allocates nothing.
    pub fn set_target(&mut self, target: Option<StressTarget>, now_s: f64) -> bool {
        let Some(target) = target else {
            self.latest = None;
            return false;
        };
        if self.latest == Some(target) {
            return false;
        }
        if !self.latest.is_some_and(|l| l.same_state(&target)) {
            self.revision += 1;
            self.changed_at_s = now_s;
        }
        self.latest = Some(target);
        match (&mut self.overlay, &self.shown) {
            (Some(o), Some((_, _, _, field))) => {
                o.move_to(field, &target);
                true
            }
            _ => false,
        }
    }

    /// The next solve to run, if any (call until `None`): the coarse solid for the newest
    /// target if it was not asked for it yet, and the fine one once the newest target has
    /// rested [`REST_S`] (`now_s` on the clock of [`Self::set_target`]). A solid solving
    /// elsewhere is asked again when it comes back.
    pub fn next_work(&mut self, now_s: f64) -> Option<StressWork> {
        let target = self.latest?;
        let rested = now_s - self.changed_at_s >= REST_S;
        for level in [StressLevel::Coarse, StressLevel::Fine] {
            let k = level.index();
            let due = self.asked[k] != Some(self.revision)
                && (level == StressLevel::Coarse || rested)
                && !self.shows(StressLevel::Fine, self.revision);
            if due && let Some(solid) = self.solids[k].take() {
                self.asked[k] = Some(self.revision);
                return Some(StressWork {
                    solid,
                    target,
                    revision: self.revision,
                });
            }
        }
        None
    }

    /// Whether the field shown is of `level` and revision `revision`.
    fn shows(&self, level: StressLevel, revision: u64) -> bool {
        self.shown
            .as_ref()
            .is_some_and(|(l, _, r, _)| *l == level && *r == revision)
    }

    /// Takes a finished solve back: its solid is ready for the next, and its field is shown
    /// if it is the newest there is (a coarse field replaces an older one, a fine field any
    /// field of its revision or older; a field of an older revision than the one shown is
    /// dropped). Returns whether the overlay changed.
    pub fn finish(&mut self, done: StressDone) -> bool {
        let level = done.solid.level;
        self.solids[level.index()] = Some(done.solid);
        let newer = match &self.shown {
            None => true,
            Some((shown_level, _, shown_revision, _)) => {
                done.revision > *shown_revision
                    || (done.revision == *shown_revision
                        && level == StressLevel::Fine
                        && *shown_level == StressLevel::Coarse)
            }
        };
        if !newer {
            return false;
        }
        let placement = self.latest.unwrap_or(done.target);
        self.overlay = Some(StressOverlay::place(
            self.entry.name,
            level,
            &done.target,
            &done.field,
            &placement,
        ));
        self.shown = Some((level, done.target, done.revision, done.field));
        true
    }

    /// The overlay to draw, if a solve has finished.
    pub fn overlay(&self) -> Option<&StressOverlay> {
        self.overlay.as_ref()
    }

    /// Whether a solid is out on a worker.
    pub fn busy(&self) -> bool {
        self.solids.iter().any(Option::is_none)
    }

    /// Whether the fine field of the newest target is shown (nothing more to solve until
    /// the posture changes).
    pub fn settled(&self) -> bool {
        self.latest.is_some() && self.shows(StressLevel::Fine, self.revision)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;

    fn session_at(elbow_rad: f64) -> Session {
        let scene = Scene::from_json(
            &format!(
                r#"{{"anthropometry": {{"preset": "P50M"}},
                    "initial_posture": {{"r_elbow_flexion": {elbow_rad}}},
                    "loads": [{{"point": "r_palm", "mass_kg": 4.0}}]}}"#
            ),
            None,
        )
        .expect("scene");
        let mut s = Session::from_scene(&scene).expect("session");
        s.set_muscles_shown(true);
        s
    }

    #[test]
    fn the_biceps_target_follows_the_elbow_and_its_stress_field_the_stretch() {
        let straight = session_at(0.2);
        let bent = session_at(1.6);
        let a = StressTarget::of_session(&straight, "biceps_long").expect("target");
        let b = StressTarget::of_session(&bent, "biceps_long").expect("target");
        // Elbow flexion shortens the biceps; the load in the hand needs more of it bent.
        assert!(
            b.stretch < a.stretch - 0.05,
            "{} -> {}",
            a.stretch,
            b.stretch
        );
        assert!((0.6..1.4).contains(&a.stretch), "{}", a.stretch);
        assert!(b.activation > 0.0, "{b:?}");
        assert!(StressTarget::of_session(&session_at(0.2), "biceps_long").is_some());
        // Without the muscle solve there is no target.
        let mut off = session_at(0.2);
        off.set_muscles_shown(false);
        assert!(StressTarget::of_session(&off, "biceps_long").is_none());
    }

    #[test]
    fn a_fully_active_isometric_biceps_carries_about_sigma_max_along_its_line() {
        let w = session_at(0.5);
        let line = StressTarget::of_session(&w, "biceps_long").expect("target");
        let entry = catalogue_entry("biceps_long");
        let mut solid = StressSolid::new(entry, StressLevel::Coarse).expect("solid");
        let mut overlay = |activation: f64| {
            let solved = StressTarget {
                stretch: 1.0,
                activation,
                ..line
            };
            let s = solid.solve(1.0, activation);
            assert!(s.converged, "{s:?}");
            let field = solid.field(s);
            StressOverlay::place("biceps_long", StressLevel::Coarse, &solved, &field, &line)
        };
        let passive = overlay(0.0);
        let active = overlay(1.0);
        // Fully active fibres at their optimal length carry about sigma_max (0.3 MPa,
        // Blemker 2005): the median von Mises stress is of that order.
        let m = active.median_von_mises_pa;
        assert!((1e5..1e6).contains(&m), "median von Mises {m} Pa");
        assert!(active.p95_von_mises_pa >= m);
        // Isometric and fully active: the muscle pulls (tension) and is far more stressed.
        assert!(active.force_n > 50.0, "{} N", active.force_n);
        assert!(active.max_von_mises_pa > 10.0 * passive.max_von_mises_pa.max(1.0));
        // The samples lie along the line, centred on it: within the belly radius when
        // passive, and, active, within the radius of a belly that shortens (an
        // incompressible section grows as 1/sqrt(lambda): 1.5 r at fibres shortened to 0.45,
        // the foot of the active force-length curve).
        let axis = (line.insertion_m - line.origin_m).normalize();
        let mid = 0.5 * (line.origin_m + line.insertion_m);
        let r = (entry.pcsa_m2() / std::f64::consts::PI).sqrt();
        for (o, bound) in [(&passive, 1.05 * r), (&active, 1.5 * r)] {
            for s in &o.samples {
                let p = s.position.as_dvec3() - mid;
                let along = p.dot(axis);
                let off = (p - axis * along).length();
                assert!(off < bound, "sample {off} m off the line, radius {r}");
                assert!(along.abs() <= 0.5 * entry.optimal_fibre_length_m + 1e-3);
            }
        }
    }

    #[test]
    fn a_warm_solve_reaches_the_cold_solve_of_the_same_state() {
        // Identity: the state reached warm from another posture's solution is the one solved
        // from scratch, to the solver's tolerance.
        let entry = catalogue_entry("biceps_long");
        let mut warm = StressSolid::new(entry, StressLevel::Coarse).expect("solid");
        let first = warm.solve(1.05, 0.3);
        assert!(first.converged && !first.warm, "{first:?}");
        let second = warm.solve(0.98, 0.45);
        assert!(second.converged && second.warm, "{second:?}");
        let mut cold = StressSolid::new(entry, StressLevel::Coarse).expect("solid");
        let c = cold.solve(0.98, 0.45);
        assert!(c.converged && !c.warm);
        assert!(
            second.newton_iterations < c.newton_iterations,
            "warm {second:?}, cold {c:?}"
        );
        let (tw, tc) = (
            warm.problem().tension_n(warm.workspace()),
            cold.problem().tension_n(cold.workspace()),
        );
        assert!(
            (tw - tc).abs() < 1e-6 * tc.abs(),
            "tensions {tw} and {tc} N"
        );
        let scale = cold
            .workspace()
            .u
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = warm
            .workspace()
            .u
            .iter()
            .zip(&cold.workspace().u)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            diff < 1e-6 * scale,
            "displacements {diff} m apart of {scale}"
        );
    }

    #[test]
    fn the_schedule_solves_the_newest_posture_coarse_then_fine_once_rested() {
        let mut live = LiveStress::new("biceps_long").expect("live");
        let straight = StressTarget::of_session(&session_at(0.3), "biceps_long").expect("t");
        let bent = StressTarget::of_session(&session_at(1.2), "biceps_long").expect("t");
        assert!(live.next_work(0.0).is_none(), "nothing asked yet");
        live.set_target(Some(straight), 0.0);
        let coarse = live.next_work(0.01).expect("coarse work");
        assert_eq!(coarse.level(), StressLevel::Coarse);
        assert!(
            live.next_work(0.02).is_none(),
            "the fine solid waits for rest"
        );
        // A posture change while the coarse solid is out: it is asked again on its return.
        live.set_target(Some(bent), 0.05);
        assert!(live.next_work(0.06).is_none(), "the coarse solid is out");
        assert!(live.finish(coarse.run()));
        let shown = live.overlay().expect("shown").clone();
        assert_eq!(shown.level, StressLevel::Coarse);
        assert!((shown.stretch - straight.stretch).abs() < 1e-12);
        let again = live.next_work(0.1).expect("the newest posture");
        assert_eq!(again.level(), StressLevel::Coarse);
        assert!((again.target().stretch - bent.stretch).abs() < 1e-12);
        assert!(live.finish(again.run()));
        let coarse_bent = live.overlay().expect("shown").clone();
        // The stress field follows the stretch (and the activation).
        assert_ne!(coarse_bent.median_von_mises_pa, shown.median_von_mises_pa);
        assert!(live.next_work(0.2).is_none(), "not rested yet");
        // Rested: the fine solid, whose field then stays until the posture changes.
        let fine = live.next_work(0.05 + REST_S).expect("fine work");
        assert_eq!(fine.level(), StressLevel::Fine);
        assert!(live.finish(fine.run()));
        let o = live.overlay().expect("shown").clone();
        assert_eq!(o.level, StressLevel::Fine);
        assert!(o.converged, "{o:?}");
        assert!(live.settled() && !live.busy());
        assert!(live.next_work(10.0).is_none());
        // The fine and coarse tensions of the same state are close (the mesh's error).
        let rel = (o.force_n - coarse_bent.force_n).abs() / o.force_n.abs().max(1.0);
        assert!(
            rel < 0.1,
            "fine {} N, coarse {} N",
            o.force_n,
            coarse_bent.force_n
        );
        // The samples lie along the newest line, within the belly radius of its axis.
        let axis = (bent.insertion_m - bent.origin_m).normalize();
        let r = (catalogue_entry("biceps_long").pcsa_m2() / std::f64::consts::PI).sqrt();
        for s in &o.samples {
            let p = s.position.as_dvec3() - bent.origin_m;
            let off = (p - axis * p.dot(axis)).length();
            assert!(off < 1.6 * r, "sample {off} m off the line, radius {r} m");
        }
    }
}
