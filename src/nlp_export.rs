//! `mannequin bench export-nlp`: the posture NLP a solve sees, written as JSON for the peer
//! comparison in `bench/compare_nlp.py` (schema in `bench/README.md`), with our cold solution.
//!
//! Three sources: the synthetic cold benchmark ([`optim::benchmarks::cold_problem`]), a scene
//! file (compiled by [`stage::Session::build_problem`] and solved from the session's posture,
//! as [`stage::Session::solve_cold`] does), and random scenes of the shipped kinds, generated
//! as scene JSON and read back through the same reader and compiler.

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use glam::DVec3;
use optim::geometry::Obstacle;
use optim::ik::{ReducedPosture, solve_posture};
use optim::posture::{PlaneSide, PointRef, PostureConstraint, PostureProblem, Priority, RowOwner};
use optim::sqp::SqpOptions;
use serde_json::{Value, json};
use skeleton::kinematics::forward_kinematics;
use skeleton::sample_models::human_p50m;
use skeleton::{Data, JointKind, Model};
use stage::{Scene, Session};

use crate::io::write_atomic;

fn v3(v: DVec3) -> [f64; 3] {
    v.to_array()
}

fn point_json(p: &PointRef) -> Value {
    json!({"joint": p.joint, "point_in_joint": v3(p.point_in_joint)})
}

/// The kinematic tree, ranges and masses of `m` in the export schema.
fn model_json(m: &Model) -> Value {
    let parents: Vec<i64> = m
        .parents
        .iter()
        .map(|&p| {
            if p == skeleton::model::NO_PARENT {
                -1
            } else {
                p as i64
            }
        })
        .collect();
    let kinds: Vec<&str> = m
        .kinds
        .iter()
        .map(|k| match k {
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
        })
        .collect();
    let t0: Vec<[f64; 16]> = m
        .parent_from_joint_zero
        .iter()
        .map(|t| {
            let r = t.matrix3;
            let tr = t.translation;
            [
                r.x_axis.x, r.y_axis.x, r.z_axis.x, tr.x, r.x_axis.y, r.y_axis.y, r.z_axis.y, tr.y,
                r.x_axis.z, r.y_axis.z, r.z_axis.z, tr.z, 0.0, 0.0, 0.0, 1.0,
            ]
        })
        .collect();
    let com: Vec<[f64; 3]> = m.com_in_joint.iter().map(|c| v3(*c)).collect();
    let spheres: Vec<Value> = m
        .spheres
        .iter()
        .map(|s| json!({"joint": s.joint, "center_in_joint": v3(s.center_in_joint), "radius": s.radius_m}))
        .collect();
    json!({
        "n": m.nv(),
        "dof_names": m.dof_names,
        "parents": parents,
        "kinds": kinds,
        "parent_from_joint_zero": t0,
        "lower": m.lower,
        "upper": m.upper,
        "neutral": m.neutral,
        "mass_kg": m.mass_kg,
        "com_in_joint": com,
        "stature_m": m.stature_m,
        "gravity_mps2": skeleton::GRAVITY_MPS2,
        "spheres": spheres,
    })
}

/// The constraint `c` in the export schema; an axis carries the two perpendicular directions
/// its equalities use, as the problem forms them.
fn constraint_json(c: &PostureConstraint) -> Value {
    match c {
        PostureConstraint::Target {
            point,
            target,
            priority,
        } => json!({
            "kind": "target", "joint": point.joint, "point_in_joint": v3(point.point_in_joint),
            "target": v3(*target),
            "priority": if *priority == Priority::Hard { "hard" } else { "soft" },
        }),
        PostureConstraint::Plane {
            point,
            normal,
            offset,
            side,
        } => json!({
            "kind": "plane", "joint": point.joint, "point_in_joint": v3(point.point_in_joint),
            "normal": v3(*normal), "offset": offset,
            "side": if *side == PlaneSide::On { "on" } else { "above" },
        }),
        PostureConstraint::Axis {
            joint,
            axis_in_joint,
            direction,
        } => {
            let u1 = direction.any_orthonormal_vector();
            let u2 = direction.cross(u1);
            json!({
                "kind": "axis", "joint": joint, "axis_in_joint": v3(*axis_in_joint),
                "direction": v3(*direction), "perpendicular": [v3(u1), v3(u2)],
            })
        }
    }
}

