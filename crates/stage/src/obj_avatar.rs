//! OBJ human meshes bound to the skeleton automatically (`--avatar FILE.obj`, the panel's
//! "Load avatar" button).
//!
//! Binding, in order:
//! 1. **Skin only**: objects and groups named `helper*` or `joint*` (MakeHuman's helper
//!    geometry, which shares the body's vertex list) are left out, unless nothing else is left.
//! 2. **Axes**: the longest extent of the bounding box is up (positive: the head is at the
//!    top); of the other two the wider is the side-to-side axis and the narrower front-to-back.
//!    Front is where the feet stick out: in the lowest 4 % of the height the toes reach further
//!    from the shins than the heels do. The mesh is turned so that up is +Z and front is +X
//!    (a proper rotation, so the winding is kept; a mesh wound inside out is flipped).
//! 3. **Units and placement**: one uniform scale makes the mesh as tall as the model's stature
//!    (so decimetres, centimetres and metres all work), the soles go to the floor, the chest is
//!    centred between the model's `c7` and `sternum` points and on the sagittal plane.
//! 4. **Bind posture**: the skeleton is posed like the mesh, not the mesh like the skeleton:
//!    shoulder flexion and abduction are fitted so that the model's shoulder-to-fingertip
//!    direction points at the mesh's fingertips (the mesh vertex farthest from the shoulder,
//!    lateral of it and above 35 % of the height; an A or T pose gives a large abduction, arms
//!    at the sides none), and hip abduction so that the hip-to-sole direction points at the
//!    mesh's sole.
//! 5. **Weights**: bones are the segments from each segment's joint centre to its child
//!    segments' joint centres and to its body points (finger tips, head top, chin, heel, ...).
//!    Each vertex is first bound to its nearest bone, then the weights diffuse over the
//!    mesh's edges (a few Jacobi steps of `w <- (w + mean of neighbours) / 2`, enough to
//!    spread about 3 cm): the blend follows the surface, so touching thighs or fingers do not
//!    share weights. The 4 largest weights are kept and normalised.
//! 6. **Bake**: the mesh is skinned from the bind posture to the model's `q = 0` and stored
//!    as an [`AvatarMesh`] like the procedural one, with smooth normals.

use std::path::{Path, PathBuf};

use glam::{DAffine3, DVec3, Vec3};
use skeleton::kinematics::forward_kinematics;
use skeleton::model::NO_PARENT;
use skeleton::{Data, Model};

use crate::avatar::{
    AvatarMesh, MAX_INFLUENCES, MeshPart, SKIN_COLOR, SkinWeights, vertex_normals,
};
use crate::error::StageError;
use crate::obj::{ObjObject, load_obj_objects, merge_objects};
use crate::session::Session;

/// The fewest triangles an OBJ human mesh may have.
pub const MIN_HUMAN_TRIANGLES: usize = 100;

/// An OBJ human mesh as read: the skin objects merged and welded, in the file's units and axes.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjHuman {
    /// The file it came from.
    pub path: PathBuf,
    /// The skin surface.
    pub mesh: ObjObject,
    /// Names of the helper objects left out.
    pub skipped: Vec<String>,
}

/// What binding found and did.
#[derive(Debug, Clone, PartialEq)]
pub struct BindReport {
    /// Which file axis became up and front, e.g. `+Y` and `+Z`.
    pub up_axis: String,
    /// The file axis that became +X (front).
    pub front_axis: String,
    /// Height of the mesh in the file's units.
    pub height_in_file: f32,
    /// Metres per file unit.
    pub scale: f32,
    /// Fitted bind posture: shoulder (flexion, abduction) and hip abduction, left and right
    /// (rad).
    pub shoulders: [(f64, f64); 2],
    /// Hip abduction, left and right (rad).
    pub hips: [f64; 2],
    /// Weight-diffusion steps used.
    pub smoothing_steps: usize,
}

