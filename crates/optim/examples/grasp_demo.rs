//! Grasps a cylinder of a given diameter with the 5th-percentile female and 95th-percentile
//! male right hands and prints each digit's residuals:
//! `cargo run -p optim --release --example grasp_demo -- 40 power`.

use optim::geometry::Obstacle;
use optim::grasp::{GraspKind, GraspSpec, handle_across_palm, solve_grasp};
use skeleton::Preset;
use skeleton::body::build_body;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let diameter_mm: f64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(40.0);
    let kind = match args.get(2).map(String::as_str) {
        Some("pinch") => GraspKind::Pinch,
        Some("tripod") => GraspKind::Tripod,
        _ => GraspKind::Power,
    };
    for preset in [Preset::P5F, Preset::P95M] {
        let Ok(model) = build_body(&preset.anthropometry()) else {
            eprintln!("cannot build {}", preset.name());
            continue;
        };
        let object = match kind {
            GraspKind::Power => {
                handle_across_palm(optim::grasp::Side::Right, diameter_mm / 1000.0, 0.12, 0.02)
            }
            _ => Obstacle::Sphere {
                center: glam::DVec3::new(0.0, 0.09, 0.035),
                radius: diameter_mm / 2000.0,
            },
        };
        let spec = GraspSpec {
            kind,
            object,
            ..GraspSpec::default()
        };
        let Ok(q0) = optim::grasp::open_hand(&model, spec.side, &model.zero_posture()) else {
            continue;
        };
        match solve_grasp(&model, &spec, &q0) {
            Ok(r) => {
                println!(
                    "{} {:?} solver {} in {} iterations, {:.2} ms; clearance {:.2} mm; palm gap {:.2} mm; discomfort {:.4}",
                    preset.name(),
                    r.status,
                    r.solver_status,
                    r.iterations,
                    r.solve_secs * 1e3,
                    r.min_clearance_m * 1e3,
                    r.palm_gap_m * 1e3,
                    r.discomfort
                );
                for d in &r.digits {
                    println!(
                        "  {:7} contact {} gap {:8.3} mm wrap {:6.1} deg closure residual {:.3} reached {}",
                        d.digit,
                        d.contact,
                        d.gap_m * 1e3,
                        d.wrap_deg,
                        d.closure_residual,
                        d.reached
                    );
                }
                for (n, a) in &r.angles_deg {
                    print!("{n}={a:.0} ");
                }
                println!();
            }
            Err(e) => eprintln!("{}: {e}", preset.name()),
        }
    }
}
