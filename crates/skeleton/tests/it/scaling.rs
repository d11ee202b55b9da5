//! Scaling with the anthropometric spec, and the reference tables the model's numbers come
//! from (read from the repository's `data/`; a missing table fails the test).

use glam::DVec3;
use skeleton::body::build_body;
use skeleton::kinematics::{body_point_in_world, forward_kinematics};
use skeleton::{Data, Model, Preset};

fn points_at_zero(m: &Model) -> impl Fn(&str) -> DVec3 + '_ {
    let mut d = Data::new(m);
    forward_kinematics(m, &mut d, &m.zero_posture()).expect("fk");
    move |name: &str| body_point_in_world(m, &d, m.point_index(name).expect("point"))
}

#[test]
fn segment_lengths_follow_stature_and_hand_links_follow_hl_hb() {
    let small = Preset::P5F.anthropometry();
    let large = Preset::P95M.anthropometry();
    let (ms, ml) = (
        build_body(&small).expect("P5F"),
        build_body(&large).expect("P95M"),
    );
    let (ps, pl) = (points_at_zero(&ms), points_at_zero(&ml));
    let k = large.stature_m / small.stature_m;
    for (a, b) in [
        ("l_shoulder", "l_elbow"),
        ("l_elbow", "l_wrist"),
        ("r_hip", "r_knee"),
        ("r_knee", "r_ankle"),
        ("pelvis", "head_top"),
        ("l_shoulder", "r_shoulder"),
        ("l_heel", "l_toe_tip"),
    ] {
        let (ls, ll) = (ps(a).distance(ps(b)), pl(a).distance(pl(b)));
        assert!(
            (ll / ls - k).abs() < 1e-9,
            "{a}-{b}: ratio {} vs stature ratio {k}",
            ll / ls
        );
    }
    // Along the fingers, phalanx lengths scale with HL; across the hand, MCP spacing with HB.
    let khl = large.hand_length_m / small.hand_length_m;
    let khb = large.hand_breadth_m / small.hand_breadth_m;
    let joint_origin = |m: &Model, dof: &str| {
        let mut d = Data::new(m);
        forward_kinematics(m, &mut d, &m.zero_posture()).expect("fk");
        d.world_from_joint[m.dof_index(dof).expect("dof")].translation
    };
    for f in ["index", "middle", "ring", "little"] {
        let len = |m: &Model| {
            joint_origin(m, &format!("r_{f}_mcp_flexion"))
                .distance(joint_origin(m, &format!("r_{f}_pip_flexion")))
        };
        assert!(
            (len(&ml) / len(&ms) - khl).abs() < 1e-9,
            "{f} proximal phalanx"
        );
    }
    let thumb = |m: &Model| {
        joint_origin(m, "l_thumb_mcp_flexion").distance(joint_origin(m, "l_thumb_ip_flexion"))
    };
    assert!((thumb(&ml) / thumb(&ms) - khl).abs() < 1e-9);
    let spread = |m: &Model| {
        let a = joint_origin(m, "r_index_mcp_flexion");
        let b = joint_origin(m, "r_little_mcp_flexion");
        // Radio-ulnar separation: along the world X axis in the zero posture (thumb forward).
        (a.x - b.x).abs()
    };
    assert!((spread(&ml) / spread(&ms) - khb).abs() < 1e-9);
    // Buchholz et al. 1992: index proximal phalanx 0.245 HL.
    let idx =
        joint_origin(&ml, "r_index_mcp_flexion").distance(joint_origin(&ml, "r_index_pip_flexion"));
    assert!((idx - 0.245 * large.hand_length_m).abs() < 1e-12);
}

/// A reference table of the repository's `data/` folder (a missing file fails the test).
fn data_table(name: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(name);
    std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("reference table {} missing: {e}", path.display()))
}

fn rows(text: &str) -> Vec<Vec<String>> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split(',').map(|c| c.trim().to_owned()).collect())
        .collect()
}

#[test]
fn presets_match_the_ansur_ii_table() {
    let text = data_table("ansur2_summary_computed.csv");
    let table = rows(&text);
    let header = &table[0];
    let col = |n: &str| header.iter().position(|h| h == n).expect("column");
    let value = |sex: &str, measure: &str, pct: &str| -> f64 {
        let r = table
            .iter()
            .find(|r| r[col("sex")] == sex && r[col("measure")] == measure)
            .expect("row");
        r[col(pct)].parse().expect("number")
    };
    for (p, sex, pct) in [
        (Preset::P5F, "female", "p05"),
        (Preset::P50F, "female", "p50"),
        (Preset::P95F, "female", "p95"),
        (Preset::P5M, "male", "p05"),
        (Preset::P50M, "male", "p50"),
        (Preset::P95M, "male", "p95"),
    ] {
        let a = p.anthropometry();
        assert!(
            (a.stature_m * 1000.0 - value(sex, "stature", pct)).abs() < 1e-9,
            "{p:?} stature"
        );
        assert!(
            (a.mass_kg - value(sex, "weightkg", pct)).abs() < 1e-9,
            "{p:?} mass"
        );
        assert!(
            (a.hand_length_m * 1000.0 - value(sex, "handlength", pct)).abs() < 1e-9,
            "{p:?} HL"
        );
        assert!(
            (a.hand_breadth_m * 1000.0 - value(sex, "handbreadth", pct)).abs() < 1e-9,
            "{p:?} HB"
        );
    }
}

#[test]
fn segment_masses_match_the_de_leva_table() {
    let text = data_table("bsip_deleva1996.csv");
    let table = rows(&text);
    let pct = |seg: &str, sex: &str| -> f64 {
        table
            .iter()
            .find(|r| r[0] == seg && r[1] == sex)
            .expect("row")[4]
            .parse()
            .expect("mass %")
    };
    for (preset, sex) in [(Preset::P50M, "male"), (Preset::P50F, "female")] {
        let a = preset.anthropometry();
        let m = build_body(&a).expect("body");
        let all = ["head", "upper_trunk", "middle_trunk", "lower_trunk"]
            .iter()
            .map(|s| pct(s, sex))
            .sum::<f64>()
            + 2.0
                * ["upper_arm", "forearm", "hand", "thigh", "shank", "foot"]
                    .iter()
                    .map(|s| pct(s, sex))
                    .sum::<f64>();
        for (segment, row) in [
            ("r_thigh", "thigh"),
            ("l_shank", "shank"),
            ("r_upper_arm", "upper_arm"),
            ("l_forearm", "forearm"),
            ("head", "head"),
        ] {
            let j = m.segments[m.segment_index(segment).expect("segment")].joint;
            let expected = a.mass_kg * pct(row, sex) / all;
            assert!(
                (m.mass_kg[j] - expected).abs() < 1e-9 * a.mass_kg,
                "{sex} {segment}: {} vs {expected}",
                m.mass_kg[j]
            );
        }
    }
}