fn obj_error(path: &Path, reason: impl Into<String>) -> StageError {
    StageError::Obj {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// Reads an OBJ human mesh: every object except helpers (names starting with `helper` or
/// `joint`), merged and welded.
///
/// Errors: the file cannot be read, or has fewer than [`MIN_HUMAN_TRIANGLES`] triangles or
/// no height.
pub fn load_obj_human(path: &Path) -> Result<ObjHuman, StageError> {
    let objects = load_obj_objects(path)?;
    let helper = |o: &ObjObject| {
        let n = o.name.to_ascii_lowercase();
        n.starts_with("helper") || n.starts_with("joint")
    };
    let skin: Vec<&ObjObject> = objects.iter().filter(|o| !helper(o)).collect();
    let (mesh, skipped) = if skin.is_empty() {
        (merge_objects(&objects), Vec::new())
    } else {
        (
            merge_objects(skin),
            objects
                .iter()
                .filter(|o| helper(o))
                .map(|o| o.name.clone())
                .collect(),
        )
    };
    if mesh.triangles.len() < MIN_HUMAN_TRIANGLES {
        return Err(obj_error(
            path,
            format!(
                "{} triangles: too few for a human mesh (at least {MIN_HUMAN_TRIANGLES})",
                mesh.triangles.len()
            ),
        ));
    }
    Ok(ObjHuman {
        path: path.to_path_buf(),
        mesh,
        skipped,
    })
}

const AXIS: [&str; 3] = ["X", "Y", "Z"];

fn axis_name(axis: usize, sign: f32) -> String {
    format!("{}{}", if sign < 0.0 { "-" } else { "+" }, AXIS[axis])
}

/// Bone pieces: (joint frame, start, end) in the world at the posture in `data`.
fn bones(model: &Model, data: &Data) -> Vec<(u16, DVec3, DVec3)> {
    let seg_of_frame = |j: usize| model.segments.iter().position(|s| s.joint == j);
    let origin = |j: usize| data.world_from_joint[j].translation;
    let mut out = Vec::new();
    for (si, s) in model.segments.iter().enumerate() {
        let a = origin(s.joint);
        let mut ends = Vec::new();
        for (ci, c) in model.segments.iter().enumerate() {
            if ci == si {
                continue;
            }
            let mut j = model.parents[c.joint];
            while j != NO_PARENT {
                if let Some(p) = seg_of_frame(j) {
                    if p == si {
                        ends.push(origin(c.joint));
                    }
                    break;
                }
                j = model.parents[j];
            }
        }
        for p in &model.points {
            if model.segment_of_joint.get(p.joint) == Some(&si) {
                ends.push(data.world_from_joint[p.joint].transform_point3(p.point_in_joint));
            }
        }
        if ends.is_empty() {
            ends.push(a);
        }
        for b in ends {
            out.push((s.joint as u16, a, b));
        }
    }
    out
}

fn segment_distance(a: DVec3, b: DVec3, p: DVec3) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).length()
}

/// World position of a named body point in `data`'s posture.
fn point(model: &Model, data: &Data, name: &str) -> Result<DVec3, StageError> {
    let i = model
        .point_index(name)
        .map_err(|_| StageError::MissingPart {
            kind: "point",
            name: name.to_owned(),
        })?;
    let p = &model.points[i];
    Ok(data.world_from_joint[p.joint].transform_point3(p.point_in_joint))
}

fn dof(model: &Model, name: &str) -> Result<usize, StageError> {
    model.dof_index(name).map_err(|_| StageError::MissingPart {
        kind: "DOF",
        name: name.to_owned(),
    })
}

