//! Population studies: a scene solved for many bodies at every point of a design grid, each
//! case one row of results, each design point the fraction of the population it accommodates.
//!
//! A study is a JSON spec (`docs/study.md`):
//!
//! ```json
//! {
//!   "scene": "workstation.json",
//!   "population": { "bodies": 100, "seed": 7, "sex": "both", "female_fraction": 0.5 },
//!   "design": [
//!     { "name": "table_height_m", "range": { "from": 0.65, "to": 0.85, "steps": 5 },
//!       "set": [ { "pointer": "/objects/0/center/2", "offset": -0.02 },
//!                { "pointer": "/targets/0/position/2", "offset": 0.05 } ] }
//!   ],
//!   "accommodation": { "max_strength_percent": 100, "require_balance": true }
//! }
//! ```
//!
//! - **Bodies** are drawn from the ANSUR II distributions of stature, mass, hand length and
//!   hand breadth with their correlations, per sex ([`ANSUR2`], from
//!   `data/ansur2_correlations.csv`): a multivariate normal, truncated at 3 standard deviations
//!   in every measure. Body `i` of a study depends only on the seed and `i` (a counter-based
//!   generator), so every design point sees the same bodies, and a study gives the same table
//!   however its cases are split between threads or machines.
//! - **Design variables** set numbers of the scene document, addressed by JSON pointers
//!   (RFC 6901) with `value * scale + offset`; the grid is the product of the variables.
//! - **Case `c`** is design point `c / bodies` with body `c % bodies`; [`Study::run_case`]
//!   solves it with the cold solve every face shares and never fails: a case that cannot be
//!   solved is a row with its status and the reason.

use std::path::{Path, PathBuf};

use optim::scene::BodySpec;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use skeleton::{Anthropometry, Sex};

use crate::StageError;
use crate::scene::Scene;
use crate::session::Session;

/// The most bodies a study samples (per design point).
pub const MAX_BODIES: usize = 1_000_000;
/// The most design points a study's grid may have.
pub const MAX_DESIGN_POINTS: usize = 100_000;
/// The most cases (bodies x design points) of one study.
pub const MAX_CASES: usize = 10_000_000;
/// The most design variables.
pub const MAX_VARIABLES: usize = 8;
/// The most values one design variable takes.
pub const MAX_VALUES: usize = 10_000;
/// The most numbers one design variable sets.
pub const MAX_POINTERS: usize = 64;
/// The largest study spec file (bytes).
pub const MAX_SPEC_BYTES: u64 = 1 << 20;
/// Bodies are truncated at this many standard deviations in every measure.
pub const TRUNCATION_SD: f64 = 3.0;

/// One measure of the ANSUR II table: mean and standard deviation (m or kg).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measure {
    /// Mean.
    pub mean: f64,
    /// Standard deviation (n - 1).
    pub sd: f64,
}

/// The distribution of one sex: stature (m), mass (kg), hand length (m), hand breadth (m) and
/// their Pearson correlations, in that order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distribution {
    /// Records the figures come from.
    pub n: usize,
    /// Stature, mass, hand length, hand breadth.
    pub measures: [Measure; 4],
    /// Correlation matrix (symmetric, unit diagonal).
    pub correlation: [[f64; 4]; 4],
}

/// ANSUR II (2012 U.S. Army Anthropometric Survey, public working databases, 4082 men and
/// 1986 women), unweighted means, standard deviations and correlations computed from the raw
/// records: `data/ansur2_correlations.csv` (a test checks these figures against it). Male first.
pub const ANSUR2: [Distribution; 2] = [
    Distribution {
        n: 4082,
        measures: [
            Measure {
                mean: 1.75621,
                sd: 0.068551,
            },
            Measure {
                mean: 85.52,
                sd: 14.221,
            },
            Measure {
                mean: 0.19328,
                sd: 0.009946,
            },
            Measure {
                mean: 0.08826,
                sd: 0.004388,
            },
        ],
        correlation: [
            [1.0, 0.4689, 0.6732, 0.4663],
            [0.4689, 1.0, 0.4235, 0.5371],
            [0.6732, 0.4235, 1.0, 0.5817],
            [0.4663, 0.5371, 0.5817, 1.0],
        ],
    },
    Distribution {
        n: 1986,
        measures: [
            Measure {
                mean: 1.62847,
                sd: 0.064200,
            },
            Measure {
                mean: 67.76,
                sd: 10.985,
            },
            Measure {
                mean: 0.18108,
                sd: 0.010056,
            },
            Measure {
                mean: 0.07815,
                sd: 0.003843,
            },
        ],
        correlation: [
            [1.0, 0.5335, 0.6462, 0.4725],
            [0.5335, 1.0, 0.4859, 0.4924],
            [0.6462, 0.4859, 1.0, 0.5697],
            [0.4725, 0.4924, 0.5697, 1.0],
        ],
    },
];