fn row_owner_json(o: &RowOwner) -> Value {
    match o {
        RowOwner::Constraint(k) => json!({"owner": "constraint", "index": k}),
        RowOwner::SelfCollision(a, b) => json!({"owner": "self_collision", "spheres": [a, b]}),
        RowOwner::Obstacle(s, o) => json!({"owner": "obstacle", "sphere": s, "obstacle": o}),
        RowOwner::Balance(k) => json!({"owner": "balance", "edge": k}),
        RowOwner::Unused => json!({"owner": "unused"}),
    }
}

/// Objective, constraint values and the problem's own measure values at `q`.
fn evaluate_at(p: &mut PostureProblem, q: &[f64]) -> Result<Value> {
    let (n, me, mi) = (p.n(), p.m_eq(), p.m_ineq());
    let mut f = 0.0;
    let (mut g, mut ce, mut ci) = (vec![0.0; n], vec![0.0; me], vec![0.0; mi]);
    p.evaluate(q, false, &mut f, &mut g, &mut ce, &mut [], &mut ci, &mut [])
        .context("evaluating the problem at our solution")?;
    let mv = p.measures;
    Ok(json!({
        "objective": f, "c_eq": ce, "c_ineq": ci,
        "measures": {
            "joint_displacement": mv.joint_displacement, "discomfort": mv.discomfort,
            "delta_potential_energy_j": mv.delta_potential_energy_j,
            "visual_acuity": mv.visual_acuity, "head_tilt": mv.head_tilt,
        },
    }))
}

/// Fails, naming the place, if `v` holds a null (serde_json writes a non-finite number so).
fn check_finite(v: &Value, at: &str) -> Result<()> {
    match v {
        Value::Null => bail!("{at} is not a finite number"),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(i, x)| check_finite(x, &format!("{at}[{i}]"))),
        Value::Object(o) => o
            .iter()
            .try_for_each(|(k, x)| check_finite(x, &format!("{at}.{k}"))),
        _ => Ok(()),
    }
}