/// Binds an OBJ human mesh to a model of the 105-DOF body (see the module docs).
///
/// Errors: [`StageError::MissingPart`] for a model without the body's points and DOF, or
/// [`StageError::Obj`] for a mesh without height.
pub fn bind_obj_human(
    model: &Model,
    human: &ObjHuman,
) -> Result<(AvatarMesh, BindReport), StageError> {
    let src = &human.mesh;
    let (lo, hi) = src.positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let ext = hi - lo;
    let e = ext.to_array();
    let up = (0..3).max_by(|&a, &b| e[a].total_cmp(&e[b])).unwrap_or(1);
    let others: Vec<usize> = (0..3).filter(|&a| a != up).collect();
    // The wider of the other two is side to side, the narrower front to back.
    let depth = if e[others[0]] >= e[others[1]] {
        others[1]
    } else {
        others[0]
    };
    let height = e[up];
    if !(height.is_finite() && height > 0.0) {
        return Err(obj_error(&human.path, "the mesh has no height"));
    }
    // Front: the toes reach further from the shins than the heels.
    let rel = |p: &Vec3| (p[up] - lo[up]) / height;
    let (mut foot_min, mut foot_max) = (f32::INFINITY, f32::NEG_INFINITY);
    let (mut shank_sum, mut shank_n) = (0.0f64, 0usize);
    for p in &src.positions {
        let h = rel(p);
        if h < 0.04 {
            foot_min = foot_min.min(p[depth]);
            foot_max = foot_max.max(p[depth]);
        } else if (0.12..0.25).contains(&h) {
            shank_sum += p[depth] as f64;
            shank_n += 1;
        }
    }
    let shank = if shank_n > 0 {
        (shank_sum / shank_n as f64) as f32
    } else {
        0.5 * (lo[depth] + hi[depth])
    };
    let front_sign = if foot_max - shank >= shank - foot_min || !foot_min.is_finite() {
        1.0
    } else {
        -1.0
    };
    let mut up_v = Vec3::ZERO;
    up_v[up] = 1.0;
    let mut front_v = Vec3::ZERO;
    front_v[depth] = front_sign;
    let left_v = up_v.cross(front_v);
    let stature = model.stature_m as f32;
    let scale = stature / height;
    let mut pos: Vec<Vec3> = src
        .positions
        .iter()
        .map(|p| Vec3::new(front_v.dot(*p), left_v.dot(*p), up_v.dot(*p)) * scale)
        .collect();
    let z0 = pos.iter().map(|p| p.z).fold(f32::INFINITY, f32::min);

    let mut data = Data::new(model);
    let q0 = model.zero_posture();
    forward_kinematics(model, &mut data, &q0)?;
    let c7 = point(model, &data, "c7")?;
    let sternum = point(model, &data, "sternum")?;
    let chest_x = 0.5 * (c7.x + sternum.x) as f32;
    let chest_z = 0.5 * (c7.z + sternum.z) as f32;
    let band: Vec<&Vec3> = pos
        .iter()
        .filter(|p| (p.z - z0 - chest_z).abs() < 0.02 * stature && p.y.abs() < 0.3 * stature)
        .collect();
    let mean_y = band.iter().map(|p| p.y).sum::<f32>() / band.len().max(1) as f32;
    let central: Vec<&&Vec3> = band
        .iter()
        .filter(|p| (p.y - mean_y).abs() < 0.08 * stature)
        .collect();
    let (bx0, bx1) = central
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |a, p| {
            (a.0.min(p.x), a.1.max(p.x))
        });
    let shift_x = if bx0.is_finite() {
        chest_x - 0.5 * (bx0 + bx1)
    } else {
        0.0
    };
    for p in &mut pos {
        *p += Vec3::new(shift_x, -mean_y, -z0);
    }
    let mut tris = src.triangles.clone();
    // Outward winding: a positive enclosed volume.
    let volume: f64 = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| pos[i as usize].as_dvec3());
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    if volume < 0.0 {
        for t in &mut tris {
            t.swap(1, 2);
        }
    }

    // Bind posture fitted to the mesh.
    let mut q = q0.clone();
    let mut shoulders = [(0.0, 0.0); 2];
    let mut hips = [0.0; 2];
    for (k, (side, sy)) in [("l", 1.0f32), ("r", -1.0f32)].into_iter().enumerate() {
        let shoulder = point(model, &data, &format!("{side}_shoulder"))?.as_vec3();
        let tip_name = format!("{side}_middle_tip");
        let target = pos
            .iter()
            .filter(|p| p.y * sy > shoulder.y * sy && p.z > 0.35 * stature)
            .max_by(|a, b| {
                a.distance_squared(shoulder)
                    .total_cmp(&b.distance_squared(shoulder))
            })
            .copied();
        if let Some(t) = target {
            let want = (t - shoulder).normalize_or_zero().as_dvec3();
            let flex = dof(model, &format!("{side}_shoulder_flexion"))?;
            let abd = dof(model, &format!("{side}_shoulder_abduction"))?;
            let mut cost = |f: f64, a: f64, q: &mut Vec<f64>| -> Result<f64, StageError> {
                q[flex] = f;
                q[abd] = a;
                forward_kinematics(model, &mut data, q)?;
                let s = point(model, &data, &format!("{side}_shoulder"))?;
                let tip = point(model, &data, &tip_name)?;
                Ok(-(tip - s).normalize_or_zero().dot(want))
            };
            let mut best = (f64::INFINITY, 0.0, 0.0);
            for i in 0..=20 {
                for j in 0..=68 {
                    let (f, a) = (-0.4 + 0.05 * i as f64, -1.7 + 0.05 * j as f64);
                    let c = cost(f, a, &mut q)?;
                    if c < best.0 {
                        best = (c, f, a);
                    }
                }
            }
            let (_, f0, a0) = best;
            for i in -5..=5 {
                for j in -5..=5 {
                    let (f, a) = (f0 + 0.01 * i as f64, a0 + 0.01 * j as f64);
                    let c = cost(f, a, &mut q)?;
                    if c < best.0 {
                        best = (c, f, a);
                    }
                }
            }
            q[flex] = best.1;
            q[abd] = best.2;
            shoulders[k] = (best.1, best.2);
        }
        // Hips: the hip-to-sole direction at the mesh's sole on this side.
        forward_kinematics(model, &mut data, &q)?;
        let hip = point(model, &data, &format!("{side}_hip"))?;
        let sole: Vec<&Vec3> = pos
            .iter()
            .filter(|p| p.z < 0.04 * stature && p.y * sy > 0.0)
            .collect();
        if !sole.is_empty() {
            let c = sole.iter().copied().sum::<Vec3>() / sole.len() as f32;
            let want = (c.as_dvec3() - hip).with_x(0.0).normalize_or_zero();
            let abd = dof(model, &format!("{side}_hip_abduction"))?;
            let mut best = (f64::INFINITY, 0.0);
            for j in 0..=120 {
                let a = -0.6 + 0.01 * j as f64;
                q[abd] = a;
                forward_kinematics(model, &mut data, &q)?;
                let heel = point(model, &data, &format!("{side}_heel"))?;
                let ball = point(model, &data, &format!("{side}_ball"))?;
                let d = (0.5 * (heel + ball) - hip).with_x(0.0).normalize_or_zero();
                let cst = -d.dot(want);
                if cst < best.0 {
                    best = (cst, a);
                }
            }
            q[abd] = best.1;
            hips[k] = best.1;
        }
    }
    forward_kinematics(model, &mut data, &q)?;
    let bind: Vec<DAffine3> = data.world_from_joint.clone();
    let bone_list = bones(model, &data);

    // Nearest bone, then diffusion over the edges.
    let n = pos.len();
    let mut w: Vec<Vec<(u16, f32)>> = pos
        .iter()
        .map(|p| {
            let p = p.as_dvec3();
            let best = bone_list
                .iter()
                .map(|(j, a, b)| (*j, segment_distance(*a, *b, p)))
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .map(|(j, _)| j)
                .unwrap_or(0);
            vec![(best, 1.0)]
        })
        .collect();
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut edge_sum = 0.0f64;
    let mut edges = 0usize;
    for t in &tris {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            if !neighbours[a as usize].contains(&b) {
                neighbours[a as usize].push(b);
                neighbours[b as usize].push(a);
                edge_sum += pos[a as usize].distance(pos[b as usize]) as f64;
                edges += 1;
            }
        }
    }
    let mean_edge = if edges > 0 {
        edge_sum / edges as f64
    } else {
        0.01
    };
    // A random walk of s steps spreads about mean_edge * sqrt(s / 2) (half the weight stays).
    const BLEND_M: f64 = 0.03;
    let steps = ((2.0 * (BLEND_M / mean_edge.max(1e-4)).powi(2)).round() as usize).clamp(2, 40);
    for _ in 0..steps {
        let next: Vec<Vec<(u16, f32)>> = (0..n)
            .map(|v| {
                let nb = &neighbours[v];
                let mut acc: Vec<(u16, f32)> = w[v].iter().map(|&(j, x)| (j, 0.5 * x)).collect();
                if nb.is_empty() {
                    return w[v].clone();
                }
                let f = 0.5 / nb.len() as f32;
                for &u in nb {
                    for &(j, x) in &w[u as usize] {
                        match acc.iter_mut().find(|e| e.0 == j) {
                            Some(e) => e.1 += f * x,
                            None => acc.push((j, f * x)),
                        }
                    }
                }
                acc.sort_by(|a, b| b.1.total_cmp(&a.1));
                acc.truncate(2 * MAX_INFLUENCES);
                acc
            })
            .collect();
        w = next;
    }
    let skin: Vec<SkinWeights> = w
        .iter()
        .map(|ws| {
            let mut ws = ws.clone();
            ws.sort_by(|a, b| b.1.total_cmp(&a.1));
            ws.truncate(MAX_INFLUENCES);
            let total: f32 = ws.iter().map(|e| e.1).sum();
            let mut s = SkinWeights {
                joints: [0; MAX_INFLUENCES],
                weights: [0.0; MAX_INFLUENCES],
            };
            for (k, (j, x)) in ws.into_iter().enumerate() {
                s.joints[k] = j;
                s.weights[k] = if total > 0.0 { x / total } else { 0.0 };
            }
            if total <= 0.0 {
                s.weights[0] = 1.0;
            }
            s
        })
        .collect();

    // Bake from the bind posture to q = 0.
    let to_zero: Vec<DAffine3> = (0..model.nv())
        .map(|j| model.world_from_joint_zero[j] * bind[j].inverse())
        .collect();
    let baked: Vec<Vec3> = pos
        .iter()
        .zip(&skin)
        .map(|(p, s)| {
            let p = p.as_dvec3();
            let mut out = DVec3::ZERO;
            for k in 0..MAX_INFLUENCES {
                if s.weights[k] > 0.0 {
                    out += to_zero[s.joints[k] as usize].transform_point3(p) * s.weights[k] as f64;
                }
            }
            out.as_vec3()
        })
        .collect();
    let indices: Vec<u32> = tris.iter().flatten().copied().collect();
    let normals = vertex_normals(&baked, &indices);
    let mesh = AvatarMesh {
        colors: vec![SKIN_COLOR; n],
        parts: vec![MeshPart {
            name: format!("obj:{}", human.path.display()),
            vertices: 0..n as u32,
            indices: 0..indices.len() as u32,
        }],
        positions: baked,
        normals,
        skin,
        indices,
        joint_from_world_zero: model
            .world_from_joint_zero
            .iter()
            .map(|w| w.inverse())
            .collect(),
    };
    let report = BindReport {
        up_axis: axis_name(up, 1.0),
        front_axis: axis_name(depth, front_sign),
        height_in_file: height,
        scale,
        shoulders,
        hips,
        smoothing_steps: steps,
    };
    Ok((mesh, report))
}

/// Whether a mesh was bound from an OBJ file (by [`bind_obj_human`]).
pub fn is_obj_avatar(mesh: &AvatarMesh) -> bool {
    mesh.parts
        .first()
        .is_some_and(|p| p.name.starts_with("obj:"))
}

impl Session {
    /// Replaces the avatar surface with an OBJ human mesh bound to this world's model, and
    /// re-skins it. On error the current avatar stays.
    pub fn set_obj_avatar(&mut self, human: &ObjHuman) -> Result<BindReport, StageError> {
        let (mesh, report) = bind_obj_human(&self.model, human)?;
        self.avatar = mesh;
        self.update_kinematics()?;
        Ok(report)
    }
}
