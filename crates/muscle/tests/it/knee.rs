//! The knee lines: the quadriceps' insertions move with the knee (gait2392's patellar
//! mechanism) over Rajagopal2016's femoral cylinder, and gastrocnemius wraps the shank and the
//! femoral condyles (Rajagopal2016's path). Signs from anatomy over 0-100 deg of flexion on
//! both sides, and sizes against the source models' own moment arms computed by OpenSim 4.6
//! (`data/opensim/opensim_knee_moment_arms.csv`, `scripts/opensim_knee_moment_arms.py`).

use muscle::{MomentArms, MuscleSet};
use skeleton::kinematics::forward_kinematics;
use skeleton::sample_models::human_p50m;
use skeleton::{Data, Model};

const QUADRICEPS: [&str; 4] = ["rect_fem", "vas_med", "vas_int", "vas_lat"];
const GASTROCNEMIUS: [&str; 2] = ["med_gas", "lat_gas"];

/// Moment arms about `{side}_knee_flexion` of the named lines (side prefixed) at `deg` of
/// flexion, everything else at zero.
fn knee_arms(model: &Model, set: &MuscleSet, side: &str, deg: f64, names: &[&str]) -> Vec<f64> {
    let knee = model
        .dof_index(&format!("{side}_knee_flexion"))
        .expect("dof");
    let mut arms = MomentArms::new(model, set, &[knee]).expect("prepared");
    let mut q = model.zero_posture();
    q[knee] = deg.to_radians();
    let mut d = Data::new(model);
    forward_kinematics(model, &mut d, &q).expect("fk");
    arms.update(set, &d);
    names
        .iter()
        .map(|n| arms.moment_arms_m[set.index(&format!("{side}_{n}")).expect("line")])
        .collect()
}

#[test]
fn the_quadriceps_extend_and_gastrocnemius_flexes_the_knee_from_0_to_100_degrees() {
    // Kendall, McCreary, Provance, Rodgers & Romani, Muscles: Testing and Function (5th ed.,
    // 2005), the lower-extremity chapter, and Gray's Anatomy (41st ed.): the quadriceps femoris
    // (rectus femoris and the three vasti) extends the knee; gastrocnemius plantar flexes the
    // ankle and flexes the knee. Our knee flexion is + (crates/skeleton/src/body.rs), so an
    // extensor's moment arm is negative.
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    for side in ["r", "l"] {
        for k in 0..=20 {
            let deg = 5.0 * k as f64;
            for (name, r) in QUADRICEPS
                .iter()
                .zip(knee_arms(&model, &set, side, deg, &QUADRICEPS))
            {
                // An extensor arm of a size that carries the knee: more than 15 mm (the source
                // model's are 24-50 mm over this range, the table below).
                assert!(r < -0.015, "{side}_{name} at {deg} deg: {r:.4} m");
            }
            for (name, r) in
                GASTROCNEMIUS
                    .iter()
                    .zip(knee_arms(&model, &set, side, deg, &GASTROCNEMIUS))
            {
                assert!(r > 0.005, "{side}_{name} at {deg} deg: {r:.4} m");
            }
        }
    }
}

#[test]
fn gastrocnemius_wraps_the_condyles_and_the_shank() {
    // Near extension Rajagopal2016's condylar cylinder holds the line off the back of the
    // femur; in deep flexion its shank cylinder holds it off the calf.
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    let mut d = Data::new(&model);
    for side in ["r", "l"] {
        for name in GASTROCNEMIUS {
            let i = set.index(&format!("{side}_{name}")).expect("line");
            let mut held = |deg: f64, w: usize| {
                let mut q = model.zero_posture();
                q[model
                    .dof_index(&format!("{side}_knee_flexion"))
                    .expect("dof")] = f64::to_radians(deg);
                forward_kinematics(&model, &mut d, &q).expect("fk");
                set.path_at(&d, i).wraps_over(w)
            };
            let condyles = set
                .wraps_range(i)
                .find(|&w| {
                    // The surface on the thigh.
                    set.wraps[w].joint
                        == model.segments[model
                            .segment_index(&format!("{side}_thigh"))
                            .expect("thigh")]
                        .joint
                })
                .expect("condylar cylinder");
            let shank = set
                .wraps_range(i)
                .find(|&w| w != condyles)
                .expect("shank cylinder");
            for deg in [0.0, 10.0] {
                assert!(held(deg, condyles), "{side}_{name} at {deg} deg: condyles");
            }
            for deg in [60.0, 90.0, 100.0] {
                assert!(held(deg, shank), "{side}_{name} at {deg} deg: shank");
            }
        }
    }
}