/// Our cold solve of `problem` from `q_start` (the solve every face runs, with the default
/// options), repeated `runs` times, and the problem in the export schema.
///
/// The exported problem is the one the SQP sees: `variable` marks the DOF the reduced
/// problem solves for ([`ReducedPosture`]); every other DOF is held at its value in `q0`
/// (frozen DOF at their frozen value, the rest at their separable optimum), and `q0` is the
/// start of the solve with those values in place. The constraints, self-collision pairs and
/// row layout are those of the last solve round of [`solve_posture`]. Sphere and box
/// obstacles are written out; a problem with another obstacle shape names it in
/// `unsupported`.
pub fn export_problem(problem: PostureProblem, q_start: &[f64], runs: usize) -> Result<Value> {
    let reduced = ReducedPosture::new(problem.clone(), q_start);
    let q0 = reduced.posture().to_vec();
    let n = problem.n();
    let mut variable = vec![false; n];
    for &i in reduced.active() {
        variable[i] = true;
    }
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..runs.max(1) {
        let (sol, p) = solve_posture(problem.clone(), q_start, SqpOptions::default());
        times.push(sol.report.secs);
        last = Some((sol, p));
    }
    let (sol, mut solved) = last.context("no solve ran")?;
    times.sort_by(f64::total_cmp);
    let (mut lb, mut ub) = (vec![0.0; n], vec![0.0; n]);
    solved.bounds(&mut lb, &mut ub);
    let evaluated = evaluate_at(&mut solved, &sol.q)?;
    let m = &*solved.model;
    let (eq_owners, ineq_owners) = solved.row_owners();
    let mut unsupported = Vec::new();
    let obstacles: Vec<Value> = solved
        .obstacles
        .iter()
        .map(|o| match o {
            Obstacle::Sphere { center, radius } => {
                json!({"shape": "sphere", "center": v3(*center), "radius": radius})
            }
            Obstacle::Box {
                center,
                half_extents,
                rotation,
            } => {
                let r = rotation.transpose().to_cols_array_2d();
                json!({"shape": "box", "center": v3(*center),
                       "half_extents": v3(*half_extents), "rotation": r})
            }
            _ => {
                unsupported.push("obstacle shapes other than sphere and box");
                json!({"shape": "other"})
            }
        })
        .collect();
    unsupported.dedup();
    let w = &solved.weights;
    let (v_neutral_j, pe_scale) = solved.potential_energy_reference();
    let gaze = solved.gaze().map(|g| {
        json!({
            "head_joint": g.head_joint, "eye_in_head": v3(g.eye_in_head),
            "sight_in_head": v3(g.sight_in_head), "lateral_in_head": v3(g.lateral_in_head),
            "eye_yaw_rad": g.eyes.yaw_rad, "eye_down_rad": g.eyes.down_rad,
            "eye_up_rad": g.eyes.up_rad,
            "fixation_weight": optim::measures::EYE_FIXATION_WEIGHT,
            "ease_rad": 3.0f64.to_radians(),
        })
    });
    let balance = solved.balance.as_ref().map(|b| {
        json!({
            "hull": b.hull.iter().map(point_json).collect::<Vec<_>>(),
            "margin_m": b.margin_m, "floor_z": b.floor_z,
            "loads": b.loads.iter().map(|(p, f)| json!({
                "joint": p.joint, "point_in_joint": v3(p.point_in_joint), "force": v3(*f),
            })).collect::<Vec<_>>(),
        })
    });
    let mut out = model_json(m);
    let o = out.as_object_mut().context("model block")?;
    let extra = json!({
        "bound_lower": lb, "bound_upper": ub,
        "variable": variable,
        "frozen": solved.frozen,
        "dof_weights": solved.dof_weights,
        "weights": {
            "joint_displacement": w.joint_displacement, "discomfort": w.discomfort,
            "potential_energy": w.potential_energy, "vision": w.vision, "head_tilt": w.head_tilt,
        },
        "discomfort_g": optim::measures::DISCOMFORT_G,
        "potential_energy": {"v_neutral_j": v_neutral_j, "scale": pe_scale},
        "look_at": solved.look_at.map(v3),
        "gaze": gaze,
        "constraints": solved.constraints.iter().map(constraint_json).collect::<Vec<_>>(),
        "eq_rows": eq_owners.iter().map(row_owner_json).collect::<Vec<_>>(),
        "ineq_rows": ineq_owners.iter().map(row_owner_json).collect::<Vec<_>>(),
        "balance": balance,
        "obstacles": obstacles,
        "unsupported": unsupported,
        "q0": q0,
        "ours": {
            "q": sol.q,
            "objective": sol.report.objective,
            "solve_secs_median": times[times.len() / 2],
            "runs": times.len(),
            "iterations": sol.report.iterations,
            "status": format!("{:?}", sol.report.status),
            "max_violation": sol.report.max_violation,
            "evaluated": evaluated,
        },
    });
    if let Value::Object(e) = extra {
        for (k, v) in e {
            // Absent blocks are left out rather than written as null.
            if !v.is_null() {
                o.insert(k, v);
            }
        }
    }
    check_finite(&out, "export")?;
    Ok(out)
}