/// The distribution of `sex`.
pub fn distribution(sex: Sex) -> &'static Distribution {
    match sex {
        Sex::Male => &ANSUR2[0],
        Sex::Female => &ANSUR2[1],
    }
}

/// Which sexes a population holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SexMix {
    /// Men and women, in the proportion `female_fraction`.
    #[default]
    Both,
    /// Men only.
    Male,
    /// Women only.
    Female,
}

fn default_bodies() -> usize {
    100
}

fn default_female_fraction() -> f64 {
    0.5
}

/// The population a study samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PopulationSpec {
    /// Bodies per design point (1 to [`MAX_BODIES`]).
    #[serde(default = "default_bodies")]
    pub bodies: usize,
    /// The seed: the same seed gives the same bodies.
    #[serde(default)]
    pub seed: u64,
    /// Men, women or both.
    #[serde(default)]
    pub sex: SexMix,
    /// The share of women when both are sampled (0 to 1).
    #[serde(default = "default_female_fraction")]
    pub female_fraction: f64,
}

impl Default for PopulationSpec {
    fn default() -> Self {
        PopulationSpec {
            bodies: default_bodies(),
            seed: 0,
            sex: SexMix::Both,
            female_fraction: default_female_fraction(),
        }
    }
}

/// Evenly spaced values `from` to `to` (both included).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// How many values (1 gives `from` alone).
    pub steps: usize,
}

fn one() -> f64 {
    1.0
}

/// A number of the scene a design variable sets: `value * scale + offset`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setter {
    /// JSON pointer (RFC 6901) to a number of the scene document, e.g. `/objects/0/center/2`.
    pub pointer: String,
    /// Factor on the variable's value.
    #[serde(default = "one")]
    pub scale: f64,
    /// Added after scaling (m, rad, kg: the unit of the number set).
    #[serde(default)]
    pub offset: f64,
}

/// One design variable: its values, and the numbers of the scene it sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variable {
    /// Its name: a column of the results.
    pub name: String,
    /// The values, listed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub values: Vec<f64>,
    /// Or evenly spaced values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<Range>,
    /// The numbers it sets.
    pub set: Vec<Setter>,
}

impl Variable {
    /// The values the variable takes.
    pub fn values(&self) -> Vec<f64> {
        match self.range {
            Some(r) if r.steps <= 1 => vec![r.from],
            Some(r) => (0..r.steps)
                .map(|i| r.from + (r.to - r.from) * i as f64 / (r.steps - 1) as f64)
                .collect(),
            None => self.values.clone(),
        }
    }
}

fn default_max_strength() -> f64 {
    100.0
}

fn yes() -> bool {
    true
}

/// When a case counts as accommodated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Criteria {
    /// The posture solve must converge: every hard target reached, no obstacle entered.
    #[serde(default = "yes")]
    pub require_converged: bool,
    /// The body must stand on its supports (centre of pressure inside the base of support, no
    /// support pulling), where the scene has standing feet.
    #[serde(default = "yes")]
    pub require_balance: bool,
    /// The largest joint torque as a percentage of the population's strength (%).
    #[serde(default = "default_max_strength")]
    pub max_strength_percent: f64,
    /// The largest RULA grand score (1 to 7).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_rula: Option<u8>,
    /// The largest L4/L5 compression (N); NIOSH's action limit is 3400 N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_compression_n: Option<f64>,
}

impl Default for Criteria {
    fn default() -> Self {
        Criteria {
            require_converged: true,
            require_balance: true,
            max_strength_percent: default_max_strength(),
            max_rula: None,
            max_compression_n: None,
        }
    }
}

/// Where a study's scene comes from: a file (relative to the spec) or the document inline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SceneSource {
    /// A scene file.
    Path(PathBuf),
    /// The scene document itself.
    Inline(Box<Value>),
}

/// A study spec, as read from JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// The scene every case starts from.
    pub scene: SceneSource,
    /// The bodies.
    #[serde(default)]
    pub population: PopulationSpec,
    /// The design variables (none: one design point, the scene as it is).
    #[serde(default)]
    pub design: Vec<Variable>,
    /// When a case is accommodated.
    #[serde(default)]
    pub accommodation: Criteria,
}

