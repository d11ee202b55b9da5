//! `mannequin ergo` and `mannequin reach-envelope`: ergonomic assessments of a scene's posture
//! (RULA, L4/L5 compression and shear, strength percentages, the NIOSH lifting equation) and
//! reach envelopes.
//!
//! A scene file may carry two optional blocks besides the `solve` format (kept by the scene
//! reader, read by `ergo` and the app's panel):
//! - `"ergonomics": { "rula": { ... } }`: [`ergonomics::RulaOptions`] (muscle use, static
//!   load, supported arms and legs, thresholds);
//! - `"lift": { "load_kg", "origin", "destination", "frequency_per_min", "duration",
//!   "coupling", "control_at_destination", "rounding" }`: a lift task (`rounding`: `"exact"`,
//!   the default, or `"worksheet"`, the manual's two-decimal multipliers); `origin` and `destination` are
//!   either `{ "h": cm, "v": cm, "asymmetry_deg": deg }` or the string `"posture"` (measured
//!   on the assessed posture: hands' midpoint relative to the ankles' midpoint).

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use ergonomics::Side;
use ergonomics::reach::{
    ReachEnvelope, ReachOptions, ReachProblem, Stance, reach_envelope, stance_anchor, translated,
};
use skeleton::Model;

use crate::io::write_atomic;

pub use stage::report::ErgoOutput;

/// Assesses a scene file: its session's analyses of the solved (or, with `no_solve`, the
/// initial) posture, the body standing on its pinned feet ([`stage::report::ergonomics_report`]).
pub fn assess(path: &Path, no_solve: bool) -> Result<ErgoOutput> {
    let scene = crate::solve_cmd::read_scene(path)?;
    let mut session = crate::solve_cmd::session(&scene, path)?;
    let solved = if no_solve {
        None
    } else {
        Some(
            session
                .solve_cold()
                .with_context(|| format!("solving scene {}", path.display()))?,
        )
    };
    stage::report::ergonomics_report(&session, solved.as_ref())
        .with_context(|| format!("in scene {}", path.display()))
}

