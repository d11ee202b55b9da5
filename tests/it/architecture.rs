//! ARCHITECTURE.md stays true: every crate of the workspace has its row, and every source file
//! of every crate is listed in its crate's module table (and every file listed exists).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `.rs` files below `dir`, relative to it, with `/` separators.
fn sources(dir: &Path, prefix: &str, out: &mut BTreeSet<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let p = e.path();
        if p.is_dir() {
            sources(&p, &format!("{prefix}{name}/"), out);
        } else if name.ends_with(".rs") {
            out.insert(format!("{prefix}{name}"));
        }
    }
}

/// The first cell of each table row under a heading, as written between backticks.
fn listed(section: &str) -> BTreeSet<String> {
    section
        .lines()
        .filter(|l| l.starts_with("| `"))
        .filter_map(|l| l[3..].split('`').next().map(str::to_owned))
        .collect()
}

#[test]
fn the_architecture_lists_every_crate_and_every_module() {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).expect("ARCHITECTURE.md");
    let manifest = std::fs::read_to_string(root().join("Cargo.toml")).expect("Cargo.toml");
    let members: Vec<String> = manifest
        .lines()
        .find(|l| l.starts_with("members"))
        .expect("workspace members")
        .split('"')
        .skip(1)
        .step_by(2)
        .map(str::to_owned)
        .collect();
    assert!(members.len() >= 6, "{members:?}");
    let crates = text
        .split("\n## ")
        .find(|s| s.starts_with("Crates"))
        .expect("a Crates section");
    let rows = listed(crates);
    for m in &members {
        // The package's name, from its manifest.
        let manifest = std::fs::read_to_string(root().join(m).join("Cargo.toml")).expect(m);
        let name = manifest
            .lines()
            .find_map(|l| l.strip_prefix("name = \""))
            .and_then(|l| l.split('"').next())
            .expect("package name");
        assert!(rows.contains(name), "the crate {name} has no row: {rows:?}");
    }
    assert!(rows.contains("mannequin"), "the binary has no row");
    // Module tables: "### `name` (`path`)" then a table of files.
    let mut checked = 0;
    for section in text.split("\n### ").skip(1) {
        let head = section.lines().next().unwrap_or("");
        let Some(path) = head.split('`').nth(3) else {
            continue;
        };
        let dir = root().join(path);
        assert!(dir.is_dir(), "{head}: {path} is not a folder");
        let mut actual = BTreeSet::new();
        sources(&dir, "", &mut actual);
        // Rows of other files (shaders, assets) are allowed; the `.rs` rows must match.
        let written: BTreeSet<String> = listed(section)
            .into_iter()
            .filter(|f| f.ends_with(".rs"))
            .collect();
        let missing: Vec<&String> = actual.difference(&written).collect();
        let stale: Vec<&String> = written.difference(&actual).collect();
        assert!(
            missing.is_empty() && stale.is_empty(),
            "{head}: files not listed {missing:?}, listed but absent {stale:?}"
        );
        checked += 1;
    }
    assert!(
        checked >= members.len(),
        "{checked} module tables for {} crates",
        members.len()
    );
}
