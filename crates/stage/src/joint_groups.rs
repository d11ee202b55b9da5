//! The DOF of a model grouped by anatomical joint, and a joint's torque: the Euclidean norm of
//! the torques of its DOF (a shoulder's three, an elbow's one), the magnitude of the moment
//! the joint must hold.

use skeleton::{JointKind, Model};

/// The DOF of a model grouped by anatomical joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointGroups {
    /// Group of each DOF (`None` for the floating base).
    pub group_of_dof: Vec<Option<usize>>,
    /// Group names (`r_shoulder`, `l4l5`, `r_index_pip`, ...).
    pub names: Vec<String>,
    /// The DOF of each group, in model order.
    pub dofs: Vec<Vec<usize>>,
}

/// The joint a DOF belongs to, from its name: the name without its motion (`r_shoulder_flexion`
/// -> `r_shoulder`; `l4l5_lateral_bending` -> `l4l5`; `r_index_pip_flexion` -> `r_index_pip`).
/// Forearm pronation counts with the elbow (one joint complex, the same segment colours).
pub fn joint_of_dof(name: &str) -> String {
    let tokens: Vec<&str> = name.split('_').collect();
    let sided = matches!(tokens.first(), Some(&"l") | Some(&"r"));
    let keep = if sided {
        let finger_joint = tokens
            .get(2)
            .is_some_and(|t| matches!(*t, "cmc" | "mcp" | "pip" | "dip" | "ip"));
        if finger_joint { 3 } else { 2 }
    } else {
        1
    };
    let joint = tokens[..keep.min(tokens.len())].join("_");
    if sided && tokens.get(1) == Some(&"forearm") {
        format!("{}_elbow", tokens[0])
    } else {
        joint
    }
}

impl JointGroups {
    /// Groups the DOF of `model` (the floating base, its prismatic and first revolute DOF
    /// without a parent joint, is left out: it holds no torque).
    pub fn new(model: &Model) -> JointGroups {
        let base = model.floating_base_dofs;
        let mut names: Vec<String> = Vec::new();
        let mut dofs: Vec<Vec<usize>> = Vec::new();
        let mut group_of_dof = vec![None; model.nv()];
        for i in base..model.nv() {
            if model.kinds[i] == JointKind::Prismatic {
                continue;
            }
            let name = joint_of_dof(&model.dof_names[i]);
            let g = match names.iter().position(|n| *n == name) {
                Some(g) => g,
                None => {
                    names.push(name);
                    dofs.push(Vec::new());
                    names.len() - 1
                }
            };
            dofs[g].push(i);
            group_of_dof[i] = Some(g);
        }
        JointGroups {
            group_of_dof,
            names,
            dofs,
        }
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Per-joint torque magnitudes (N m) from per-DOF torques, into `out` (resized).
    pub fn magnitudes(&self, torques: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.dofs.iter().map(|d| {
            d.iter()
                .map(|&i| torques.get(i).copied().unwrap_or(0.0).powi(2))
                .sum::<f64>()
                .sqrt()
        }));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dof_names_map_to_joints() {
        assert_eq!(joint_of_dof("r_shoulder_flexion"), "r_shoulder");
        assert_eq!(joint_of_dof("r_shoulder_internal_rotation"), "r_shoulder");
        assert_eq!(joint_of_dof("l4l5_lateral_bending"), "l4l5");
        assert_eq!(joint_of_dof("r_index_pip_flexion"), "r_index_pip");
        assert_eq!(joint_of_dof("l_thumb_cmc_abduction"), "l_thumb_cmc");
        assert_eq!(joint_of_dof("l_forearm_pronation"), "l_elbow");
        assert_eq!(joint_of_dof("neck_axial_rotation"), "neck");
    }

    #[test]
    fn every_jointed_dof_has_one_group_and_magnitudes_are_norms() {
        let m = skeleton::sample_models::human_p50m();
        let g = JointGroups::new(&m);
        for i in 0..m.nv() {
            let expected = i >= m.floating_base_dofs && m.kinds[i] == JointKind::Revolute;
            assert_eq!(g.group_of_dof[i].is_some(), expected, "{}", m.dof_names[i]);
        }
        let shoulder = g
            .names
            .iter()
            .position(|n| n == "r_shoulder")
            .expect("shoulder");
        assert_eq!(g.dofs[shoulder].len(), 3);
        let mut tau = vec![0.0; m.nv()];
        for (k, &i) in g.dofs[shoulder].iter().enumerate() {
            tau[i] = [3.0, 4.0, 12.0][k];
        }
        let mut mags = Vec::new();
        g.magnitudes(&tau, &mut mags);
        assert!((mags[shoulder] - 13.0).abs() < 1e-12);
        assert_eq!(mags.iter().filter(|&&v| v > 0.0).count(), 1);
    }
}
