//! Muscle geometry: the shipped sets load on both sides, the tendon-excursion identity
//! `r = -dL/dq` holds for every muscle and every DOF it spans (central finite differences of
//! the path length), DOF a muscle does not span leave its length unchanged, the moment arms
//! have the signs of the muscles' textbook actions, and the left side mirrors the right.

use muscle::{MomentArms, MuscleSet};
use skeleton::kinematics::forward_kinematics;
use skeleton::sample_models::human_p50m;
use skeleton::{Data, Model};

fn postures(model: &Model) -> Vec<Vec<f64>> {
    let mut out = vec![model.zero_posture(), model.neutral.clone()];
    // Two postures spread over the joint ranges (deterministic fractions of each range).
    for (k, f) in [(0usize, 0.3), (1, 0.65)] {
        let q: Vec<f64> = (0..model.nv())
            .map(|j| {
                if j < model.floating_base_dofs {
                    0.0
                } else {
                    let t = (f + 0.37 * (j + k) as f64).fract();
                    let (lo, hi) = (model.lower[j], model.upper[j]);
                    if lo.is_finite() && hi.is_finite() {
                        lo + (hi - lo) * (0.1 + 0.8 * t)
                    } else {
                        0.0
                    }
                }
            })
            .collect();
        out.push(q);
    }
    out
}

#[test]
fn the_shipped_sets_load_on_both_sides() {
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    for side in ["l", "r"] {
        for group in [
            "brachialis",
            "brachioradialis",
            "biceps_long",
            "biceps_short",
            "triceps_lateral",
            "triceps_long",
            "triceps_medial",
            "pronator_teres",
            "supinator",
            "anconeus",
            "latissimus_dorsi",
            "deltoid_scapular",
            "supraspinatus",
            "infraspinatus",
            "subscapularis",
            "flexor_carpi_ulnaris",
            "soleus",
            "vas_lat",
            "glut_max1",
            "tib_ant",
        ] {
            assert!(
                set.muscles
                    .iter()
                    .any(|m| m.group == group && m.side.prefix() == side),
                "{side} {group}"
            );
        }
    }
    assert_eq!(set.len() % 2, 0);
    for m in &set.muscles {
        assert!(m.fmax_n > 0.0 && m.point_count >= 2, "{}", m.name);
        // Founding paper eq. (4): Fmax = 600 kPa x PCSA.
        assert!((m.fmax_n - 600.0e3 * m.pcsa_cm2 * 1e-4).abs() < 1e-9);
    }
}