fn invalid(msg: impl Into<String>) -> StageError {
    StageError::InvalidScene(format!("study: {}", msg.into()))
}

impl StudySpec {
    /// Parses a spec; a `scene` path is resolved against `base` (the spec's folder).
    pub fn from_json(text: &str, base: Option<&Path>) -> Result<StudySpec, StageError> {
        let origin = base.map(|b| b.join("study.json")).unwrap_or_default();
        let parse = |error| StageError::SceneParse {
            path: origin.clone(),
            error,
        };
        crate::json::check(text).map_err(parse)?;
        let mut spec: StudySpec = serde_json::from_str(text).map_err(parse)?;
        if let (SceneSource::Path(p), Some(base)) = (&mut spec.scene, base)
            && p.is_relative()
        {
            *p = base.join(&*p);
        }
        spec.check()?;
        Ok(spec)
    }

    /// Reads a spec file.
    pub fn load(path: &Path) -> Result<StudySpec, StageError> {
        let read = |error| StageError::SceneRead {
            path: path.to_owned(),
            error,
        };
        let len = std::fs::metadata(path).map_err(read)?.len();
        if len > MAX_SPEC_BYTES {
            return Err(invalid(format!(
                "{} is {len} bytes, more than the {MAX_SPEC_BYTES} a study spec may have",
                path.display()
            )));
        }
        let text = std::fs::read_to_string(path).map_err(read)?;
        StudySpec::from_json(&text, path.parent())
    }

    /// Checks every number and size.
    pub fn check(&self) -> Result<(), StageError> {
        let p = &self.population;
        if p.bodies == 0 || p.bodies > MAX_BODIES {
            return Err(invalid(format!(
                "population.bodies is {}, not 1 to {MAX_BODIES}",
                p.bodies
            )));
        }
        if !(0.0..=1.0).contains(&p.female_fraction) {
            return Err(invalid(format!(
                "population.female_fraction is {}, not 0 to 1",
                p.female_fraction
            )));
        }
        if self.design.len() > MAX_VARIABLES {
            return Err(invalid(format!(
                "{} design variables, more than {MAX_VARIABLES}",
                self.design.len()
            )));
        }
        let mut points = 1usize;
        for (i, v) in self.design.iter().enumerate() {
            let what = format!("design variable {i} ({:?})", v.name);
            if v.name.trim().is_empty() || v.name.len() > 64 {
                return Err(invalid(format!("{what}: a name of 1 to 64 characters")));
            }
            if self.design[..i].iter().any(|w| w.name == v.name) {
                return Err(invalid(format!("{what}: the name is used twice")));
            }
            match (v.range, v.values.is_empty()) {
                (Some(_), false) => {
                    return Err(invalid(format!("{what}: give values or a range, not both")));
                }
                (None, true) => return Err(invalid(format!("{what}: no values"))),
                (Some(r), true) => {
                    if r.steps == 0 || r.steps > MAX_VALUES {
                        return Err(invalid(format!(
                            "{what}: range.steps is {}, not 1 to {MAX_VALUES}",
                            r.steps
                        )));
                    }
                    if !(r.from.is_finite() && r.to.is_finite()) {
                        return Err(invalid(format!("{what}: a range end is not finite")));
                    }
                }
                (None, false) => {
                    if v.values.len() > MAX_VALUES {
                        return Err(invalid(format!(
                            "{what}: {} values, more than {MAX_VALUES}",
                            v.values.len()
                        )));
                    }
                    if v.values.iter().any(|x| !x.is_finite()) {
                        return Err(invalid(format!("{what}: a value is not finite")));
                    }
                }
            }
            if v.set.is_empty() || v.set.len() > MAX_POINTERS {
                return Err(invalid(format!(
                    "{what}: it must set 1 to {MAX_POINTERS} numbers of the scene"
                )));
            }
            for s in &v.set {
                if !(s.scale.is_finite() && s.offset.is_finite()) {
                    return Err(invalid(format!(
                        "{what}: the scale or offset of {} is not finite",
                        s.pointer
                    )));
                }
                if !s.pointer.starts_with('/') {
                    return Err(invalid(format!(
                        "{what}: {:?} is not a JSON pointer (it starts with '/')",
                        s.pointer
                    )));
                }
            }
            points = points.saturating_mul(v.values().len());
        }
        if points > MAX_DESIGN_POINTS {
            return Err(invalid(format!(
                "the design grid has {points} points, more than {MAX_DESIGN_POINTS}"
            )));
        }
        if points.saturating_mul(p.bodies) > MAX_CASES {
            return Err(invalid(format!(
                "{points} design points x {} bodies is more than {MAX_CASES} cases",
                p.bodies
            )));
        }
        let c = &self.accommodation;
        if !(c.max_strength_percent.is_finite() && c.max_strength_percent > 0.0) {
            return Err(invalid(
                "accommodation.max_strength_percent must be positive",
            ));
        }
        if let Some(r) = c.max_rula
            && !(1..=7).contains(&r)
        {
            return Err(invalid("accommodation.max_rula must be 1 to 7"));
        }
        if let Some(f) = c.max_compression_n
            && !(f.is_finite() && f > 0.0)
        {
            return Err(invalid("accommodation.max_compression_n must be positive"));
        }
        Ok(())
    }

