//! BVH (Biovision Hierarchy) export of a posture or a motion, the motion-capture format that
//! animation tools (Blender, MotionBuilder, Maya) load.
//!
//! # Hierarchy
//! - `ROOT`: the floating base, the frame of the model's last root DOF (`pelvis_rx`, named
//!   after the segment attached to it, `pelvis`), with six channels `Xposition Yposition
//!   Zposition Zrotation Yrotation Xrotation` giving that frame's world transform. A model
//!   without a floating base gets a fixed `ROOT world` at the origin instead.
//! - One `JOINT` per remaining DOF of the model, named by the DOF (`l4l5_flexion`,
//!   `r_shoulder_flexion`, ...), in the model's tree order: each is the joint frame that DOF
//!   moves (a segment is rigidly attached to the frame of its last DOF). `OFFSET` is the
//!   frame's origin in its parent's frame (`parent_from_joint_zero`'s translation; several DOF
//!   of one anatomical joint share an origin, so their offsets are zero).
//! - Each `JOINT` has three channels `Zrotation Yrotation Xrotation`: the frame's whole
//!   rotation relative to its parent, `parent_from_joint_zero.rotation * Rz(q_i)`, as Euler
//!   angles in degrees (the DH frames are not aligned with their parents, so the rest
//!   rotation is part of the channels and the BVH rest pose with all channels zero is not the
//!   model's zero posture). A prismatic DOF below the root would add `Xposition Yposition
//!   Zposition` (its displacement; the body has none).
//! - A joint without children ends in an `End Site` at the farthest body point attached to
//!   its frame (fingertips, toe tips, the top of the head), else at its origin.
//!
//! # Channel order
//! The channels `Zrotation Yrotation Xrotation` with values `(z, y, x)` mean the local
//! rotation `Rz(z) * Ry(y) * Rx(x)` (rotations about the joint's own axes, applied in the
//! listed order, as BVH readers compose them), and a joint's transform is
//! `parent * Translate(OFFSET + position channels) * Rz(z) * Ry(y) * Rx(x)`.
//!
//! # Axes and units
//! Metres (scale by 100 in tools that assume centimetres) and degrees. The file is +Y up,
//! with the avatar facing +Z (the glTF convention, [`super::yup_from_zup`]): the axis change
//! is folded into the root's channels, so offsets below the root are in the model's own
//! joint frames.
//!
//! # Frames
//! `Frames` is the motion's sample count (1 for a posture) and `Frame Time` its time step in
//! seconds (1/30 s for a posture).

use std::fmt::Write as _;
use std::path::Path;

use glam::{DAffine3, DMat3, DVec3};
use skeleton::kinematics::{forward_kinematics, parent_from_joint};
use skeleton::model::NO_PARENT;
use skeleton::{Data, JointKind, Model};

use super::{ExportError, ExportInput, check_posture, yup_from_zup};
use crate::io::write_atomic;

/// Euler angles `(z, y, x)` in radians with `r = Rz(z) * Ry(y) * Rx(x)`.
pub fn euler_zyx(r: &DMat3) -> (f64, f64, f64) {
    let r20 = r.x_axis.z;
    if r20.abs() < 1.0 - 1e-12 {
        let y = (-r20).asin();
        let z = r.x_axis.y.atan2(r.x_axis.x);
        let x = r.y_axis.z.atan2(r.z_axis.z);
        (z, y, x)
    } else {
        // Gimbal lock (y = -+90 degrees): only z -+ x is defined; put it all in x.
        let y = if r20 < 0.0 {
            std::f64::consts::FRAC_PI_2
        } else {
            -std::f64::consts::FRAC_PI_2
        };
        let x = (-r.z_axis.y).atan2(r.y_axis.y);
        (0.0, y, x)
    }
}

/// Number of root DOF merged into the BVH root: the floating base when it is a serial chain
/// from joint 0, else none.
fn root_chain(model: &Model) -> usize {
    let fb = model.floating_base_dofs.min(model.nv());
    let chain = (0..fb).all(|i| {
        if i == 0 {
            model.parents[0] == NO_PARENT
        } else {
            model.parents[i] == i - 1
        }
    });
    if fb > 0 && chain { fb } else { 0 }
}