fn summary(v: &Value) -> String {
    let o = &v["ours"];
    format!(
        "ours: {}, {} iterations, objective {:.6}, max violation {:.1e}, median {:.3} ms over {} runs",
        o["status"].as_str().unwrap_or("?"),
        o["iterations"],
        o["objective"].as_f64().unwrap_or(f64::NAN),
        o["max_violation"].as_f64().unwrap_or(f64::NAN),
        o["solve_secs_median"].as_f64().unwrap_or(f64::NAN) * 1e3,
        o["runs"]
    )
}

/// Runs `mannequin bench export-nlp` for the synthetic cold benchmark problem.
pub fn run_synthetic(out: &Path, runs: usize, seed: u64, spread: f64) -> Result<()> {
    crate::io::check_outputs(&[Some(out)])?;
    let model = Arc::new(human_p50m());
    let p = optim::benchmarks::cold_problem(&model, seed, spread)?;
    let mut v = export_problem(p, &model.neutral, runs)?;
    v["source"] = json!({"kind": "cold_benchmark", "seed": seed, "spread": spread});
    write_atomic(out, serde_json::to_string(&v)?.as_bytes())?;
    eprintln!("wrote {} ({})", out.display(), summary(&v));
    Ok(())
}

/// The problem a scene compiles to, solved from the session's posture.
fn export_scene(scene: &Scene, runs: usize) -> Result<Value> {
    let session = Session::headless(scene)?;
    if session.settings.app.solver != stage::scene::SolverKind::Advanced {
        bail!("the scene uses the standard IK, which solves no NLP");
    }
    let (problem, _) = session.build_problem();
    export_problem(problem, &session.q, runs)
}

/// Runs `mannequin bench export-nlp --scene`.
pub fn run_scene(scene_path: &Path, out: &Path, runs: usize) -> Result<()> {
    crate::io::check_outputs(&[Some(out)])?;
    let scene = crate::solve_cmd::read_scene(scene_path)?;
    let mut v =
        export_scene(&scene, runs).with_context(|| format!("in {}", scene_path.display()))?;
    v["source"] = json!({"kind": "scene", "path": scene_path.display().to_string()});
    write_atomic(out, serde_json::to_string(&v)?.as_bytes())?;
    eprintln!("wrote {} ({})", out.display(), summary(&v));
    Ok(())
}

/// SplitMix64: a small seeded generator, so that a seed names the same scenes everywhere.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[(self.next_u64() % items.len() as u64) as usize]
    }
}

/// The arm and lower-spine DOF a random reach posture moves (for the hand `side`, `r` or `l`).
fn reach_dofs(side: &str) -> Vec<String> {
    let arm = [
        "clavicle_elevation",
        "clavicle_protraction",
        "shoulder_flexion",
        "shoulder_abduction",
        "shoulder_internal_rotation",
        "elbow_flexion",
        "forearm_pronation",
        "wrist_flexion",
        "wrist_radial_deviation",
    ];
    let mut v: Vec<String> = arm.iter().map(|d| format!("{side}_{d}")).collect();
    v.extend(
        ["t12l1_flexion", "t12l1_axial_rotation", "t6t7_flexion"]
            .iter()
            .map(|s| s.to_string()),
    );
    v
}