#[test]
fn moment_arms_equal_minus_the_derivative_of_path_length() {
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    let all: Vec<usize> = (model.floating_base_dofs..model.nv()).collect();
    let mut arms = MomentArms::new(&model, &set, &all).expect("prepared");
    let mut d = Data::new(&model);
    let n = set.len();
    let h = 1e-6;
    let mut checked = 0;
    for q in postures(&model) {
        forward_kinematics(&model, &mut d, &q).expect("fk");
        arms.update(&set, &d);
        for i in 0..n {
            let spanned = set.spanned_dofs(&model, i);
            assert!(!spanned.is_empty(), "{} spans no DOF", set.muscles[i].name);
            for (row, &j) in all.iter().enumerate() {
                let mut qp = q.clone();
                qp[j] += h;
                forward_kinematics(&model, &mut d, &qp).expect("fk");
                let lp = set.path_length(&d, i);
                qp[j] -= 2.0 * h;
                forward_kinematics(&model, &mut d, &qp).expect("fk");
                let lm = set.path_length(&d, i);
                let fd = -(lp - lm) / (2.0 * h);
                let r = arms.moment_arms_m[row * n + i];
                assert!(
                    (r - fd).abs() < 1e-7,
                    "{} about {}: r {r} vs -dL/dq {fd}",
                    set.muscles[i].name,
                    model.dof_names[j]
                );
                if !spanned.contains(&j) {
                    assert_eq!(r, 0.0);
                    assert!(fd.abs() < 1e-8);
                } else {
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 1000, "{checked} muscle-DOF pairs checked");
}

/// Moment arm of muscle `name` about DOF `dof` at posture `q`.
fn arm_of(model: &Model, set: &MuscleSet, q: &[f64], name: &str, dof: &str) -> f64 {
    let i = set.index(name).unwrap_or_else(|| panic!("muscle {name}"));
    let j = model.dof_index(dof).expect("dof");
    let mut arms = MomentArms::new(model, set, &[j]).expect("prepared");
    let mut d = Data::new(model);
    forward_kinematics(model, &mut d, q).expect("fk");
    arms.update(set, &d);
    arms.moment_arms_m[i]
}

#[test]
fn moment_arms_have_the_signs_of_the_textbook_actions() {
    // Actions of the muscles (e.g. Gray's Anatomy; Kapandji): + means the muscle's tension
    // turns the DOF in its positive direction (flexion, dorsiflexion, pronation, radial
    // deviation, abduction, internal rotation, inversion). Checked with the elbow at 60 deg,
    // the knee at 30 deg, the hip at 20 deg and the forearm in mid pronation, where the
    // signs are not in doubt.
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    for side in ["r", "l"] {
        let mut q = model.zero_posture();
        for (dof, v) in [
            ("elbow_flexion", 60f64.to_radians()),
            ("knee_flexion", 30f64.to_radians()),
            ("hip_flexion", 20f64.to_radians()),
            ("ankle_dorsiflexion", -5f64.to_radians()),
        ] {
            q[model.dof_index(&format!("{side}_{dof}")).expect("dof")] = v;
        }
        let cases: &[(&str, &[&str], &[&str])] = &[
            (
                "elbow_flexion",
                &["BRA", "BIClong", "BICshort", "brachiorad_2", "pron_teres_1"],
                &["TRIlong", "TRIlat", "TRImed", "anconeus_3"],
            ),
            // Pronation: not the pronator quadratus nor the humeral head of pronator teres,
            // whose pronation moment arms are near zero on our model (its pronation axis is
            // the elbow-to-wrist line, not the radial head to ulnar head line; see
            // scripts/gen_muscles.py).
            (
                "forearm_pronation",
                &["pron_teres_2"],
                &["supinator_2", "supinator_4", "BICshort", "BIClong"],
            ),
            ("wrist_flexion", &["FCR", "FCU", "PL"], &["ECRB", "ECU"]),
            ("wrist_radial_deviation", &["ECRL", "FCR"], &["ECU", "FCU"]),
            (
                "hip_flexion",
                &["iliacus", "psoas", "rect_fem", "tfl"],
                &["glut_max2", "semimem", "bifemlh"],
            ),
            (
                "knee_flexion",
                &["semimem", "semiten", "bifemsh", "med_gas"],
                &["vas_lat", "vas_med", "rect_fem"],
            ),
            (
                "ankle_dorsiflexion",
                &["tib_ant", "ext_dig", "ext_hal"],
                &["soleus", "med_gas", "lat_gas", "flex_hal"],
            ),
            (
                "shoulder_flexion",
                &["pect_maj_t_3", "BIClong", "coracobr_1"],
                &["lat_dorsi_3", "TRIlong", "delt_scap_1", "ter_maj_2"],
            ),
            (
                "shoulder_abduction",
                &["delt_scap_7", "supra_3"],
                &["lat_dorsi_3", "pect_maj_t_3", "ter_maj_2"],
            ),
            (
                "shoulder_internal_rotation",
                &["lat_dorsi_3", "pect_maj_t_3", "subscap_3"],
                &["infra_3", "ter_min_2"],
            ),
            (
                "hip_abduction",
                &["glut_med2", "tfl"],
                &["add_long", "grac"],
            ),
            (
                "ankle_inversion",
                &["tib_post", "tib_ant"],
                &["per_long", "per_brev"],
            ),
        ];
        for (dof, pos, neg) in cases {
            let dof = format!("{side}_{dof}");
            for m in *pos {
                let r = arm_of(&model, &set, &q, &format!("{side}_{m}"), &dof);
                assert!(r > 1e-3, "{side}_{m} about {dof}: {r}");
            }
            for m in *neg {
                let r = arm_of(&model, &set, &q, &format!("{side}_{m}"), &dof);
                assert!(r < -1e-3, "{side}_{m} about {dof}: {r}");
            }
        }
    }
}

#[test]
fn the_left_side_mirrors_the_right() {
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    let sided: Vec<(usize, usize)> = model
        .dof_names
        .iter()
        .enumerate()
        .filter_map(|(j, n)| {
            let rest = n.strip_prefix("r_")?;
            Some((j, model.dof_index(&format!("l_{rest}")).ok()?))
        })
        .collect();
    let rows: Vec<usize> = sided.iter().flat_map(|&(r, l)| [r, l]).collect();
    let mut arms = MomentArms::new(&model, &set, &rows).expect("prepared");
    let mut d = Data::new(&model);
    let n = set.len();
    for q0 in postures(&model).into_iter().skip(2) {
        // The same angles on both sides.
        let mut q = q0.clone();
        for &(r, l) in &sided {
            q[l] = q0[r];
        }
        forward_kinematics(&model, &mut d, &q).expect("fk");
        arms.update(&set, &d);
        for (i, m) in set.muscles.iter().enumerate() {
            let Some(rest) = m.name.strip_prefix("r_") else {
                continue;
            };
            let il = set.index(&format!("l_{rest}")).expect("left twin");
            for (k, _) in sided.iter().enumerate() {
                let r = arms.moment_arms_m[(2 * k) * n + i];
                let l = arms.moment_arms_m[(2 * k + 1) * n + il];
                assert!((r - l).abs() < 1e-12, "{}: {r} vs {l}", m.name);
            }
        }
    }
}

#[test]
fn the_asset_carries_the_source_parameters() {
    // Every muscle of the asset against its row of data/osim_muscles.csv (OpenSim
    // model files): Fmax = 600 kPa x PCSA, optimal fibre and tendon slack lengths.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/osim_muscles.csv");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{} is missing: {e}", path.display()));
    let asset: serde_json::Value =
        serde_json::from_str(muscle::geometry::STANDARD_ASSET).expect("asset parses");
    let rows: Vec<Vec<&str>> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split(',').collect())
        .collect();
    let muscles = asset["muscles"].as_array().expect("muscles");
    assert!(muscles.len() >= 80);
    for m in muscles {
        let (source, name) = (
            m["source"].as_str().expect("source"),
            m["name"].as_str().expect("name"),
        );
        let key = if source == "gait2392" {
            format!("{name}_r")
        } else {
            name.to_owned()
        };
        let row = rows
            .iter()
            .find(|r| r[0] == source && r[1] == key)
            .unwrap_or_else(|| panic!("{source} {key} not in the table"));
        let f = |k: usize| row[k].parse::<f64>().expect("number");
        let fmax = 600.0e3 * m["pcsa_cm2"].as_f64().expect("pcsa") * 1e-4;
        assert!(
            (fmax - f(3)).abs() < 0.01 * f(3).max(1.0),
            "{key}: {fmax} vs {}",
            f(3)
        );
        assert_eq!(m["optimal_fibre_length_m"].as_f64(), Some(f(4)), "{key}");
        assert_eq!(m["tendon_slack_length_m"].as_f64(), Some(f(5)), "{key}");
    }
}

#[test]
fn a_muscle_serialises_its_side_as_before() {
    // The side is skeleton's Side (lower case in the scene formats), but a muscle's JSON keeps
    // its "Left" / "Right".
    let set = MuscleSet::standard(&human_p50m()).expect("loads");
    for (side, name) in [(muscle::Side::Left, "Left"), (muscle::Side::Right, "Right")] {
        let m = set
            .muscles
            .iter()
            .find(|m| m.side == side)
            .expect("a muscle");
        let v = serde_json::to_value(m).expect("serialises");
        assert_eq!(v["side"], name, "{v}");
    }
}

/// The elbow moment arms of arm26's muscles on our arm, which wrap arm26's elbow cylinder:
/// brachialis flexes over the whole elbow range (without the wrap its line crosses the elbow
/// axis near full extension), and the triceps heads are within 10 % of arm26's own moment
/// arms in OpenSim 4.6 at 90 and 130 degrees (`data/opensim/opensim_arm26_moment_arms.csv`),
/// scaled as the set scales arm26's points: by our upper arm's length over arm26's.
#[test]
fn elbow_moment_arms_follow_the_wrap_cylinder() {
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    let elbow = model.dof_index("r_elbow_flexion").expect("dof");
    let (lo, hi) = (model.lower[elbow].max(0.0), model.upper[elbow]);
    let at = |deg: f64, name: &str| {
        let mut q = model.zero_posture();
        q[elbow] = deg.to_radians();
        arm_of(&model, &set, &q, name, "r_elbow_flexion")
    };
    for k in 0..=60 {
        let deg = (lo + (hi - lo) * k as f64 / 60.0).to_degrees();
        let r = at(deg, "r_BRA");
        assert!(r > 0.0, "brachialis at {deg:.1} deg: {r:.5} m");
    }
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/opensim/opensim_arm26_moment_arms.csv"
    ))
    .expect("OpenSim's moment arms");
    let asset: serde_json::Value =
        serde_json::from_str(muscle::geometry::STANDARD_ASSET).expect("asset");
    let source_length = asset["attachments"]["upper_arm"]["source_length_m"]
        .as_f64()
        .expect("length");
    let point = |n: &str| {
        let p = &model.points[model.point_index(n).expect("point")];
        model.world_from_joint_zero[p.joint].transform_point3(p.point_in_joint)
    };
    let scale = (point("r_shoulder") - point("r_elbow")).length() / source_length;
    let mut checked = 0;
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let deg: f64 = f[0].parse().expect("angle");
        if !(f[1].starts_with("TRI") && (deg == 90.0 || deg == 130.0)) {
            continue;
        }
        let theirs: f64 = scale * f[3].parse::<f64>().expect("moment arm");
        let ours = at(deg, &format!("r_{}", f[1]));
        println!(
            "{} at {deg} deg: ours {ours:.5} m, arm26 scaled by {scale:.3}: {theirs:.5} m",
            f[1]
        );
        assert!(
            ((ours - theirs) / theirs).abs() < 0.10,
            "{} at {deg} deg: {ours:.5} m against arm26's {theirs:.5} m",
            f[1]
        );
        checked += 1;
    }
    assert_eq!(checked, 6);
}