    /// The spec with its scene inline (and the scene's OBJ objects still by path): what is
    /// sent to another process or machine.
    pub fn resolved(&self) -> Result<StudySpec, StageError> {
        let (doc, _) = self.scene_document()?;
        Ok(StudySpec {
            scene: SceneSource::Inline(Box::new(doc)),
            ..self.clone()
        })
    }

    /// The scene document and the folder its relative paths start from.
    fn scene_document(&self) -> Result<(Value, Option<PathBuf>), StageError> {
        match &self.scene {
            SceneSource::Inline(v) => Ok(((**v).clone(), None)),
            SceneSource::Path(p) => {
                // The scene reader checks the file; the document is read as JSON to be edited.
                Scene::load(p)?;
                let text = std::fs::read_to_string(p).map_err(|error| StageError::SceneRead {
                    path: p.clone(),
                    error,
                })?;
                let doc = serde_json::from_str(&text).map_err(|error| StageError::SceneParse {
                    path: p.clone(),
                    error,
                })?;
                Ok((doc, p.parent().map(Path::to_owned)))
            }
        }
    }
}

/// A counter-based generator: SplitMix64 (Steele, Lea & Flood 2014) on `seed` and a stream.
struct Stream(u64);

impl Stream {
    fn new(seed: u64, index: u64) -> Stream {
        let mut s = Stream(seed ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03));
        s.next_u64();
        s
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1).
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller).
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The lower Cholesky factor of a 4 x 4 correlation matrix.
fn cholesky(r: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let mut l = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                l[i][i] = (r[i][i] - s).max(0.0).sqrt();
            } else {
                l[i][j] = (r[i][j] - s) / l[j][j];
            }
        }
    }
    l
}

/// Body `index` of a population: its sex, then its four measures from the sex's correlated
/// normal distribution, truncated at [`TRUNCATION_SD`] (a draw outside is drawn again).
pub fn sample_body(population: &PopulationSpec, index: u64) -> Anthropometry {
    let mut s = Stream::new(population.seed, index);
    let sex = match population.sex {
        SexMix::Male => Sex::Male,
        SexMix::Female => Sex::Female,
        SexMix::Both => {
            if s.uniform() < population.female_fraction {
                Sex::Female
            } else {
                Sex::Male
            }
        }
    };
    let d = distribution(sex);
    let l = cholesky(&d.correlation);
    let mut x = [0.0; 4];
    // P(|x_i| > 3 for some i) is below 1 %: 64 draws all outside has probability < 1e-128.
    for _ in 0..64 {
        let z = [s.normal(), s.normal(), s.normal(), s.normal()];
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = (0..=i).map(|k| l[i][k] * z[k]).sum();
        }
        if x.iter().all(|v| v.abs() <= TRUNCATION_SD) {
            break;
        }
    }
    let x = x.map(|v| v.clamp(-TRUNCATION_SD, TRUNCATION_SD));
    let m = |i: usize| d.measures[i].mean + d.measures[i].sd * x[i];
    Anthropometry {
        stature_m: m(0),
        mass_kg: m(1),
        sex,
        hand_length_m: m(2),
        hand_breadth_m: m(3),
    }
}