/// Our knee moment arms against the source models' in OpenSim at the same flexion, the
/// source's scaled as the set scales its points (thigh points by our thigh over gait2392's
/// femur, shank points by our shank over its tibia: the geometric mean of the two).
///
/// Quadriceps, 0-70 deg: within 10 % of gait2392's. Their insertion moves relative to the
/// femur exactly as gait2392 moves it (its moving points and the tibia's translation, splined
/// again), so only the segment scaling and our hinge knee (about gait2392's knee centre at 0
/// deg) differ. Quadriceps, 80-100 deg: between gait2392's and Rajagopal2016's, within 10 %
/// outside the band they span. There gait2392 lifts the line off the femur by conditional via
/// points (which would make the length jump) and ours by Rajagopal2016's cylinder, placed from
/// its knee centre, 12 mm from gait2392's; Rajagopal2016's own quadriceps, which insert on a
/// patella body, have 17-24 mm at 90-100 deg where gait2392's have 24-30 mm.
///
/// Gastrocnemius: within 30 % of Rajagopal2016's, whose path and surfaces ours take. Its femur
/// and tibia points are placed on gait2392's bones from the knee centre and its insertion on
/// gait2392's calcaneus, whose ankle lies elsewhere than Rajagopal2016's.
#[test]
fn knee_moment_arms_follow_the_source_models_in_opensim() {
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/opensim/opensim_knee_moment_arms.csv"
    ))
    .expect("OpenSim's moment arms");
    let asset: serde_json::Value =
        serde_json::from_str(muscle::geometry::STANDARD_ASSET).expect("asset");
    let source = |a: &str| {
        asset["attachments"][a]["source_length_m"]
            .as_f64()
            .expect("length")
    };
    let point = |n: &str| {
        let p = &model.points[model.point_index(n).expect("point")];
        model.world_from_joint_zero[p.joint].transform_point3(p.point_in_joint)
    };
    let thigh = (point("r_hip") - point("r_knee")).length() / source("thigh");
    let shank = (point("r_knee") - point("r_ankle")).length() / source("shank");
    let scale = (thigh * shank).sqrt();
    // (model, our line without side, degrees) -> the source's moment arm, scaled.
    let mut theirs = std::collections::BTreeMap::new();
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let name = f[2].strip_prefix("r_").expect("right side").to_string();
        let deg: i64 = f[3].parse().expect("angle");
        let r: f64 = f[4].parse().expect("moment arm");
        theirs.insert((f[0].to_string(), name, deg), scale * r);
    }
    let get =
        |model: &str, name: &str, deg: i64| theirs[&(model.to_string(), name.to_string(), deg)];
    let mut checked = 0;
    for deg in (0..=100).step_by(10) {
        for side in ["r", "l"] {
            for name in QUADRICEPS {
                let ours = knee_arms(&model, &set, side, deg as f64, &[name])[0];
                let (g, r) = (get("gait2392", name, deg), get("rajagopal2016", name, deg));
                println!(
                    "{side}_{name} at {deg} deg: ours {ours:.4} m, gait2392 {g:.4} m, rajagopal2016 {r:.4} m (scaled by {scale:.3})"
                );
                if deg <= 70 {
                    assert!(
                        ((ours - g) / g).abs() < 0.10,
                        "{side}_{name} at {deg} deg: {ours:.4} m against gait2392's {g:.4} m"
                    );
                } else {
                    let (lo, hi) = (g.abs().min(r.abs()), g.abs().max(r.abs()));
                    assert!(
                        ours.abs() > 0.9 * lo && ours.abs() < 1.1 * hi,
                        "{side}_{name} at {deg} deg: {ours:.4} m outside gait2392's {g:.4} m and rajagopal2016's {r:.4} m"
                    );
                }
                checked += 1;
            }
            for name in GASTROCNEMIUS {
                let ours = knee_arms(&model, &set, side, deg as f64, &[name])[0];
                let r = get("rajagopal2016", name, deg);
                println!("{side}_{name} at {deg} deg: ours {ours:.4} m, rajagopal2016 {r:.4} m");
                assert!(
                    ((ours - r) / r).abs() < 0.30,
                    "{side}_{name} at {deg} deg: {ours:.4} m against rajagopal2016's {r:.4} m"
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 2 * 6 * 11);
}