#[test]
fn the_shoulder_girdle_and_trunk_lines_have_the_textbook_actions() {
    // Actions from Kendall, McCreary, Provance, Rodgers & Romani, Muscles: Testing and
    // Function (5th ed., 2005), the shoulder-girdle and trunk chapters, and Gray's Anatomy
    // (41st ed.): the upper trapezius (the clavicular part, from the occiput and the
    // ligamentum nuchae to the lateral clavicle) and levator scapulae elevate the shoulder
    // girdle; serratus anterior and pectoralis minor protract (abduct) the scapula; the
    // rhomboids and the middle trapezius retract (adduct) it; the clavicular deltoid flexes
    // the shoulder; erector spinae extends the lumbar spine and bends it to its own side;
    // the obliques flex the trunk and bend it to their side, the external oblique rotating
    // it to the opposite side and the internal oblique to the same side.
    //
    // Our DOF (crates/skeleton/src/body.rs): clavicle elevation + raises the shoulder,
    // protraction + brings it forward, shoulder flexion + raises the arm forward, spine
    // flexion + bends forward, lateral bending + bends to the left, axial rotation + turns
    // the front to the left; the sides mirror so that + is the same motion on both
    // clavicles and shoulders.
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    let q = model.neutral.clone();
    for side in ["r", "l"] {
        // +1 where the anatomical "own side" is the left.
        let own = if side == "l" { 1.0 } else { -1.0 };
        let sided = |d: &str| format!("{side}_{d}");
        let cases: Vec<(String, &[&str], f64)> = vec![
            (
                sided("clavicle_elevation"),
                &["trap_clav_1", "trap_clav_2", "lev_scap_1", "lev_scap_2"],
                1.0,
            ),
            (
                sided("clavicle_protraction"),
                &[
                    "serr_ant_4",
                    "serr_ant_5",
                    "serr_ant_6",
                    "pect_min_1",
                    "pect_min_2",
                    "pect_min_3",
                    "pect_min_4",
                ],
                1.0,
            ),
            (
                sided("clavicle_protraction"),
                &[
                    "rhomboid_1",
                    "rhomboid_2",
                    "rhomboid_3",
                    "rhomboid_4",
                    "rhomboid_5",
                    "trap_scap_4",
                    "trap_scap_5",
                    "trap_scap_6",
                ],
                -1.0,
            ),
        ];
        // The trunk lines span L4/L5 (gait2392's one lumbar joint).
        let mut cases = cases;
        cases.push(("l4l5_flexion".into(), &["ercspn"], -1.0));
        cases.push(("l4l5_flexion".into(), &["intobl", "extobl"], 1.0));
        cases.push((
            "l4l5_lateral_bending".into(),
            &["ercspn", "intobl", "extobl"],
            own,
        ));
        cases.push(("l4l5_axial_rotation".into(), &["extobl"], -own));
        cases.push(("l4l5_axial_rotation".into(), &["intobl"], own));
        for (dof, muscles, sign) in &cases {
            for m in *muscles {
                let r = arm_of(&model, &set, &q, &format!("{side}_{m}"), dof);
                assert!(
                    r * sign > 1e-3,
                    "{side}_{m} about {dof}: {r} (expected sign {sign})"
                );
            }
        }
        // The clavicular deltoid, checked with the arm 20 deg forward: with the arm hanging its
        // lines pass close to the shoulder's flexion axis (scripts/gen_muscles.py).
        let mut q20 = q.clone();
        q20[model.dof_index(&sided("shoulder_flexion")).expect("dof")] = 20f64.to_radians();
        for m in ["delt_clav_1", "delt_clav_2", "delt_clav_3", "delt_clav_4"] {
            let r = arm_of(
                &model,
                &set,
                &q20,
                &format!("{side}_{m}"),
                &sided("shoulder_flexion"),
            );
            assert!(r > 5e-3, "{side}_{m} about shoulder flexion at 20 deg: {r}");
        }
    }
}
