//! The muscle-activation overlay: the shipped muscle sets on the avatar's body, their
//! activations for the posture's static joint torques by static optimization (the founding
//! paper's eq. (4), [`muscle::PostureActivations`]), drawn as lines along each muscle's path
//! coloured by activation, with the joints the muscles cannot hold reported.

use glam::Vec3;
use muscle::{ActivationStatus, PostureActivations};
use skeleton::{Data, Model};

/// The muscles of a body and their activations at the last posture.
#[derive(Debug, Clone)]
pub struct MuscleOverlay {
    problem: PostureActivations,
    /// Status of the last solve.
    pub status: ActivationStatus,
    /// Problem DOF whose torque the muscles cannot produce, with the shortfall (N m).
    pub over_capacity: Vec<(usize, f64)>,
}

impl MuscleOverlay {
    /// The shipped muscle sets on `model` (`None` for a model they do not fit).
    pub fn new(model: &Model) -> Option<MuscleOverlay> {
        let problem = PostureActivations::standard_body(model, |_| true).ok()?;
        (!problem.set.is_empty()).then_some(MuscleOverlay {
            problem,
            status: ActivationStatus::Solved,
            over_capacity: Vec::new(),
        })
    }

    /// Turns muscle physiology on or off: on, each muscle's force per unit activation is its
    /// Hill-type capacity (Millard 2012, [`PostureActivations::set_physiology`]) at its path
    /// length; off, its `F_max`. Call an update afterwards.
    pub fn set_physiology(&mut self, model: &Model, on: bool) -> Result<(), muscle::MuscleError> {
        self.problem.set_physiology(model, on)
    }

    /// Force per unit activation of muscle `i` at the last solve (N): `F_max`, or its
    /// capacity with physiology.
    pub fn capacity_n(&self, i: usize) -> f64 {
        self.problem.capacity_n().get(i).copied().unwrap_or(0.0)
    }

    /// Solves the activations for posture `q` and per-DOF joint torques `torques_nm`.
    pub fn update(&mut self, model: &Model, q: &[f64], torques_nm: &[f64]) {
        self.status = self
            .problem
            .solve(model, q, torques_nm)
            .unwrap_or(ActivationStatus::InvalidInput);
        self.collect_over_capacity();
    }

    /// [`MuscleOverlay::update`] for the posture whose forward kinematics `data` holds.
    pub fn update_posed(&mut self, model: &Model, data: &Data, torques_nm: &[f64]) {
        self.status = self
            .problem
            .solve_posed(model, data, torques_nm)
            .unwrap_or(ActivationStatus::InvalidInput);
        self.collect_over_capacity();
    }

    fn collect_over_capacity(&mut self) {
        self.over_capacity.clear();
        let r = &self.problem.solver.residuals_nm;
        for (k, &j) in self.problem.dofs().iter().enumerate() {
            if let Some(&v) = r.get(k)
                && v.abs() > 0.5
            {
                self.over_capacity.push((j, v));
            }
        }
    }

    /// Number of muscle lines.
    pub fn len(&self) -> usize {
        self.problem.set.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.problem.set.is_empty()
    }

    /// Activation of muscle `i` at the last solve, in [0, 1].
    pub fn activation(&self, i: usize) -> f64 {
        self.problem
            .solver
            .activations
            .get(i)
            .copied()
            .unwrap_or(0.0)
    }

    /// Index of the muscle line called `name` (`r_BIClong`).
    pub fn index(&self, name: &str) -> Option<usize> {
        self.problem.set.index(name)
    }

    /// The muscle line `i` of the set: its name, fibre and tendon lengths (scaled to the body).
    pub fn muscle(&self, i: usize) -> Option<&muscle::Muscle> {
        self.problem.set.muscles.get(i)
    }

    /// Path length of muscle `i` (m) at the posture of `data` (its forward kinematics
    /// done); 0 for an unknown muscle or a `data` of another model. Allocates nothing.
    pub fn path_length_m(&self, data: &Data, i: usize) -> f64 {
        let set = &self.problem.set;
        if i < set.len() && data.world_from_joint.len() == set.nv {
            set.path_length(data, i)
        } else {
            0.0
        }
    }

