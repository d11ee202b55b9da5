//! The hand's joint ranges come from `data/hand_joint_rom.csv` (Sancho-Bru / Peña-Pitarch
//! hand model limits): every hand DOF names its row in `Model::range_sources`
//! (`hand_joint_rom.csv DIGIT JOINT DOF SOURCE ...`), and its range equals that row's
//! `min_deg..max_deg`. A missing table fails the test.

use skeleton::Preset;
use skeleton::body::build_body;

fn table() -> String {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/hand_joint_rom.csv");
    std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("reference table {} missing: {e}", path.display()))
}

#[test]
fn hand_ranges_equal_the_rows_of_hand_joint_rom_csv() {
    let text = table();
    // (digit, joint, dof, source) -> (min, max) in degrees.
    let mut rows = std::collections::BTreeMap::new();
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 6 {
            continue;
        }
        if let (Ok(lo), Ok(hi)) = (f[3].parse::<f64>(), f[4].parse::<f64>()) {
            rows.insert((f[0], f[1], f[2], f[5]), (lo, hi));
        }
    }
    assert!(rows.len() > 30, "table parsed: {} rows", rows.len());
    for preset in [Preset::P5F, Preset::P95M] {
        let m = build_body(&preset.anthropometry()).expect("body");
        let mut checked = 0;
        for side in ["l", "r"] {
            for digit in ["thumb", "index", "middle", "ring", "little"] {
                let prefix = format!("{side}_{digit}_");
                for i in (0..m.nv()).filter(|&i| m.dof_names[i].starts_with(&prefix)) {
                    let src = &m.range_sources[i];
                    let t: Vec<&str> = src.split_whitespace().collect();
                    assert!(
                        t.len() >= 5 && t[0] == "hand_joint_rom.csv" && t[1] == digit,
                        "{}: range source {src:?} is not a row of hand_joint_rom.csv",
                        m.dof_names[i]
                    );
                    // The DOF's name says which of the row's DOF it is.
                    let name = &m.dof_names[i];
                    let dof = if name.ends_with("flexion") {
                        "flex_ext"
                    } else {
                        "abd_add"
                    };
                    assert_eq!(t[3], dof, "{name}: {src}");
                    assert!(
                        name.contains(&format!("_{}_", t[2].to_lowercase())),
                        "{name}: {src}"
                    );
                    let (lo, hi) = rows
                        .get(&(t[1], t[2], t[3], t[4]))
                        .copied()
                        .unwrap_or_else(|| panic!("{name}: no row {src:?}"));
                    assert!(
                        (m.lower[i].to_degrees() - lo).abs() < 1e-9
                            && (m.upper[i].to_degrees() - hi).abs() < 1e-9,
                        "{name}: {}..{} deg, table {lo}..{hi}",
                        m.lower[i].to_degrees(),
                        m.upper[i].to_degrees()
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 50, "two hands of 25 DOF");
    }
}