/// Runs `mannequin ergo`.
pub fn run(path: &Path, json: bool, no_solve: bool) -> Result<()> {
    let out = assess(path, no_solve)?;
    if json {
        outln!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    let r = &out.assessment.rula;
    outln!(
        "RULA grand score {} (action level {}); right {}, left {}",
        r.grand,
        r.action_level,
        r.right.scores.grand,
        r.left.scores.grand
    );
    for s in [&r.right, &r.left] {
        let c = &s.scores;
        outln!(
            "  {:?}: upper arm {}, lower arm {}, wrist {}, twist {}, A {}; neck {}, trunk {}, legs {}, B {}; muscle {}, force {}; C {}, D {}",
            s.side,
            c.upper_arm,
            c.lower_arm,
            c.wrist,
            c.wrist_twist,
            c.posture_a,
            c.neck,
            c.trunk,
            c.legs,
            c.posture_b,
            c.muscle_use,
            c.force_load,
            c.score_c,
            c.score_d
        );
    }
    let l = &out.assessment.lumbar;
    outln!(
        "L4/L5 compression {:.0} N, shear {:.0} N ({:?}; action limit {:.0} N, maximum permissible {:.0} N)",
        l.compression_n,
        l.shear_n,
        l.zone,
        l.action_limit_n,
        l.maximum_permissible_limit_n
    );
    if let Some(b) = &out.assessment.balance {
        outln!(
            "balance: {} (centre of pressure {:.0} mm {} the supports, {} pulling)",
            if b.stands { "stands" } else { "does not stand" },
            b.margin_m.abs() * 1000.0,
            if b.margin_m < 0.0 {
                "outside"
            } else {
                "inside"
            },
            b.pulling_supports
        );
    }
    if let Some(j) = &out.assessment.limiting_joint {
        outln!(
            "limiting joint: {} {} {:.1} N m = {:.0}% of {:.0} N m",
            j.joint,
            j.direction,
            j.torque_nm,
            j.percent.unwrap_or(0.0),
            j.strength_nm.unwrap_or(0.0)
        );
    }
    if let Some(lift) = &out.lift {
        let o = &lift.result.origin;
        outln!(
            "NIOSH: RWL {:.1} kg, LI {:.2} (origin HM {:.2} VM {:.2} DM {:.2} AM {:.2} FM {:.2} CM {:.2})",
            lift.result.rwl,
            lift.result.li,
            o.hm,
            o.vm,
            o.dm,
            o.am,
            o.fm,
            o.cm
        );
    }
    Ok(())
}

/// The envelope settings of `mannequin reach-envelope`.
#[derive(Debug, Clone)]
pub struct ReachArgs {
    /// "left" or "right".
    pub hand: String,
    /// Standing (else seated).
    pub standing: bool,
    /// Latitude rings.
    pub rings: usize,
    /// Directions per ring.
    pub segments: usize,
    /// A scene file whose obstacles the envelope honours.
    pub obstacles_from: Option<std::path::PathBuf>,
    /// Floor height (m).
    pub floor_z: Option<f64>,
}

/// The colliding shapes of a scene file and where the stance's support ([`stance_anchor`])
/// lies on the scene's avatar in its initial posture.
fn scene_obstacles(
    path: &Path,
    stance: Stance,
) -> Result<(Vec<optim::geometry::Obstacle>, glam::DVec3)> {
    let scene = crate::solve_cmd::read_scene(path)?;
    let session = crate::solve_cmd::session(&scene, path)?;
    let anchor = stance_anchor(&session.model, &session.data, stance)?;
    Ok((scene.obstacles(), anchor))
}

/// Runs `mannequin reach-envelope`.
pub fn run_reach(model: Model, args: &ReachArgs, obj: Option<&Path>, json: bool) -> Result<()> {
    crate::io::check_outputs(&[obj])?;
    let hand = match args.hand.as_str() {
        "right" | "r" => Side::Right,
        "left" | "l" => Side::Left,
        h => bail!("--hand is left or right, not {h}"),
    };
    if args.floor_z.is_some_and(|z| !z.is_finite()) {
        bail!("--floor-z must be a finite height in metres");
    }
    let stance = if args.standing {
        Stance::Standing
    } else {
        Stance::Seated
    };
    let model = Arc::new(model);
    let mut options = ReachOptions {
        hand,
        stance,
        rings: args.rings,
        segments: args.segments,
        floor_z_m: args.floor_z,
        ..ReachOptions::default()
    };
    // A scene's obstacles and floor are placed relative to its avatar: moved into the
    // stance's frame by the offset of the avatar's support from the stance's (as the app
    // does), and the envelope moved back onto the avatar.
    let mut back = glam::DVec3::ZERO;
    if let Some(p) = &args.obstacles_from {
        let (obstacles, anchor) = scene_obstacles(p, stance)?;
        let start = ReachProblem::new(model.clone(), options.clone())?.anchor;
        let by = start - anchor;
        options.obstacles = obstacles.iter().map(|o| translated(o, by)).collect();
        options.floor_z_m = args.floor_z.map(|z| z + by.z);
        back = -by;
    }
    let env: ReachEnvelope = reach_envelope(model, options)?.translated(back);
    if let Some(path) = obj {
        write_atomic(path, env.to_obj().as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!(
            "wrote {} ({} vertices, {} triangles)",
            path.display(),
            env.vertices_m.len(),
            env.triangles.len()
        );
    }
    if json {
        outln!("{}", serde_json::to_string_pretty(&env)?);
    } else {
        let max = env.radii_m.iter().cloned().fold(0.0, f64::max);
        let min = env.radii_m.iter().cloned().fold(f64::INFINITY, f64::min);
        outln!(
            "{:?} hand, {:?}: {} rays, radius {:.3}..{:.3} m from the shoulder, {} solves, {} \
             obstacles, floor {}",
            env.hand,
            env.stance,
            env.radii_m.len(),
            min,
            max,
            env.solves,
            env.obstacles,
            env.floor_z_m
                .map_or_else(|| "none".to_owned(), |z| format!("at {z:.3} m"))
        );
    }
    Ok(())
}