    /// Name of muscle `i`.
    pub fn name(&self, i: usize) -> &str {
        self.problem
            .set
            .muscles
            .get(i)
            .map(|m| m.name.as_str())
            .unwrap_or("")
    }

    /// The path of muscle `i` in the world for the frames of `data` (the posed body): its
    /// points where the posture puts them (moving points included) and the tangent points of
    /// the wrap surfaces that hold it (`muscle::MuscleSet::path_at`). Allocates nothing.
    pub fn path_in_world<'a>(
        &'a self,
        data: &'a Data,
        i: usize,
    ) -> impl Iterator<Item = Vec3> + 'a {
        let set = &self.problem.set;
        let path = if i < set.len() && data.world_from_joint.len() == set.nv {
            set.path_at(data, i)
        } else {
            muscle::MusclePath::default()
        };
        (0..path.anchors().len()).map(move |k| path.anchors()[k].p.as_vec3())
    }

    /// The most active muscles, largest first (index, activation), at most `n`.
    pub fn most_active(&self, n: usize) -> Vec<(usize, f64)> {
        let mut v: Vec<(usize, f64)> = (0..self.len()).map(|i| (i, self.activation(i))).collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v.truncate(n);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::MuscleOverlay;
    use crate::scene::Scene;
    use crate::session::Session;

    /// The largest activation of the elbow flexors (biceps, brachialis) of one side.
    fn group_of(m: &MuscleOverlay, side: &str) -> f64 {
        (0..m.len())
            .filter(|&i| {
                let n = m.name(i);
                n.starts_with(side) && (n.contains("BIC") || n.contains("BRA"))
            })
            .map(|i| m.activation(i))
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_load_in_the_hand_activates_the_elbow_flexors_of_that_arm() {
        let scene = Scene::from_json(
            r#"{"anthropometry": {"preset": "P50M"},
                "initial_posture": {"r_elbow_flexion": 1.57, "l_elbow_flexion": 1.57},
                "loads": [{"point": "r_palm", "mass_kg": 5.0}]}"#,
            None,
        )
        .expect("scene");
        let mut w = Session::from_scene(&scene).expect("world");
        w.set_muscles_shown(true);
        let m = w.analyses.muscles.as_ref().expect("muscles on the body");
        assert!(m.len() > 200, "{} muscle lines", m.len());
        let group = |side: &str| group_of(m, side);
        let (right, left) = (group("r_"), group("l_"));
        assert!(right > left + 0.05, "right flexors {right}, left {left}");
        let fmax: Vec<f64> = (0..m.len()).map(|i| m.capacity_n(i)).collect();
        // With physiology each muscle's capacity is its Hill-type force at its length: below
        // F_max for a muscle off its optimal length, never above F_max for an isometric one
        // (inextensible tendon: f_L <= 1, f_V = 1, cos of the pennation <= 1).
        w.set_muscle_physiology(true).expect("physiology");
        let m = w.analyses.muscles.as_ref().expect("muscles");
        let cap: Vec<f64> = (0..m.len()).map(|i| m.capacity_n(i)).collect();
        assert!(
            cap.iter()
                .zip(&fmax)
                .all(|(c, f)| *c <= f + 1e-9 && *c >= 0.0)
        );
        let lower = cap
            .iter()
            .zip(&fmax)
            .filter(|(c, f)| **c < 0.95 * **f)
            .count();
        assert!(lower > 20, "only {lower} muscles below 95 % of F_max");
        let right_phys = group_of(m, "r_");
        assert!(right_phys > 0.0, "{right_phys}");
        w.set_muscle_physiology(false).expect("off");
        let m = w.analyses.muscles.as_ref().expect("muscles");
        for (i, f) in fmax.iter().enumerate() {
            assert!((m.capacity_n(i) - f).abs() < 1e-9, "back to F_max");
        }
        // The paths run on the body: every point within 1.2 m of the pelvis.
        let pelvis = w.data.world_from_joint[w.model.floating_base_dofs - 1]
            .translation
            .as_vec3();
        for i in 0..m.len() {
            for p in m.path_in_world(&w.data, i) {
                assert!((p - pelvis).length() < 1.2, "{} at {p}", m.name(i));
            }
        }
    }
}