/// One row of a study's results: the case, its body, and what its solved posture costs.
/// Every number is finite (a failed case's are 0, and its status says why).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseRow {
    /// The case (0 to cases - 1).
    pub case: usize,
    /// Its design point.
    pub design_point: usize,
    /// The design variables' values, in the spec's order.
    pub design: Vec<f64>,
    /// Its body in the population (the same body at every design point).
    pub body: usize,
    /// `female` or `male`.
    pub sex: &'static str,
    /// Stature (m).
    pub stature_m: f64,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Hand length (m).
    pub hand_length_m: f64,
    /// Hand breadth (m).
    pub hand_breadth_m: f64,
    /// Converged, Unreachable, MaxIterations, NumericalFailure, ... or `Error` (see `error`).
    pub status: String,
    /// Why the case could not be solved; empty when it was.
    pub error: String,
    /// SQP iterations.
    pub iterations: usize,
    /// Objective at the solution.
    pub objective: f64,
    /// Largest violation of a hard constraint (m, or m^2 for sphere pairs).
    pub max_violation: f64,
    /// Largest distance of a hot point from its target (m): the reach the body lacks.
    pub reach_residual_m: f64,
    /// Joint displacement at the solution.
    pub joint_displacement: f64,
    /// Discomfort at the solution.
    pub discomfort: f64,
    /// Potential energy above the neutral posture at the solution (J).
    pub delta_potential_energy_j: f64,
    /// RULA grand score (1 to 7; 0 when not assessed).
    pub rula_grand: u8,
    /// L4/L5 compression (N).
    pub l4l5_compression_n: f64,
    /// L4/L5 shear (N).
    pub l4l5_shear_n: f64,
    /// The largest joint torque as a percentage of the population's strength (%).
    pub max_strength_percent: f64,
    /// The joint with that percentage ("" when none has strength data).
    pub limiting_joint: String,
    /// Whether the scene has standing feet whose balance was checked.
    pub balance_checked: bool,
    /// Signed distance of the centre of pressure from the base of support's edge (m,
    /// positive inside; 0 when not checked).
    pub balance_margin_m: f64,
    /// The body stands on its supports (true when not checked).
    pub stands: bool,
    /// Every criterion of the spec holds.
    pub accommodated: bool,
}

/// Per design point: how much of the population it accommodates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignSummary {
    /// The design point.
    pub design_point: usize,
    /// Its variables' values.
    pub design: Vec<f64>,
    /// Cases at it.
    pub cases: usize,
    /// Cases whose solve converged.
    pub converged: usize,
    /// Cases accommodated.
    pub accommodated: usize,
    /// `accommodated / cases`.
    pub fraction: f64,
}

/// A study ready to run: the spec and one parsed scene per design point.
#[derive(Debug, Clone)]
pub struct Study {
    spec: StudySpec,
    names: Vec<String>,
    /// The values of each variable.
    values: Vec<Vec<f64>>,
    /// Per design point: its scene, or why that design cannot be a scene.
    scenes: Vec<Result<Scene, String>>,
}

fn finite(x: f64) -> f64 {
    if x.is_finite() { x } else { 0.0 }
}

impl Study {
    /// Prepares a study: checks the spec and builds the scene of every design point.
    ///
    /// Errors: a bad spec, a scene that cannot be read, a pointer that names no number of the
    /// scene. A design point whose scene is invalid (a table moved past a limit) is not an
    /// error: its cases are rows with status `Error`.
    pub fn new(spec: StudySpec) -> Result<Study, StageError> {
        spec.check()?;
        let (doc, base) = spec.scene_document()?;
        let origin = base.map(|b| b.join("scene.json"));
        for v in &spec.design {
            for s in &v.set {
                match doc.pointer(&s.pointer) {
                    Some(Value::Number(_)) => {}
                    _ => {
                        return Err(invalid(format!(
                            "design variable {:?}: {} is not a number of the scene",
                            v.name, s.pointer
                        )));
                    }
                }
            }
        }
        let values: Vec<Vec<f64>> = spec.design.iter().map(Variable::values).collect();
        let points: usize = values.iter().map(Vec::len).product();
        let mut scenes = Vec::with_capacity(points);
        for point in 0..points {
            let design = design_values(&values, point);
            let mut d = doc.clone();
            let mut result = Ok(());
            for (v, x) in spec.design.iter().zip(&design) {
                for s in &v.set {
                    let y = x * s.scale + s.offset;
                    match (d.pointer_mut(&s.pointer), serde_json::Number::from_f64(y)) {
                        (Some(slot), Some(n)) => *slot = Value::Number(n),
                        _ => result = Err(format!("{} = {y} is not a number", s.pointer)),
                    }
                }
            }
            let scene = result.and_then(|()| {
                Scene::from_json(&d.to_string(), origin.as_deref()).map_err(|e| e.to_string())
            });
            scenes.push(scene);
        }
        if let Some(Err(e)) = scenes.first()
            && spec.design.is_empty()
        {
            return Err(invalid(e.clone()));
        }
        Ok(Study {
            names: spec.design.iter().map(|v| v.name.clone()).collect(),
            spec,
            values,
            scenes,
        })
    }