/// The BVH text of `frames` (postures of `model`) sampled every `frame_time_s` seconds.
pub fn to_bvh(model: &Model, frames: &[&[f64]], frame_time_s: f64) -> Result<String, ExportError> {
    if frames.is_empty() {
        return Err(ExportError::Invalid(
            "a BVH needs at least one frame".into(),
        ));
    }
    if !(frame_time_s > 0.0 && frame_time_s.is_finite()) {
        return Err(ExportError::Invalid(format!(
            "frame time {frame_time_s} s is not positive"
        )));
    }
    for q in frames {
        check_posture(model, q)?;
    }
    let nv = model.nv();
    let root_n = root_chain(model);
    let mut s = String::from("HIERARCHY\n");
    // Joints written (the channel order of the motion lines), depth first.
    let mut order: Vec<usize> = Vec::new();
    let root_name = if root_n > 0 {
        let last = root_n - 1;
        model
            .segments
            .iter()
            .find(|sg| sg.joint == last)
            .map(|sg| sg.name.clone())
            .unwrap_or_else(|| model.dof_names[last].clone())
    } else {
        "world".to_owned()
    };
    let _ = writeln!(s, "ROOT {root_name}\n{{");
    let _ = writeln!(s, "  OFFSET 0.000000 0.000000 0.000000");
    let _ = writeln!(
        s,
        "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation"
    );
    let top: Vec<usize> = if root_n > 0 {
        model.children[root_n - 1].clone()
    } else {
        (0..nv).filter(|&i| model.parents[i] == NO_PARENT).collect()
    };
    for &c in &top {
        write_joint(model, c, 1, &mut s, &mut order);
    }
    if top.is_empty() {
        let _ = writeln!(
            s,
            "  End Site\n  {{\n    OFFSET 0.000000 0.000000 0.000000\n  }}"
        );
    }
    s.push_str("}\n");
    let _ = writeln!(
        s,
        "MOTION\nFrames: {}\nFrame Time: {frame_time_s:.6}",
        frames.len()
    );
    let mut data = Data::new(model);
    let c = DAffine3::from_mat3(yup_from_zup());
    for q in frames {
        forward_kinematics(model, &mut data, q)?;
        let root = if root_n > 0 {
            c * data.world_from_joint[root_n - 1]
        } else {
            c
        };
        let (z, y, x) = euler_zyx(&root.matrix3);
        let p = root.translation;
        let mut line = format!(
            "{:.6} {:.6} {:.6} {:.6} {:.6} {:.6}",
            p.x,
            p.y,
            p.z,
            z.to_degrees(),
            y.to_degrees(),
            x.to_degrees()
        );
        for &i in &order {
            let local = parent_from_joint(model, i, q[i]);
            if model.kinds[i] == JointKind::Prismatic {
                let d = local.translation - model.parent_from_joint_zero[i].translation;
                let _ = write!(line, " {:.6} {:.6} {:.6}", d.x, d.y, d.z);
            }
            let (z, y, x) = euler_zyx(&local.matrix3);
            let _ = write!(
                line,
                " {:.6} {:.6} {:.6}",
                z.to_degrees(),
                y.to_degrees(),
                x.to_degrees()
            );
        }
        s.push_str(&line);
        s.push('\n');
    }
    Ok(s)
}

fn write_joint(model: &Model, i: usize, depth: usize, s: &mut String, order: &mut Vec<usize>) {
    let pad = "  ".repeat(depth);
    order.push(i);
    let o = model.parent_from_joint_zero[i].translation;
    let _ = writeln!(s, "{pad}JOINT {}\n{pad}{{", model.dof_names[i]);
    let _ = writeln!(s, "{pad}  OFFSET {:.6} {:.6} {:.6}", o.x, o.y, o.z);
    if model.kinds[i] == JointKind::Prismatic {
        let _ = writeln!(
            s,
            "{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation"
        );
    } else {
        let _ = writeln!(s, "{pad}  CHANNELS 3 Zrotation Yrotation Xrotation");
    }
    if model.children[i].is_empty() {
        let tip = model
            .points
            .iter()
            .filter(|p| p.joint == i)
            .map(|p| p.point_in_joint)
            .max_by(|a, b| a.length().total_cmp(&b.length()))
            .unwrap_or(DVec3::ZERO);
        let _ = writeln!(
            s,
            "{pad}  End Site\n{pad}  {{\n{pad}    OFFSET {:.6} {:.6} {:.6}\n{pad}  }}",
            tip.x, tip.y, tip.z
        );
    }
    for &c in &model.children[i] {
        write_joint(model, c, depth + 1, s, order);
    }
    let _ = writeln!(s, "{pad}}}");
}

/// Writes the BVH of `input` (its motion, else its posture) to `path` (atomic write).
pub fn write_bvh(input: &ExportInput<'_>, path: &Path) -> Result<(), ExportError> {
    let text = match input.motion {
        Some(clip) => {
            clip.check(input.model)?;
            let frames: Vec<&[f64]> = clip.frames.iter().map(Vec::as_slice).collect();
            to_bvh(input.model, &frames, clip.frame_time_s())?
        }
        None => to_bvh(input.model, &[input.q], 1.0 / 30.0)?,
    };
    write_atomic(path, text.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rz(a: f64) -> DMat3 {
        DMat3::from_rotation_z(a)
    }
    fn ry(a: f64) -> DMat3 {
        DMat3::from_rotation_y(a)
    }
    fn rx(a: f64) -> DMat3 {
        DMat3::from_rotation_x(a)
    }

    #[test]
    fn euler_angles_rebuild_the_rotation() {
        let cases = [
            (0.3, -0.4, 1.2),
            (-2.9, 1.1, -0.2),
            (0.0, 0.0, 0.0),
            (1.0, std::f64::consts::FRAC_PI_2, 0.5),
            (1.0, -std::f64::consts::FRAC_PI_2, -0.7),
        ];
        for (z, y, x) in cases {
            let r = rz(z) * ry(y) * rx(x);
            let (a, b, c) = euler_zyx(&r);
            let back = rz(a) * ry(b) * rx(c);
            assert!(
                (back - r).to_cols_array().iter().all(|e| e.abs() < 1e-9),
                "{z} {y} {x}: {back:?} vs {r:?}"
            );
        }
    }
}
