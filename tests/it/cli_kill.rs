//! Exports that survive being killed: 100 random SIGKILLs during `.glb` exports and 100 during
//! `.gltf` exports to the same file, alternating two scenes (whose buffers differ). After every
//! kill the output is an earlier export or the new one, complete (it imports); after the next
//! run that finishes, no temporary file and no unreferenced buffer is left.

#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn scene(name: &str) -> String {
    format!("{}/assets/scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn export(scene: &str, flag: &str, out: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mannequin"));
    c.args([
        "export",
        scene,
        flag,
        out.to_str().expect("utf-8"),
        "--no-solve",
    ])
    .stdout(Stdio::null())
    .stderr(Stdio::null());
    c
}

/// A small linear congruential generator: the kill times, reproducibly.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn kill_test(flag: &str, file: &str, seed: u64) {
    let dir = std::env::temp_dir().join(format!(
        "mannequin-kill-{}-{}",
        file.replace('.', "-"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let out: PathBuf = dir.join(file);
    let scenes = [scene("reach-over-table.json"), scene("reach-one-hand.json")];
    // Whole runs of each scene: a first complete file, and how long an export takes once
    // the binary and the assets are in the page cache (the first run, reading them from
    // disk, can take several times as long, and kills timed by it would mostly come late).
    let mut longest = Duration::ZERO;
    for pass in 0..2 {
        for s in &scenes {
            let t = Instant::now();
            let st = export(s, flag, &out).status().expect("run");
            assert!(st.success(), "{flag} export of {s}");
            if pass == 1 {
                longest = longest.max(t.elapsed());
            }
        }
    }
    let mut rng = Lcg(seed);
    let mut killed = 0;
    for k in 0..100 {
        let mut child = export(&scenes[k % 2], flag, &out).spawn().expect("spawn");
        std::thread::sleep(longest.mul_f64(rng.next()));
        if child.try_wait().expect("wait").is_none() {
            killed += 1;
        }
        let _ = child.kill();
        let _ = child.wait();
        // The file there is a whole export, the old one or the new one.
        let back = stage::export::import_posture(&out)
            .unwrap_or_else(|e| panic!("after kill {k}: {} is not whole: {e}", out.display()));
        assert!(back.model.nv() > 100);
    }
    // Most runs must die mid-way for the test to mean anything (the machine's load varies).
    assert!(
        killed >= 30,
        "only {killed} of 100 runs were killed before they ended"
    );
    // A run that finishes cleans up after the killed ones.
    assert!(
        export(&scenes[0], flag, &out)
            .status()
            .expect("run")
            .success()
    );
    let left = names(&dir);
    let temps: Vec<&String> = left.iter().filter(|n| n.contains(".tmp-")).collect();
    assert!(temps.is_empty(), "temporary files left: {temps:?}");
    let expected = if flag == "--gltf" { 2 } else { 1 };
    assert_eq!(left.len(), expected, "{left:?}");
    stage::export::import_posture(&out).expect("the last export imports");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_glb_export_killed_at_any_moment_leaves_a_whole_file() {
    kill_test("--glb", "pose.glb", 7);
}

#[test]
fn a_gltf_export_killed_at_any_moment_leaves_a_whole_pair() {
    kill_test("--gltf", "pose.gltf", 11);
}