    /// The spec.
    pub fn spec(&self) -> &StudySpec {
        &self.spec
    }

    /// The design variables' names.
    pub fn variable_names(&self) -> &[String] {
        &self.names
    }

    /// Design points of the grid.
    pub fn design_points(&self) -> usize {
        self.scenes.len()
    }

    /// Cases: bodies x design points.
    pub fn cases(&self) -> usize {
        self.scenes.len() * self.spec.population.bodies
    }

    /// The values of the variables at `point`.
    pub fn design(&self, point: usize) -> Vec<f64> {
        design_values(&self.values, point)
    }

    /// Solves case `case` and assesses its posture. Never fails and never panics: a case that
    /// cannot be solved (or is past the last) is a row with status `Error` and the reason.
    pub fn run_case(&self, case: usize) -> CaseRow {
        let bodies = self.spec.population.bodies;
        let point = case / bodies;
        let body_index = case % bodies;
        let body = sample_body(&self.spec.population, body_index as u64);
        let mut row = CaseRow {
            case,
            design_point: point,
            design: if point < self.design_points() {
                self.design(point)
            } else {
                Vec::new()
            },
            body: body_index,
            sex: match body.sex {
                Sex::Female => "female",
                Sex::Male => "male",
            },
            stature_m: body.stature_m,
            mass_kg: body.mass_kg,
            hand_length_m: body.hand_length_m,
            hand_breadth_m: body.hand_breadth_m,
            status: "Error".into(),
            error: String::new(),
            iterations: 0,
            objective: 0.0,
            max_violation: 0.0,
            reach_residual_m: 0.0,
            joint_displacement: 0.0,
            discomfort: 0.0,
            delta_potential_energy_j: 0.0,
            rula_grand: 0,
            l4l5_compression_n: 0.0,
            l4l5_shear_n: 0.0,
            max_strength_percent: 0.0,
            limiting_joint: String::new(),
            balance_checked: false,
            balance_margin_m: 0.0,
            stands: true,
            accommodated: false,
        };
        let Some(scene) = self.scenes.get(point) else {
            row.error = format!("case {case} is past the study's {} cases", self.cases());
            return row;
        };
        let scene = match scene {
            Ok(s) => s,
            Err(e) => {
                row.error = e.clone();
                return row;
            }
        };
        let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            solve_into(scene, &body, &self.spec.accommodation, &mut row)
        }));
        match run {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                row.status = "Error".into();
                row.error = e.to_string();
            }
            Err(_) => {
                row.status = "Error".into();
                row.error = "internal error while solving this case".into();
            }
        }
        row
    }
}

/// The values of the variables at grid point `point` (the last variable varies fastest).
fn design_values(values: &[Vec<f64>], point: usize) -> Vec<f64> {
    let mut out = vec![0.0; values.len()];
    let mut rest = point;
    for (i, v) in values.iter().enumerate().rev() {
        out[i] = v[rest % v.len()];
        rest /= v.len();
    }
    out
}

fn solve_into(
    scene: &Scene,
    body: &Anthropometry,
    criteria: &Criteria,
    row: &mut CaseRow,
) -> Result<(), StageError> {
    let mut scene = scene.clone();
    scene.problem.anthropometry = BodySpec::Custom {
        stature_m: body.stature_m,
        mass_kg: body.mass_kg,
        sex: match body.sex {
            Sex::Female => "F".into(),
            Sex::Male => "M".into(),
        },
        hand_length_m: Some(body.hand_length_m),
        hand_breadth_m: Some(body.hand_breadth_m),
    };
    let mut session = Session::headless(&scene)?;
    let solved = session.solve_cold()?;
    let report = crate::report::solve_report(&session, &solved);
    row.status = report.status.clone();
    row.iterations = report.iterations;
    row.objective = finite(report.objective);
    row.max_violation = finite(report.max_violation);
    row.reach_residual_m = report
        .residuals
        .iter()
        .filter(|r| r.kind == "target")
        .map(|r| finite(r.residual))
        .fold(0.0, f64::max);
    row.joint_displacement = finite(report.measures.joint_displacement);
    row.discomfort = finite(report.measures.discomfort);
    row.delta_potential_energy_j = finite(report.measures.delta_potential_energy_j);
    if let Some(a) = &session.analyses.assessment {
        row.rula_grand = a.rula.grand;
        row.l4l5_compression_n = finite(a.lumbar.compression_n);
        row.l4l5_shear_n = finite(a.lumbar.shear_n);
        if let Some(j) = &a.limiting_joint {
            row.max_strength_percent = finite(j.percent.unwrap_or(0.0));
            row.limiting_joint = j.joint.to_owned();
        }
        if let Some(b) = &a.balance {
            row.balance_checked = true;
            row.balance_margin_m = finite(b.margin_m);
            row.stands = b.stands;
        }
    }
    let converged = row.status == "Converged";
    row.accommodated = (converged || !criteria.require_converged)
        && (row.stands || !criteria.require_balance)
        && row.max_strength_percent <= criteria.max_strength_percent
        && criteria
            .max_rula
            .is_none_or(|m| row.rula_grand > 0 && row.rula_grand <= m)
        && criteria
            .max_compression_n
            .is_none_or(|m| row.l4l5_compression_n <= m);
    Ok(())
}