/// One random scene of the shipped kinds, as scene JSON: a body preset, the heels pinned, one
/// or two hand targets, and drawn at random an elbow plane, a hand orientation, a look-at point
/// with vision, balance on or off, a carried mass with potential energy. Every target, the
/// plane and the orientation are taken from one random posture of the arms and the lower
/// spine, so the scene is within reach. Self-collision is on (the default); the scenes have no
/// obstacles.
fn random_scene(rng: &mut SplitMix) -> Result<Value> {
    let preset = *rng.pick(&["P5F", "P50F", "P95F", "P5M", "P50M", "P95M"]);
    let base = json!({
        "anthropometry": {"preset": preset},
        "targets": [{"point": "l_heel", "pin": true}, {"point": "r_heel", "pin": true}],
        "frozen": ["hands"],
    });
    let session = Session::headless(&Scene::from_json(&base.to_string(), None)?)?;
    let m = &*session.model;
    let two_hands = rng.chance(0.35);
    let mut q = m.neutral.clone();
    let sides: &[&str] = if two_hands { &["r", "l"] } else { &["r"] };
    for side in sides {
        for name in reach_dofs(side) {
            let i = m.dof_index(&name)?;
            let r = m.upper[i] - m.lower[i];
            let spread = if name.starts_with('t') { 0.1 } else { 0.35 };
            q[i] = (m.neutral[i] + rng.uniform(-spread, spread) * r)
                .clamp(m.lower[i] + 0.15 * r, m.upper[i] - 0.15 * r);
        }
    }
    let mut data = Data::new(m);
    forward_kinematics(m, &mut data, &q)?;
    let at = |point: &str| -> Result<DVec3> {
        let p = PointRef::named(m, point)?;
        Ok(data.world_from_joint[p.joint].transform_point3(p.point_in_joint))
    };
    let mut targets = vec![
        json!({"point": "l_heel", "pin": true}),
        json!({"point": "r_heel", "pin": true}),
    ];
    for side in sides {
        targets.push(
            json!({"point": format!("{side}_palm"), "target": v3(at(&format!("{side}_palm"))?)}),
        );
    }
    let mut scene = json!({
        "anthropometry": {"preset": preset},
        "targets": targets,
        "frozen": ["hands"],
        "objectives": {"joint_displacement": 1.0, "discomfort": 1.0},
        "stance": {"balance": rng.chance(0.5)},
    });
    if rng.chance(0.3) {
        let z = at("r_elbow")?.z;
        let above = rng.chance(0.3);
        scene["planes"] = json!([{
            "point": "r_elbow", "normal": [0.0, 0.0, 1.0],
            "offset": if above { z - 0.05 } else { z },
            "side": if above { "above" } else { "on" },
        }]);
    }
    if rng.chance(0.3) {
        // The palm's normal, given in the standing reference posture, where it is at `q`.
        let seg = &m.segments[m.segment_index("r_hand")?];
        let axis_zero = DVec3::Y;
        let in_joint = m.world_from_joint_zero[seg.joint].matrix3.transpose() * axis_zero;
        let dir = data.world_from_joint[seg.joint].matrix3 * in_joint;
        scene["orientations"] =
            json!([{"segment": "r_hand", "axis": v3(axis_zero), "direction": v3(dir.normalize())}]);
    }
    if rng.chance(0.4) {
        scene["look_at"] = json!([
            rng.uniform(0.6, 1.5),
            rng.uniform(-0.8, 0.8),
            rng.uniform(0.6, 1.8)
        ]);
        scene["objectives"]["vision"] = json!(1.0);
        scene["objectives"]["head_tilt"] = json!(1.0);
    }
    if rng.chance(0.2) {
        scene["loads"] = json!([{"point": "r_palm", "mass_kg": rng.uniform(1.0, 8.0)}]);
        scene["objectives"]["potential_energy"] = json!(0.5);
    }
    Ok(scene)
}

/// Runs `mannequin bench export-nlp --random N --seed S --out-dir DIR`: writes `P0001.json`,
/// ... to `dir`, each with its scene under `scene`.
pub fn run_random(count: usize, seed: u64, dir: &Path, runs: usize) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut rng = SplitMix(seed);
    for k in 1..=count {
        let scene_json = random_scene(&mut rng)?;
        let scene = Scene::from_json(&scene_json.to_string(), None)
            .with_context(|| format!("random scene {k}"))?;
        let mut v = export_scene(&scene, runs).with_context(|| format!("random scene {k}"))?;
        v["source"] = json!({"kind": "random", "seed": seed, "index": k});
        v["scene"] = scene_json;
        let out = dir.join(format!("P{k:04}.json"));
        write_atomic(&out, serde_json::to_string(&v)?.as_bytes())?;
        eprintln!("wrote {} ({})", out.display(), summary(&v));
    }
    Ok(())
}
