//! Command-line interface: one subcommand per capability, JSON on stdout with `--json`,
//! messages on stderr, non-zero exit codes on errors.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use serde::Serialize;
use skeleton::body::build_body;
use skeleton::{Anthropometry, Model, Preset, Sex};

use crate::io::write_atomic;

/// mannequin: predict human postures and motions by optimization.
#[derive(Debug, Parser)]
#[command(name = "mannequin", version, about, long_about = None)]
struct Cli {
    /// Open the app on this scene file (the `solve` format, e.g. assets/scenes/*.json, plus
    /// the app's camera, props, display and solver settings) instead of the default scene.
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Use this OBJ human mesh as the avatar, bound to the skeleton automatically (e.g.
    /// data/mesh/makehuman_base.obj).
    #[arg(long, value_name = "FILE.obj")]
    avatar: Option<PathBuf>,
    /// Open the app with this OpenSim model in its OpenSim tab (e.g. data/opensim/arm26.osim).
    #[arg(long, value_name = "FILE.osim")]
    osim: Option<PathBuf>,
    /// A coordinates file for that model (.mot or .sto, e.g.
    /// data/opensim/arm26_InverseKinematics.mot).
    #[arg(long, value_name = "FILE.mot", requires = "osim")]
    osim_coordinates: Option<PathBuf>,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print a summary of the human model built for an anthropometry.
    Model {
        #[command(flatten)]
        body: BodyArgs,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Predict the posture of a scene (targets, objectives, obstacles, loads) and print the
    /// solve report, the posture and its static joint torques.
    Solve {
        /// Scene file (JSON; see assets/scenes/).
        scene: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Save the posture (angles by DOF name) to this file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Report the static torques of the body hanging from its pelvis instead of standing
        /// on its pinned feet.
        #[arg(long)]
        hanging: bool,
    },
    /// Predict a motion by minimising metabolic energy (founding paper, dynamic motion
    /// prediction) and print the report; progress goes to stderr.
    Motion {
        /// Motion scene file (JSON; see assets/scenes/lift-9kg.json).
        scene: PathBuf,
        /// Save the torque profiles (time and one column per joint, N m) as CSV.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Save a plot of the torque profiles (three panels, like the paper's Fig. 9) as PNG.
        #[arg(long)]
        png: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// No progress lines on stderr.
        #[arg(long)]
        quiet: bool,
        /// Save the motion as a glTF animation of the skinned avatar (.glb).
        #[arg(long)]
        glb: Option<PathBuf>,
        /// Save the motion as BVH (motion capture).
        #[arg(long)]
        bvh: Option<PathBuf>,
        /// The skeleton of the --glb and --bvh files: `segment` (one bone per body segment,
        /// conventional names, world-aligned rest pose: what animation tools retarget) or
        /// `dof` (one bone per DOF, named by it: the model's own frames in the glTF, a
        /// world-aligned rest pose in the BVH).
        #[arg(long, default_value = "segment", value_parser = parse_rig)]
        rig: stage::export::Rig,
    },
    /// Solve a scene's posture and export it as glTF (.glb, or .gltf + .bin) or BVH.
    #[command(group(clap::ArgGroup::new("format").required(true).args(["glb", "gltf", "bvh"])))]
    Export {
        /// Scene file (JSON; see assets/scenes/).
        scene: PathBuf,
        /// Binary glTF output.
        #[arg(long)]
        glb: Option<PathBuf>,
        /// JSON glTF output (its .bin is written beside it).
        #[arg(long)]
        gltf: Option<PathBuf>,
        /// BVH output.
        #[arg(long)]
        bvh: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Export the scene's initial posture instead of solving it first.
        #[arg(long)]
        no_solve: bool,
        /// The skeleton of the file: `segment` (one bone per body segment, conventional names,
        /// world-aligned rest pose: what animation tools retarget) or `dof` (one bone per DOF,
        /// named by it: the model's own frames in the glTF, a world-aligned rest pose in the
        /// BVH).
        #[arg(long, default_value = "segment", value_parser = parse_rig)]
        rig: stage::export::Rig,
    },
    /// Solve every scene for every anthropometry preset in parallel; one CSV row per case.
    Batch {
        /// Scene files (JSON).
        #[arg(long, num_args = 1.., required = true)]
        scenes: Vec<PathBuf>,
        /// Presets, comma-separated (P5F, P50F, P95F, P5M, P50M, P95M).
        #[arg(long, num_args = 1.., default_value = "P5F,P50M,P95M")]
        presets: Vec<String>,
        /// Output CSV.
        #[arg(long)]
        csv: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// No progress on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// A population study: a scene solved for bodies sampled from ANSUR II at every point
    /// of a design grid; one CSV row per case, the accommodated share per design point
    /// (`docs/study.md`).
    Study {
        /// The study spec (JSON).
        spec: PathBuf,
        /// Output CSV: one row per case.
        #[arg(long)]
        csv: PathBuf,
        /// Also write the accommodation plot (PNG) against the first design variable.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
        /// Print the accommodation as JSON instead of text.
        #[arg(long)]
        json: bool,
        /// No progress on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// Muscle activations by static optimization (founding paper, equation (4)).
    Muscle {
        /// Solve the founding paper's worked example (ten elbow and forearm muscles, wrist
        /// 1 N m, elbow 10 N m).
        #[arg(long)]
        paper_example: bool,
        /// A scene whose solved posture's static torques to distribute over the muscles
        /// (`assets/scenes/*.json`), or with `--motion` a motion scene
        /// (`assets/scenes/lift-9kg.json`) whose torques to distribute frame by frame.
        scene: Option<PathBuf>,
        /// The scene is a motion scene: predict the motion, then the activations per frame.
        #[arg(long)]
        motion: bool,
        /// With --motion: write the activations (and the residuals per joint) of every frame
        /// to this CSV file.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// An OpenSim model (`.osim`): static optimization over the motion of
        /// `--coordinates`, as OpenSim's StaticOptimization analysis runs it.
        #[arg(long, requires = "coordinates")]
        osim: Option<PathBuf>,
        /// With --osim: the coordinates over time (`.mot` or `.sto`).
        #[arg(long, requires = "osim")]
        coordinates: Option<PathBuf>,
        /// With --osim: first time analysed (s).
        #[arg(long, default_value_t = f64::NEG_INFINITY, allow_negative_numbers = true)]
        from: f64,
        /// With --osim: last time analysed (s).
        #[arg(long, default_value_t = f64::INFINITY, allow_negative_numbers = true)]
        to: f64,
        /// Scale each muscle's force by its force-length-velocity capacity (OpenSim's
        /// use_muscle_physiology): with --osim the model's muscles; with a scene or a motion,
        /// the shipped muscles as Millard (2012) units at their path lengths (and, in a
        /// motion, their lengthening speeds).
        #[arg(long)]
        physiology: bool,
        /// With --osim: low-pass filter the coordinates at this cut-off (Hz) first, as
        /// OpenSim's analyze tool does with lowpass_cutoff_frequency_for_coordinates.
        #[arg(long)]
        lowpass: Option<f64>,
        /// With --osim: read Thelen2003Muscle elements as Thelen2003Muscle_Deprecated (the
        /// class OpenSim 4.6 runs older models such as arm26 with).
        #[arg(long)]
        thelen_deprecated: bool,
        /// With --osim: write PREFIX_StaticOptimization_activation.sto, _force.sto and
        /// PREFIX_InverseDynamics.sto.
        #[arg(long)]
        sto: Option<PathBuf>,
    },
    /// Grasp study of a scene's `"grasp"` section (e.g. assets/scenes/joystick.json): each
    /// listed body's hand grasps the object; per body the status, fingertip contact
    /// residuals, joint angles and discomfort.
    Grasp {
        /// Scene file with a "grasp" section.
        scene: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Override the handle's diameter (mm).
        #[arg(long, allow_negative_numbers = true)]
        diameter_mm: Option<f64>,
    },
    /// Muscle stress by NURBS finite elements: passive and active force-extension curves of
    /// a fusiform muscle solid (founding paper, Fig. 18).
    Stress {
        /// Muscle: biceps_long, biceps_short, brachialis or triceps_long.
        #[arg(long)]
        muscle: String,
        /// Activation of the active curve, in [0, 1].
        #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
        activation: f64,
        /// Stretches L/L0 as FROM:TO:STEPS (STEPS values from FROM to TO inclusive).
        #[arg(long, default_value = "0.8:1.3:11")]
        stretch: String,
        /// Knot spans of the NURBS solid, CROSSxAXIAL.
        #[arg(long, default_value = "1x8")]
        mesh: String,
        /// Gauss points per element: `full` (3x3x3) or `reduced` (2x2x2, a third of the
        /// cost; needs at least 2 cross spans).
        #[arg(long, default_value = "full")]
        quadrature: String,
        /// Volumetric (incompressibility) term: `mean-dilatation` (the element's mean
        /// volume) or `pointwise` (a penalty at every Gauss point, which keeps `det F` near
        /// 1 everywhere; solved from a fibre-bundle prediction; for fine meshes with
        /// `--quadrature reduced`: with one span across it locks).
        #[arg(long, default_value = "mean-dilatation")]
        volumetric: String,
        /// Save the curves as CSV.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Save a plot of the curves as PNG.
        #[arg(long)]
        png: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Standard workloads to time on this machine.
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
    /// Render a scene offscreen to a PNG (same renderer as the app; no window needed).
    #[cfg(feature = "gui")]
    Render {
        /// Scene file (JSON; see docs/scene-format.md).
        #[arg(
            required_unless_present = "default_scene",
            conflicts_with = "default_scene"
        )]
        scene: Option<PathBuf>,
        /// Render the built-in default scene instead of a file.
        #[arg(long)]
        default_scene: bool,
        /// Output PNG file.
        #[arg(long)]
        png: PathBuf,
        /// Image width in pixels.
        #[arg(long, default_value_t = 1280)]
        width: u32,
        /// Image height in pixels.
        #[arg(long, default_value_t = 720)]
        height: u32,
        /// Draw this OBJ human mesh as the avatar, bound to the skeleton.
        #[arg(long, value_name = "FILE.obj")]
        avatar: Option<PathBuf>,
        /// Draw the scene's initial posture instead of solving it first.
        #[arg(long)]
        unsolved: bool,
        /// Print the posture drawn and its static torques as JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Ergonomic assessment of a scene's posture: RULA with its sub-scores, L4/L5
    /// compression and shear against the NIOSH limits, joint torques as a percentage of
    /// strength, and the NIOSH lifting equation when the scene has a `lift` block.
    Ergo {
        /// Scene file (JSON; the `solve` format plus optional `lift` and `ergonomics` blocks).
        scene: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Assess the scene's initial posture instead of the solved one.
        #[arg(long)]
        no_solve: bool,
    },
    /// Reach envelope of one hand (posture solves along rays from the shoulder), as OBJ and
    /// JSON (vertices, triangles, radii).
    ReachEnvelope {
        #[command(flatten)]
        body: BodyArgs,
        /// Which hand: left or right.
        #[arg(long, default_value = "right")]
        hand: String,
        /// Seated: pelvis fixed on a seat (the default).
        #[arg(long, conflicts_with = "standing")]
        seated: bool,
        /// Standing: feet pinned flat.
        #[arg(long)]
        standing: bool,
        /// Latitude rings of ray directions.
        #[arg(long, default_value_t = 7)]
        rings: usize,
        /// Ray directions per ring.
        #[arg(long, default_value_t = 16)]
        segments: usize,
        /// Write the surface as OBJ.
        #[arg(long)]
        obj: Option<PathBuf>,
        /// Print the envelope as JSON.
        #[arg(long)]
        json: bool,
        /// Honour the obstacles of this scene file (a seat, a table), in the frame of the
        /// stance's starting posture: the body stays out of them and no target inside one is
        /// reached.
        #[arg(long)]
        obstacles_from: Option<PathBuf>,
        /// Height of the floor (m): no target below it is reached.
        #[arg(long, allow_hyphen_values = true)]
        floor_z: Option<f64>,
    },
    /// Export the human model as URDF (one link per segment, one joint per DOF).
    ExportUrdf {
        #[command(flatten)]
        body: BodyArgs,
        /// Output file.
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Debug, Subcommand)]
enum BenchCommand {
    /// The standard IK drag: right hand moved 1 m in 1 cm steps, left hand, left foot pinned,
    /// look-at target, vision and self-collision on; per-frame solve times.
    Ik {
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Per-frame time budget in microseconds.
        #[arg(long, default_value_t = 1000)]
        budget_us: u64,
    },
    /// Export a posture NLP with our cold solution for bench/compare_nlp.py: the synthetic
    /// cold benchmark (default), the problem a scene compiles to (--scene), or random scenes
    /// of the shipped kinds (--random N --out-dir DIR).
    ExportNlp {
        /// Output file (JSON); with --scene or for the benchmark.
        #[arg(long, required_unless_present = "random", conflicts_with = "random")]
        out: Option<PathBuf>,
        /// Export the problem this scene compiles to, solved from its initial posture.
        #[arg(long, conflicts_with_all = ["random", "spread"])]
        scene: Option<PathBuf>,
        /// Write this many random scenes' problems (P0001.json, ...) to --out-dir.
        #[arg(long, requires = "out_dir")]
        random: Option<usize>,
        /// Folder of the random scenes' problem files.
        #[arg(long, requires = "random")]
        out_dir: Option<PathBuf>,
        /// Timed solves (the median is exported).
        #[arg(long, default_value_t = 21)]
        runs: usize,
        /// Seed of the benchmark's target posture, or of the random scenes.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// How far the benchmark's target posture is from neutral: each DOF moves by up to
        /// this fraction of its range.
        #[arg(long, allow_negative_numbers = true)]
        spread: Option<f64>,
    },
}

/// Which body to build: a percentile preset, or a custom stature, mass and sex.
#[derive(Debug, Args)]
struct BodyArgs {
    /// Percentile preset: P5F, P50F, P95F, P5M, P50M (default), P95M.
    #[arg(long, conflicts_with_all = ["stature", "mass", "sex"])]
    preset: Option<String>,
    /// Stature in metres (custom body; needs --mass and --sex).
    #[arg(long, requires_all = ["mass", "sex"], allow_negative_numbers = true)]
    stature: Option<f64>,
    /// Body mass in kilograms (custom body).
    #[arg(long, requires_all = ["stature", "sex"], allow_negative_numbers = true)]
    mass: Option<f64>,
    /// Sex, F or M (custom body).
    #[arg(long, requires_all = ["stature", "mass"])]
    sex: Option<String>,
    /// Hand length in metres (wrist crease to tip of the middle finger); default scales the
    /// 50th-percentile hand with stature.
    #[arg(long, allow_negative_numbers = true)]
    hand_length: Option<f64>,
    /// Hand breadth in metres (metacarpale II to V).
    #[arg(long, allow_negative_numbers = true)]
    hand_breadth: Option<f64>,
}

impl BodyArgs {
    fn anthropometry(&self) -> Result<Anthropometry> {
        let mut a = match (&self.preset, self.stature, self.mass, &self.sex) {
            (Some(p), ..) => Preset::from_name(p)?.anthropometry(),
            (None, Some(s), Some(m), Some(sex)) => {
                let sex: Sex = sex.parse()?;
                Anthropometry::custom(s, m, sex)?
            }
            (None, None, None, None) => Preset::P50M.anthropometry(),
            _ => bail!("a custom body needs --stature, --mass and --sex"),
        };
        if let Some(hl) = self.hand_length {
            a.hand_length_m = hl;
        }
        if let Some(hb) = self.hand_breadth {
            a.hand_breadth_m = hb;
        }
        a.validate()?;
        Ok(a)
    }

    fn model(&self) -> Result<Model> {
        let a = self.anthropometry()?;
        Ok(build_body(&a)?)
    }
}

#[derive(Debug, Serialize)]
struct ModelSummary {
    dof: usize,
    hand_dof: usize,
    segments: usize,
    points: usize,
    spheres: usize,
    collision_pairs: usize,
    total_mass_kg: f64,
    stature_m: f64,
    anthropometry: Option<Anthropometry>,
    dof_names: Vec<String>,
}

/// `--rig segment|dof`.
fn parse_rig(s: &str) -> Result<stage::export::Rig, String> {
    s.parse()
        .map_err(|e: stage::export::ExportError| e.to_string())
}

fn summary(m: &Model) -> ModelSummary {
    ModelSummary {
        dof: m.nv(),
        hand_dof: m.hand_dof_count(),
        segments: m.segments.len(),
        points: m.points.len(),
        spheres: m.spheres.len(),
        collision_pairs: m.collision_pairs.len(),
        total_mass_kg: m.total_mass_kg(),
        stature_m: m.stature_m,
        anthropometry: m.anthropometry.clone(),
        dof_names: m.dof_names.clone(),
    }
}

/// Runs the CLI; returns the process exit code.
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn dispatch(cli: Cli) -> Result<()> {
    if cli.avatar.is_some() && cli.command.is_some() {
        bail!("--avatar before a subcommand opens the app; `render` takes its own --avatar");
    }
    if cli.scene.is_some() && cli.command.is_some() {
        bail!("--scene opens the app; subcommands take their scene file as an argument");
    }
    if cli.osim.is_some() && cli.command.is_some() {
        bail!("--osim opens the app; `muscle` takes its own --osim");
    }
    match cli.command {
        #[cfg(feature = "gui")]
        None => {
            let mut options = viewer::AppOptions::from_env()?;
            if let Some(path) = cli.scene {
                options = options.with_scene_file(path);
            }
            if let Some(path) = cli.avatar {
                stage::obj_avatar::load_obj_human(&path)?;
                options.avatar = Some(path);
            }
            if let Some(path) = cli.osim {
                stage::opensim_pose::OsimPose::open(&path)?;
                options.osim = Some(path);
            }
            options.osim_coordinates = cli.osim_coordinates;
            for m in &options.messages {
                eprintln!("mannequin: {m}");
            }
            Ok(viewer::run_app(options)?)
        }
        #[cfg(not(feature = "gui"))]
        None => bail!(
            "this mannequin was built without the app (cargo feature `gui`); give a subcommand \
             (mannequin --help)"
        ),
        #[cfg(feature = "gui")]
        Some(Command::Render {
            scene,
            default_scene,
            png,
            width,
            height,
            unsolved,
            avatar,
            json,
        }) => {
            crate::io::check_outputs(&[Some(&png)])?;
            let scene = match (scene, default_scene) {
                (Some(path), false) => crate::solve_cmd::read_scene(&path)?,
                (None, true) => stage::Scene::default_scene(),
                _ => bail!("give a scene file or --default-scene"),
            };
            let out = match avatar {
                Some(a) => viewer::headless::render_scene_png_with_avatar(
                    &scene, &a, width, height, !unsolved,
                )?,
                None => viewer::headless::render_scene_png_posed(&scene, width, height, !unsolved)?,
            };
            if let Some(s) = &out.solve {
                eprintln!(
                    "posture solved: {} ({} iterations, {:.1} ms, largest target residual {:.2} mm)",
                    s.status.label(),
                    s.iterations,
                    s.secs * 1e3,
                    s.max_target_residual_m() * 1e3
                );
            }
            write_atomic(&png, &out.png).with_context(|| format!("writing {}", png.display()))?;
            eprintln!(
                "wrote {} ({width}x{height}, adapter: {})",
                png.display(),
                out.adapter
            );
            if json {
                let report = serde_json::json!({
                    "png": png.display().to_string(),
                    "adapter": out.adapter,
                    "solve_status": out.solve.map(|s| s.status.label()),
                    "posture": out.posture,
                    "static_torques": out.static_torques,
                });
                outln!("{}", serde_json::to_string_pretty(&report)?);
            }
            Ok(())
        }
        Some(Command::Model { body, json }) => {
            let m = body.model()?;
            let s = summary(&m);
            if json {
                outln!("{}", serde_json::to_string_pretty(&s)?);
            } else {
                outln!("DOF:             {} ({} in the hands)", s.dof, s.hand_dof);
                outln!("segments:        {}", s.segments);
                outln!("body points:     {}", s.points);
                outln!(
                    "spheres:         {} ({} collision pairs)",
                    s.spheres,
                    s.collision_pairs
                );
                outln!("total mass:      {:.2} kg", s.total_mass_kg);
                outln!("stature:         {:.3} m", s.stature_m);
            }
            Ok(())
        }
        Some(Command::Muscle {
            osim: Some(model),
            coordinates: Some(coordinates),
            from,
            to,
            physiology,
            lowpass,
            thelen_deprecated,
            sto,
            json,
            ..
        }) => crate::muscle_cmd::osim_run(
            &stage::opensim::StaticOptimizationJob {
                model,
                coordinates,
                from,
                to,
                physiology,
                lowpass_hz: lowpass,
                thelen_as_deprecated: thelen_deprecated,
            },
            sto.as_deref(),
            json,
        ),
        Some(Command::Muscle {
            paper_example,
            scene,
            motion,
            csv,
            json,
            physiology,
            ..
        }) => crate::muscle_cmd::run(
            paper_example,
            scene.as_deref(),
            motion,
            csv.as_deref(),
            json,
            physiology,
        ),
        Some(Command::Motion {
            scene,
            csv,
            png,
            json,
            quiet,
            glb,
            bvh,
            rig,
        }) => crate::motion_cmd::run(
            &scene,
            csv.as_deref(),
            png.as_deref(),
            json,
            quiet,
            (glb.as_deref(), bvh.as_deref(), rig),
        ),
        Some(Command::Export {
            scene,
            glb,
            gltf,
            bvh,
            json,
            no_solve,
            rig,
        }) => crate::export_cmd::run(
            &scene,
            crate::export_cmd::Outputs {
                glb: glb.as_deref(),
                gltf: gltf.as_deref(),
                bvh: bvh.as_deref(),
                rig,
            },
            json,
            no_solve,
        ),
        Some(Command::Batch {
            scenes,
            presets,
            csv,
            json,
            quiet,
        }) => crate::batch_cmd::run(&scenes, &presets, &csv, json, quiet),
        Some(Command::Study {
            spec,
            csv,
            plot,
            threads,
            json,
            quiet,
        }) => crate::study_cmd::run(&spec, &csv, plot.as_deref(), threads, json, quiet),
        Some(Command::Stress {
            muscle,
            activation,
            stretch,
            mesh,
            quadrature,
            volumetric,
            csv,
            png,
            json,
        }) => crate::stress_cmd::run(
            &muscle,
            activation,
            &stretch,
            &mesh,
            &quadrature,
            &volumetric,
            csv.as_deref(),
            png.as_deref(),
            json,
        ),
        Some(Command::Solve {
            scene,
            json,
            out,
            hanging,
        }) => crate::solve_cmd::run(&scene, json, out.as_deref(), hanging),
        Some(Command::Grasp {
            scene,
            json,
            diameter_mm,
        }) => crate::grasp_cmd::run(&scene, json, diameter_mm),
        Some(Command::Bench {
            what: BenchCommand::Ik { json, budget_us },
        }) => crate::bench_cmd::run_ik(json, budget_us),
        Some(Command::Bench {
            what:
                BenchCommand::ExportNlp {
                    out,
                    scene,
                    random,
                    out_dir,
                    runs,
                    seed,
                    spread,
                },
        }) => match (scene, random, out_dir, out) {
            (_, Some(count), Some(dir), _) => {
                crate::nlp_export::run_random(count, seed, &dir, runs)
            }
            (Some(scene), _, _, Some(out)) => crate::nlp_export::run_scene(&scene, &out, runs),
            (None, _, _, Some(out)) => {
                crate::nlp_export::run_synthetic(&out, runs, seed, spread.unwrap_or(0.15))
            }
            _ => bail!("give --out, or --random N with --out-dir DIR"),
        },
        Some(Command::Ergo {
            scene,
            json,
            no_solve,
        }) => crate::ergo_cmd::run(&scene, json, no_solve),
        Some(Command::ReachEnvelope {
            body,
            hand,
            seated: _,
            standing,
            rings,
            segments,
            obj,
            json,
            obstacles_from,
            floor_z,
        }) => crate::ergo_cmd::run_reach(
            body.model()?,
            &crate::ergo_cmd::ReachArgs {
                hand,
                standing,
                rings,
                segments,
                obstacles_from,
                floor_z,
            },
            obj.as_deref(),
            json,
        ),
        Some(Command::ExportUrdf { body, out }) => {
            crate::io::check_outputs(&[Some(&out)])?;
            let m = body.model()?;
            let name = m
                .anthropometry
                .as_ref()
                .map(|a| format!("mannequin_{:.0}cm_{:.0}kg", a.stature_m * 100.0, a.mass_kg))
                .unwrap_or_else(|| "mannequin".into());
            let xml = skeleton::urdf::to_urdf(&m, &name);
            write_atomic(&out, xml.as_bytes())
                .with_context(|| format!("exporting URDF to {}", out.display()))?;
            eprintln!(
                "wrote {} ({} joints, {} links)",
                out.display(),
                m.nv() + m.points.len(),
                m.nv() + m.points.len() + 1
            );
            Ok(())
        }
    }
}