/// The accommodation of every design point of `rows` (any order; rows of other studies'
/// points are ignored). `design_points` and `design` come from the [`Study`].
pub fn summarise(study: &Study, rows: &[CaseRow]) -> Vec<DesignSummary> {
    let mut out: Vec<DesignSummary> = (0..study.design_points())
        .map(|p| DesignSummary {
            design_point: p,
            design: study.design(p),
            cases: 0,
            converged: 0,
            accommodated: 0,
            fraction: 0.0,
        })
        .collect();
    for r in rows {
        if let Some(s) = out.get_mut(r.design_point) {
            s.cases += 1;
            s.converged += usize::from(r.status == "Converged");
            s.accommodated += usize::from(r.accommodated);
        }
    }
    for s in &mut out {
        s.fraction = if s.cases == 0 {
            0.0
        } else {
            s.accommodated as f64 / s.cases as f64
        };
    }
    out
}

/// The CSV header of a study's rows (the design variables by name).
pub fn csv_header(study: &Study) -> String {
    let mut h = vec!["case".to_owned(), "design_point".to_owned()];
    h.extend(study.variable_names().iter().map(|n| csv_field(n)));
    h.extend(
        [
            "body",
            "sex",
            "stature_m",
            "mass_kg",
            "hand_length_m",
            "hand_breadth_m",
            "status",
            "error",
            "iterations",
            "objective",
            "max_violation",
            "reach_residual_m",
            "joint_displacement",
            "discomfort",
            "delta_potential_energy_j",
            "rula_grand",
            "l4l5_compression_n",
            "l4l5_shear_n",
            "max_strength_percent",
            "limiting_joint",
            "balance_checked",
            "balance_margin_m",
            "stands",
            "accommodated",
        ]
        .map(str::to_owned),
    );
    h.join(",")
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// One CSV line of a row (numbers with round-trip precision).
pub fn csv_row(r: &CaseRow) -> String {
    let mut f: Vec<String> = vec![r.case.to_string(), r.design_point.to_string()];
    f.extend(r.design.iter().map(|x| x.to_string()));
    f.extend([
        r.body.to_string(),
        r.sex.to_owned(),
        r.stature_m.to_string(),
        r.mass_kg.to_string(),
        r.hand_length_m.to_string(),
        r.hand_breadth_m.to_string(),
        csv_field(&r.status),
        csv_field(&r.error),
        r.iterations.to_string(),
        r.objective.to_string(),
        r.max_violation.to_string(),
        r.reach_residual_m.to_string(),
        r.joint_displacement.to_string(),
        r.discomfort.to_string(),
        r.delta_potential_energy_j.to_string(),
        r.rula_grand.to_string(),
        r.l4l5_compression_n.to_string(),
        r.l4l5_shear_n.to_string(),
        r.max_strength_percent.to_string(),
        csv_field(&r.limiting_joint),
        r.balance_checked.to_string(),
        r.balance_margin_m.to_string(),
        r.stands.to_string(),
        r.accommodated.to_string(),
    ]);
    f.join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_constants_are_the_data_files() {
        let text = include_str!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../data/ansur2_correlations.csv"
        ));
        let mut rows = 0;
        for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
            let f: Vec<&str> = line.split(',').collect();
            let d = distribution(if f[0] == "male" {
                Sex::Male
            } else {
                Sex::Female
            });
            assert_eq!(d.n, f[1].parse::<usize>().unwrap());
            let i = ["stature", "weightkg", "handlength", "handbreadth"]
                .iter()
                .position(|m| *m == f[2])
                .unwrap();
            let unit = if f[3] == "mm" { 1e-3 } else { 1.0 };
            let mean: f64 = f[4].parse().unwrap();
            let sd: f64 = f[5].parse().unwrap();
            assert!((d.measures[i].mean - mean * unit).abs() < 1e-12, "{line}");
            assert!((d.measures[i].sd - sd * unit).abs() < 1e-12, "{line}");
            for j in 0..4 {
                let r: f64 = f[6 + j].parse().unwrap();
                assert_eq!(d.correlation[i][j], r, "{line}");
            }
            rows += 1;
        }
        assert_eq!(rows, 8);
    }

    #[test]
    fn sampled_bodies_have_the_table_s_means_sds_and_correlations() {
        for (sex, mix) in [(Sex::Male, SexMix::Male), (Sex::Female, SexMix::Female)] {
            let p = PopulationSpec {
                bodies: 20_000,
                seed: 11,
                sex: mix,
                female_fraction: 0.5,
            };
            let n = 20_000;
            let xs: Vec<[f64; 4]> = (0..n)
                .map(|i| {
                    let a = sample_body(&p, i);
                    assert_eq!(a.sex, sex);
                    a.validate().unwrap();
                    [a.stature_m, a.mass_kg, a.hand_length_m, a.hand_breadth_m]
                })
                .collect();
            let d = distribution(sex);
            let mean: Vec<f64> = (0..4)
                .map(|k| xs.iter().map(|x| x[k]).sum::<f64>() / n as f64)
                .collect();
            let sd: Vec<f64> = (0..4)
                .map(|k| {
                    (xs.iter().map(|x| (x[k] - mean[k]).powi(2)).sum::<f64>() / (n - 1) as f64)
                        .sqrt()
                })
                .collect();
            for k in 0..4 {
                // Standard error of the mean: sd / sqrt(n) = 0.7 % of sd; truncation at 3 SD
                // shrinks the sd by about 1.5 %.
                assert!(
                    (mean[k] - d.measures[k].mean).abs() < 0.03 * d.measures[k].sd,
                    "{sex:?} {k}: mean {} vs {}",
                    mean[k],
                    d.measures[k].mean
                );
                assert!(
                    (sd[k] / d.measures[k].sd - 1.0).abs() < 0.04,
                    "{sex:?} {k}: sd {} vs {}",
                    sd[k],
                    d.measures[k].sd
                );
                for j in 0..k {
                    let r = xs
                        .iter()
                        .map(|x| (x[k] - mean[k]) * (x[j] - mean[j]))
                        .sum::<f64>()
                        / ((n - 1) as f64 * sd[k] * sd[j]);
                    assert!(
                        (r - d.correlation[k][j]).abs() < 0.03,
                        "{sex:?} r[{k}][{j}] = {r} vs {}",
                        d.correlation[k][j]
                    );
                }
            }
        }
    }

    #[test]
    fn a_body_depends_only_on_the_seed_and_its_index() {
        let p = PopulationSpec::default();
        assert_eq!(sample_body(&p, 5), sample_body(&p, 5));
        assert_ne!(sample_body(&p, 5), sample_body(&p, 6));
        let q = PopulationSpec {
            seed: 1,
            ..p.clone()
        };
        assert_ne!(sample_body(&p, 5), sample_body(&q, 5));
        let women = (0..4000)
            .filter(|&i| sample_body(&p, i).sex == Sex::Female)
            .count();
        assert!((1800..2200).contains(&women), "{women} women of 4000");
    }

    #[test]
    fn the_grid_is_the_product_of_the_variables() {
        let values = vec![vec![1.0, 2.0], vec![10.0, 20.0, 30.0]];
        let all: Vec<Vec<f64>> = (0..6).map(|p| design_values(&values, p)).collect();
        assert_eq!(all[0], vec![1.0, 10.0]);
        assert_eq!(all[2], vec![1.0, 30.0]);
        assert_eq!(all[3], vec![2.0, 10.0]);
        assert_eq!(all[5], vec![2.0, 30.0]);
        let r = Variable {
            name: "h".into(),
            values: vec![],
            range: Some(Range {
                from: 0.6,
                to: 0.8,
                steps: 3,
            }),
            set: vec![],
        };
        let v = r.values();
        assert_eq!(v.len(), 3);
        assert!((v[1] - 0.7).abs() < 1e-15 && v[2] == 0.8);
    }
}
