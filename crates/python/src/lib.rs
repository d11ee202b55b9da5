//! The `mannequin` Python package's native module (`mannequin._mannequin`): the engine's model,
//! scene files, posing session, solve, analyses and export, over the same Rust code the command
//! line and the app use (one scene, one result). Arrays are NumPy `float64` arrays; errors are
//! `mannequin.MannequinError` with the engine's message; no panic crosses into Python (every
//! entry point catches one and raises it as that error).
//!
//! The Python side (`python/mannequin/`) adds the population studies and the type stubs.

use std::path::PathBuf;
use std::sync::Arc;

use glam::DVec3;
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, ToPyArray};
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use skeleton::kinematics::forward_kinematics;
use skeleton::{Anthropometry, Data, Model, Preset, Sex};
use stage::session::TorqueForm;

pyo3::create_exception!(
    _mannequin,
    MannequinError,
    PyException,
    "An error of the mannequin engine: a scene that cannot be read or compiled, a bad value, a \
     file that cannot be written. The message names the field or the file."
);

fn err(e: impl std::fmt::Display) -> PyErr {
    MannequinError::new_err(e.to_string())
}

/// Runs `f`, turning a panic into a `MannequinError` (no panic crosses the boundary).
fn guarded<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                .unwrap_or_else(|| "unknown".into());
            Err(MannequinError::new_err(format!("internal error: {what}")))
        }
    }
}

/// A serializable value as a Python object (through JSON: dicts, lists, floats, strings).
fn to_python<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(err)?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A Python object as JSON text: a `str` as it is, anything else through `json.dumps`.
fn json_text(py: Python<'_>, v: &Bound<'_, PyAny>) -> PyResult<String> {
    match v.extract::<String>() {
        Ok(t) => Ok(t),
        Err(_) => py.import("json")?.call_method1("dumps", (v,))?.extract(),
    }
}

/// A posture of `model`'s size from a NumPy array, finite.
fn posture(model: &Model, q: &PyReadonlyArray1<'_, f64>, what: &str) -> PyResult<Vec<f64>> {
    let q = q.as_slice().map_err(err)?;
    if q.len() != model.nv() {
        return Err(err(format!(
            "{what} has {} values, the model {} DOF",
            q.len(),
            model.nv()
        )));
    }
    if let Some(i) = q.iter().position(|v| !v.is_finite()) {
        return Err(err(format!(
            "{what}[{i}] ({}) is not finite",
            model.dof_names[i]
        )));
    }
    Ok(q.to_vec())
}

/// The human model: a preset (`Model("P50M")`) or a custom body (`Model(stature_m=1.8,
/// mass_kg=80, sex="M")`), immutable.
#[pyclass(name = "Model", module = "mannequin", frozen)]
struct PyModel {
    model: Arc<Model>,
}

impl PyModel {
    fn kinematics(&self, q: &[f64]) -> PyResult<Data> {
        let mut d = Data::new(&self.model);
        forward_kinematics(&self.model, &mut d, q).map_err(err)?;
        Ok(d)
    }

    fn point(&self, name: &str) -> PyResult<optim::posture::PointRef> {
        optim::posture::PointRef::named(&self.model, name).map_err(err)
    }
}

#[pymethods]
impl PyModel {
    #[new]
    #[pyo3(signature = (preset = None, *, stature_m = None, mass_kg = None, sex = None, hand_length_m = None, hand_breadth_m = None))]
    fn new(
        preset: Option<&str>,
        stature_m: Option<f64>,
        mass_kg: Option<f64>,
        sex: Option<&str>,
        hand_length_m: Option<f64>,
        hand_breadth_m: Option<f64>,
    ) -> PyResult<Self> {
        guarded(|| {
            let mut a: Anthropometry = match (preset, stature_m, mass_kg, sex) {
                (Some(p), None, None, None) => Preset::from_name(p).map_err(err)?.anthropometry(),
                (None, Some(s), Some(m), Some(x)) => {
                    let sex: Sex = x.parse().map_err(err)?;
                    Anthropometry::custom(s, m, sex).map_err(err)?
                }
                (None, None, None, None) => Preset::P50M.anthropometry(),
                _ => {
                    return Err(err(
                        "give a preset, or stature_m, mass_kg and sex (not both)",
                    ));
                }
            };
            if let Some(h) = hand_length_m {
                a.hand_length_m = h;
            }
            if let Some(h) = hand_breadth_m {
                a.hand_breadth_m = h;
            }
            a.validate().map_err(err)?;
            let model = skeleton::body::build_body(&a).map_err(err)?;
            Ok(PyModel {
                model: Arc::new(model),
            })
        })
    }

    /// Number of degrees of freedom.
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv()
    }

    /// DOF names, in the model's order.
    #[getter]
    fn dof_names(&self) -> Vec<String> {
        self.model.dof_names.clone()
    }

    /// Body point names (hot points, markers).
    #[getter]
    fn point_names(&self) -> Vec<String> {
        self.model.points.iter().map(|p| p.name.clone()).collect()
    }

    /// Segment names.
    #[getter]
    fn segment_names(&self) -> Vec<String> {
        self.model.segments.iter().map(|s| s.name.clone()).collect()
    }

    /// Lower joint limits (rad; m for the root's translations).
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.model.lower.to_pyarray(py)
    }

    /// Upper joint limits.
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.model.upper.to_pyarray(py)
    }

    /// The neutral (rest) posture.
    #[getter]
    fn neutral<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.model.neutral.to_pyarray(py)
    }

    /// Total mass (kg).
    #[getter]
    fn mass_kg(&self) -> f64 {
        self.model.total_mass_kg()
    }

    /// Stature (m).
    #[getter]
    fn stature_m(&self) -> f64 {
        self.model.stature_m
    }

    /// Index of a DOF by name.
    fn dof_index(&self, name: &str) -> PyResult<usize> {
        self.model.dof_index(name).map_err(err)
    }

    /// The world transform of every joint frame at posture `q`: an `(nv, 4, 4)` array of
    /// homogeneous matrices (m).
    fn forward_kinematics<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        guarded(|| {
            let q = posture(&self.model, &q, "q")?;
            let d = self.kinematics(&q)?;
            let n = self.model.nv();
            let out = numpy::PyArray3::<f64>::zeros(py, [n, 4, 4], false);
            {
                let mut rw = out.readwrite();
                let a = rw.as_array_mut();
                let mut a = a;
                for (i, t) in d.world_from_joint.iter().enumerate() {
                    let m = glam::DMat4::from(*t);
                    for r in 0..4 {
                        for c in 0..4 {
                            a[[i, r, c]] = m.col(c)[r];
                        }
                    }
                }
            }
            Ok(out)
        })
    }

    /// The world position of a body point at posture `q` (m).
    fn point_position<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        q: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guarded(|| {
            let q = posture(&self.model, &q, "q")?;
            let p = self.point(name)?;
            let d = self.kinematics(&q)?;
            Ok(d.world_from_joint[p.joint]
                .transform_point3(p.point_in_joint)
                .to_array()
                .to_pyarray(py))
        })
    }

    /// The Jacobian of a body point's world position at posture `q`: a `(3, nv)` array.
    fn point_jacobian<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        q: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guarded(|| {
            let q = posture(&self.model, &q, "q")?;
            let p = self.point(name)?;
            let d = self.kinematics(&q)?;
            let n = self.model.nv();
            let mut cols = vec![DVec3::ZERO; n];
            skeleton::jacobian::point_jacobian(
                &self.model,
                &d,
                p.joint,
                p.point_in_joint,
                &mut cols,
            );
            let out = numpy::PyArray2::<f64>::zeros(py, [3, n], false);
            {
                let mut rw = out.readwrite();
                let mut a = rw.as_array_mut();
                for (j, c) in cols.iter().enumerate() {
                    for r in 0..3 {
                        a[[r, j]] = c[r];
                    }
                }
            }
            Ok(out)
        })
    }

    /// The centre of mass at posture `q` (m, world).
    fn center_of_mass<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guarded(|| {
            let q = posture(&self.model, &q, "q")?;
            let d = self.kinematics(&q)?;
            Ok(skeleton::com::center_of_mass(&self.model, &d)
                .to_array()
                .to_pyarray(py))
        })
    }

    /// Inverse dynamics (recursive Newton-Euler): the generalised forces of `q`, `qd`, `qdd`
    /// with gravity and the joint stiffness (N m; N for the root's translations).
    fn rnea<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        qd: PyReadonlyArray1<'py, f64>,
        qdd: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guarded(|| {
            let (q, qd, qdd) = (
                posture(&self.model, &q, "q")?,
                posture(&self.model, &qd, "qd")?,
                posture(&self.model, &qdd, "qdd")?,
            );
            let mut d = self.kinematics(&q)?;
            let mut tau = vec![0.0; self.model.nv()];
            skeleton::rnea::rnea(&self.model, &mut d, &q, &qd, &qdd, &[], &mut tau).map_err(err)?;
            Ok(tau.to_pyarray(py))
        })
    }

    /// The joint-space mass matrix at `q` (composite rigid body algorithm): `(nv, nv)`.
    fn crba<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guarded(|| {
            let q = posture(&self.model, &q, "q")?;
            let mut d = self.kinematics(&q)?;
            let n = self.model.nv();
            let mut m = vec![0.0; n * n];
            skeleton::crba::crba(&self.model, &mut d, &mut m).map_err(err)?;
            numpy::PyArray1::from_vec(py, m)
                .reshape([n, n])
                .map_err(err)
        })
    }

    /// The static torques of posture `q` (gravity and stiffness), the body hanging from its
    /// pelvis (N m; N for the root's translations). For a body standing on its feet, solve a
    /// scene ([`solve`], [`Session`]).
    fn static_torques<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guarded(|| {
            let q = posture(&self.model, &q, "q")?;
            let mut d = self.kinematics(&q)?;
            let mut tau = vec![0.0; self.model.nv()];
            skeleton::rnea::static_torques(&self.model, &mut d, &q, &[], &mut tau).map_err(err)?;
            Ok(tau.to_pyarray(py))
        })
    }

    /// Writes the model as URDF.
    fn export_urdf(&self, path: PathBuf) -> PyResult<()> {
        guarded(|| {
            let xml = skeleton::urdf::to_urdf(&self.model, "mannequin");
            stage::io::write_atomic(&path, xml.as_bytes()).map_err(err)
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Model({} DOF, {:.3} m, {:.1} kg)",
            self.model.nv(),
            self.model.stature_m,
            self.model.total_mass_kg()
        )
    }
}

/// A scene file: `Scene.load(path)`, `Scene.from_json(text)`, `Scene.from_dict(d)`.
#[pyclass(name = "Scene", module = "mannequin")]
#[derive(Clone)]
struct PyScene {
    scene: stage::Scene,
}

/// Checks a scene as the CLI does before it solves: its objects, body and every number of
/// its problem (compiling it for its body).
fn check_scene(scene: &stage::Scene) -> PyResult<()> {
    stage::Session::headless(scene).map_err(err).map(|_| ())
}

#[pymethods]
impl PyScene {
    /// Reads a scene file (OBJ objects relative to its folder).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        guarded(|| {
            let scene = stage::Scene::load(&path).map_err(err)?;
            check_scene(&scene)?;
            Ok(PyScene { scene })
        })
    }

    /// Reads scene JSON text (OBJ paths relative to the working folder).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        guarded(|| {
            let scene = stage::Scene::from_json(text, None).map_err(err)?;
            check_scene(&scene)?;
            Ok(PyScene { scene })
        })
    }

    /// Reads a scene from a dict of the JSON format.
    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = json_text(py, d)?;
        Self::from_json(&text)
    }

    /// The scene as JSON text.
    fn to_json(&self) -> String {
        self.scene.to_json(None)
    }

    /// The scene as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("json")?
            .call_method1("loads", (self.scene.to_json(None),))
    }

    /// Writes the scene to a file, atomically.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        guarded(|| self.scene.save(&path).map_err(err))
    }

    /// The same scene for another body: a preset name (`"P5F"`) or a dict
    /// `{"stature_m", "mass_kg", "sex", "hand_length_m"?, "hand_breadth_m"?}`.
    fn with_body(&self, py: Python<'_>, body: &Bound<'_, PyAny>) -> PyResult<Self> {
        let spec: optim::scene::BodySpec = if let Ok(name) = body.extract::<String>() {
            optim::scene::BodySpec::Preset { preset: name }
        } else {
            serde_json::from_str(&json_text(py, body)?).map_err(err)?
        };
        spec.anthropometry().map_err(err)?;
        let mut s = self.scene.clone();
        s.problem.anthropometry = spec;
        Ok(PyScene { scene: s })
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene({} targets, {} objects)",
            self.scene.problem.targets.len(),
            self.scene.objects.len()
        )
    }
}

fn hanging_form(hanging: bool) -> TorqueForm {
    if hanging {
        TorqueForm::Hanging
    } else {
        TorqueForm::Supported
    }
}

/// The report of a solved session as a dict, with `q` as a NumPy array.
fn report_dict<'py>(
    py: Python<'py>,
    session: &stage::Session,
    solved: &stage::session::ColdSolve,
) -> PyResult<Bound<'py, PyAny>> {
    let r = stage::report::solve_report(session, solved);
    let d = to_python(py, &r)?;
    d.set_item("q", session.q.to_pyarray(py))?;
    d.set_item("tau", session.analyses.torques.to_pyarray(py))?;
    d.set_item("dof_names", session.model.dof_names.clone())?;
    Ok(d)
}

/// Solves a scene's posture with the engine's cold solve (the one `mannequin solve` runs):
/// a dict of the report (`status`, `iterations`, `objective`, `measures`, `residuals`,
/// `posture` by DOF name, `static_torques_nm`, `static_forces_n`, `supports`, `balance`, ...)
/// with the posture `q` and the static torques `tau` (in `torques`' form) as arrays in the
/// order of `dof_names`. `hanging=True` reports the body hanging from its pelvis.
#[pyfunction]
#[pyo3(signature = (scene, hanging = false))]
fn solve<'py>(py: Python<'py>, scene: &PyScene, hanging: bool) -> PyResult<Bound<'py, PyAny>> {
    let (session, solved) = guarded(|| {
        let mut s = stage::Session::headless(&scene.scene).map_err(err)?;
        s.analyses.torque_form = hanging_form(hanging);
        let solved = s.solve_cold().map_err(err)?;
        Ok((s, solved))
    })?;
    report_dict(py, &session, &solved)
}

/// The ergonomic assessment of a scene's solved posture (or, with `solve=False`, its initial
/// one): RULA, L4/L5, strength, balance and the scene's NIOSH lift, as `mannequin ergo` prints.
#[pyfunction]
#[pyo3(name = "ergonomics", signature = (scene, solve = true))]
fn ergonomics_of<'py>(
    py: Python<'py>,
    scene: &PyScene,
    solve: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let out = guarded(|| {
        let mut s = stage::Session::headless(&scene.scene).map_err(err)?;
        let solved = if solve {
            Some(s.solve_cold().map_err(err)?)
        } else {
            None
        };
        stage::report::ergonomics_report(&s, solved.as_ref()).map_err(err)
    })?;
    to_python(py, &out)
}

/// A posing session on a scene: hot points to pin and move, frames of the warm time-boxed
/// solve the app drags with, the cold solve, the posture and its analyses.
#[pyclass(name = "Session", module = "mannequin", unsendable)]
struct PySession {
    session: stage::Session,
}

impl PySession {
    fn hot_point(&self, name: &str) -> PyResult<usize> {
        self.session
            .hot_point_index(name)
            .ok_or_else(|| err(format!("no hot point named {name}")))
    }
}

#[pymethods]
impl PySession {
    #[new]
    fn new(scene: &PyScene) -> PyResult<Self> {
        guarded(|| {
            Ok(PySession {
                session: stage::Session::headless(&scene.scene).map_err(err)?,
            })
        })
    }

    /// The posture (rad; m for the root's translations), a copy.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.session.q.to_pyarray(py)
    }

    /// The posture by DOF name.
    #[getter]
    fn posture(&self) -> std::collections::BTreeMap<String, f64> {
        self.session
            .model
            .dof_names
            .iter()
            .cloned()
            .zip(self.session.q.iter().copied())
            .collect()
    }

    /// The hot points: name, label, whether pinned, target (m).
    #[getter]
    fn hot_points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for h in &self.session.hot_points {
            let d = PyDict::new(py);
            d.set_item("name", &h.name)?;
            d.set_item("label", &h.label)?;
            d.set_item("pinned", h.pinned)?;
            d.set_item("target", h.target.to_array().to_vec())?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// Moves the target of a hot point (pinning it), as a drag does: with environment
    /// collision on, it stops at obstacles and slides along them.
    fn set_target(&mut self, name: &str, target: [f64; 3]) -> PyResult<()> {
        let i = self.hot_point(name)?;
        let t = DVec3::from(target);
        if !t.is_finite() || t.abs().max_element() > 1000.0 {
            return Err(err(format!("target {t} must be finite and within 1 km")));
        }
        if !self.session.hot_points[i].pinned {
            self.session.set_pinned(i, true);
        }
        self.session.drag_target(i, t);
        Ok(())
    }

    /// Pins a hot point where it is now, or frees it.
    fn pin(&mut self, name: &str, pinned: bool) -> PyResult<()> {
        let i = self.hot_point(name)?;
        self.session.set_pinned(i, pinned);
        Ok(())
    }

    /// One frame of the app's warm, time-boxed solve (`budget_us` microseconds): a dict of
    /// the status, iterations, time, objective and largest target distance.
    #[pyo3(signature = (budget_us = 4000))]
    fn solve_frame<'py>(
        &mut self,
        py: Python<'py>,
        budget_us: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let r = guarded(|| {
            self.session.settings.app.frame_budget_us = budget_us.clamp(100, 1_000_000);
            self.session.solve_posture().map_err(err)
        })?;
        let d = PyDict::new(py);
        d.set_item("status", format!("{:?}", r.status))?;
        d.set_item("iterations", r.iterations)?;
        d.set_item("solve_secs", r.secs)?;
        d.set_item("objective", stage::finite_or_zero(r.objective))?;
        d.set_item("max_target_residual_m", r.max_target_residual_m)?;
        Ok(d)
    }

    /// The whole cold solve from the current posture (what `mannequin solve` runs): the
    /// report dict of [`solve`].
    #[pyo3(signature = (hanging = false))]
    fn solve<'py>(&mut self, py: Python<'py>, hanging: bool) -> PyResult<Bound<'py, PyAny>> {
        let solved = guarded(|| {
            self.session.analyses.torque_form = hanging_form(hanging);
            self.session.solve_cold().map_err(err)
        })?;
        report_dict(py, &self.session, &solved)
    }

    /// The analyses of the current posture: static torques (array and by name), support
    /// forces, measures, the ergonomic assessment.
    fn analyses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let a = &self.session.analyses;
        let d = PyDict::new(py);
        d.set_item("torques", a.torques.to_pyarray(py))?;
        let supports = PyList::empty(py);
        for ((_, name), f) in a.supports.iter().zip(&a.support_forces) {
            let s = PyDict::new(py);
            s.set_item("point", name)?;
            s.set_item("force_n", f.to_array().to_vec())?;
            supports.append(s)?;
        }
        d.set_item("supports", supports)?;
        d.set_item("measures", to_python(py, &a.measures)?)?;
        if let Some(x) = &a.assessment {
            d.set_item("assessment", to_python(py, x)?)?;
        }
        Ok(d)
    }

    /// The muscle activations of the current posture (static optimization of the shipped
    /// muscle sets for its static torques, the founding paper's eq. (4)): a dict of the
    /// solve's `status`, `activations` by muscle name (0 to 1), `capacity_n` by muscle name
    /// (force per unit activation, N), and `over_capacity`: the DOF whose torque the muscles
    /// cannot produce, with the shortfall (N m). `physiology=True` makes each muscle's
    /// capacity its Hill-type (Millard 2012) force at its path length instead of `F_max`.
    #[pyo3(signature = (physiology = false))]
    fn muscles<'py>(&mut self, py: Python<'py>, physiology: bool) -> PyResult<Bound<'py, PyDict>> {
        guarded(|| {
            self.session.set_muscles_shown(true);
            if self.session.analyses.muscle_physiology != physiology {
                self.session
                    .set_muscle_physiology(physiology)
                    .map_err(err)?;
            }
            let m = self
                .session
                .analyses
                .muscles
                .as_ref()
                .ok_or_else(|| err("the muscle sets do not fit this body"))?;
            let d = PyDict::new(py);
            d.set_item("status", format!("{:?}", m.status))?;
            let acts = PyDict::new(py);
            for i in 0..m.len() {
                acts.set_item(m.name(i), m.activation(i))?;
            }
            d.set_item("activations", acts)?;
            let caps = PyDict::new(py);
            for i in 0..m.len() {
                caps.set_item(m.name(i), m.capacity_n(i))?;
            }
            d.set_item("capacity_n", caps)?;
            let over = PyDict::new(py);
            for &(j, v) in &m.over_capacity {
                over.set_item(&self.session.model.dof_names[j], v)?;
            }
            d.set_item("over_capacity", over)?;
            Ok(d)
        })
    }

    /// The session's state as a scene.
    fn scene(&self) -> PyScene {
        PyScene {
            scene: self
                .session
                .to_scene(None, stage::scene::DisplayOptions::default()),
        }
    }

    /// Exports the posture (`.glb`, `.gltf` or `.bvh`, by the extension) on the rig `rig`
    /// (`"segment"`: a bone per body segment, conventional names, world-aligned rest pose;
    /// `"dof"`: a bone per DOF); returns the files.
    #[pyo3(signature = (path, rig = "segment"))]
    fn export(&self, path: PathBuf, rig: &str) -> PyResult<Vec<PathBuf>> {
        guarded(|| {
            let rig: stage::export::Rig = rig.parse().map_err(err)?;
            let mut s = stage::Session::from_scene(
                &self
                    .session
                    .to_scene(None, stage::scene::DisplayOptions::default()),
            )
            .map_err(err)?;
            s.q.clone_from(&self.session.q);
            s.update_kinematics().map_err(err)?;
            stage::export::export_session_rig(&s, &path, None, rig).map_err(err)
        })
    }
}

/// Exports a scene's solved posture (`.glb`, `.gltf` or `.bvh`, by the extension) on the rig
/// `rig` (`"segment"` or `"dof"`, as `mannequin export --rig`), as `mannequin export` does;
/// returns the files written.
#[pyfunction]
#[pyo3(signature = (scene, path, rig = "segment"))]
fn export(scene: &PyScene, path: PathBuf, rig: &str) -> PyResult<Vec<PathBuf>> {
    guarded(|| {
        let rig: stage::export::Rig = rig.parse().map_err(err)?;
        stage::io::check_writable(&path).map_err(err)?;
        let mut s = stage::Session::from_scene(&scene.scene).map_err(err)?;
        s.solve_cold().map_err(err)?;
        stage::export::export_session_rig(&s, &path, None, rig).map_err(err)
    })
}

/// Predicts a motion from a motion scene (the JSON of `mannequin motion`, as text or a
/// dict): the B-spline joint profiles minimising metabolic energy under the scene's loads,
/// limits and via points. A dict of `status`, `iterations`, `energy_j`, `max_violation`,
/// `dof_names`, and arrays `times_s` `(frames,)`, `q`, `qd`, `qdd` and `torques_nm`
/// `(frames, nv)`, in the order of `dof_names`.
#[pyfunction]
fn motion<'py>(py: Python<'py>, scene: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let text = json_text(py, scene)?;
    let sol = py.detach(move || {
        guarded(|| {
            stage::json::check(&text).map_err(err)?;
            let s = optim::motion::scene::MotionScene::from_json(&text).map_err(err)?;
            let mut c = s.compile().map_err(err)?;
            optim::motion::solve_motion(&mut c.problem, c.options, &mut |_| {}).map_err(err)
        })
    })?;
    motion_dict(py, &sol)
}

/// The dict of a motion solution (see [`motion`]), with the smoothed objective minimised.
fn motion_dict<'py>(
    py: Python<'py>,
    sol: &optim::motion::MotionSolution,
) -> PyResult<Bound<'py, PyDict>> {
    let tr = &sol.trajectory;
    let (frames, n) = (tr.times_s.len(), tr.nv());
    let d = PyDict::new(py);
    d.set_item("status", format!("{:?}", sol.report.status))?;
    d.set_item("iterations", sol.report.iterations)?;
    d.set_item("energy_j", tr.energy.total_j)?;
    d.set_item("objective", sol.objective)?;
    d.set_item("max_violation", sol.report.max_violation)?;
    d.set_item("dof_names", tr.dof_names.clone())?;
    d.set_item("times_s", tr.times_s.to_pyarray(py))?;
    for (key, v) in [
        ("q", &tr.q),
        ("qd", &tr.qd),
        ("qdd", &tr.qdd),
        ("torques_nm", &tr.torques_nm),
    ] {
        let a = v.to_pyarray(py).reshape([frames, n]).map_err(err)?;
        d.set_item(key, a)?;
    }
    // On both feet (`full_body`): the ground's reaction and its centre of pressure.
    if let Some(margin) = tr.cop_margin_fine_m {
        let w: Vec<f64> = tr.ground_wrench.iter().flatten().copied().collect();
        let cop: Vec<f64> = tr.cop_m.iter().flatten().copied().collect();
        let w = w.to_pyarray(py).reshape([frames, 6]).map_err(err)?;
        let cop = cop.to_pyarray(py).reshape([frames, 2]).map_err(err)?;
        d.set_item("ground_wrench", w)?;
        d.set_item("cop_m", cop)?;
        d.set_item("cop_margin_m", margin)?;
    }
    Ok(d)
}

/// A motion scene being edited and re-planned (as the app does while a target is dragged):
/// the first `solve` is cold, as `motion`; after `move_via` or `move_end` the next re-plans
/// warm from the last motion with the solver's state. `scene()` is the edited scene, which
/// `motion` solves cold to the same optimum.
#[pyclass(name = "MotionSession", module = "mannequin", unsendable)]
struct PyMotionSession {
    session: optim::motion::scene::MotionSession,
}

fn target3(target: [f64; 3]) -> glam::DVec3 {
    glam::DVec3::from_array(target)
}

#[pymethods]
impl PyMotionSession {
    /// Compiles a motion scene (JSON text or a dict); nothing is solved yet.
    #[new]
    fn new(py: Python<'_>, scene: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = json_text(py, scene)?;
        let session = guarded(|| {
            stage::json::check(&text).map_err(err)?;
            let s = optim::motion::scene::MotionScene::from_json(&text).map_err(err)?;
            optim::motion::scene::MotionSession::new(s).map_err(err)
        })?;
        Ok(PyMotionSession { session })
    }

    /// Solves (cold the first time, then warm) and returns the dict of `motion`.
    fn solve<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let session = &mut self.session;
        let sol = py.detach(move || {
            guarded(|| {
                session
                    .solve(&mut |_| std::ops::ControlFlow::Continue(()))
                    .map_err(err)
            })
        })?;
        motion_dict(py, &sol)
    }

    /// Moves via point `index` to `target` (world, m).
    fn move_via(&mut self, index: usize, target: [f64; 3]) -> PyResult<()> {
        guarded(|| {
            self.session
                .apply(optim::motion::scene::MotionEdit::Via {
                    index,
                    target: target3(target),
                })
                .map_err(err)
        })
    }

    /// Moves the hand target of `end` (`"initial"` or `"final"`) to `target` (world, m); its
    /// posture is predicted again.
    fn move_end(&mut self, end: &str, target: [f64; 3]) -> PyResult<()> {
        use optim::motion::scene::MotionEnd;
        let end = match end {
            "initial" => MotionEnd::Initial,
            "final" => MotionEnd::Final,
            other => {
                return Err(MannequinError::new_err(format!(
                    "end must be \"initial\" or \"final\", not {other:?}"
                )));
            }
        };
        guarded(|| {
            self.session
                .apply(optim::motion::scene::MotionEdit::EndTarget {
                    end,
                    target: target3(target),
                })
                .map_err(err)
        })
    }

    /// The edited scene as JSON text (the format of `mannequin motion`).
    fn scene(&self) -> PyResult<String> {
        serde_json::to_string_pretty(self.session.scene()).map_err(err)
    }
}

/// Static optimization of an OpenSim model over a motion, as `mannequin muscle --osim` and
/// OpenSim's StaticOptimization analysis run it: `model` a `.osim` file, `coordinates` a
/// `.mot`/`.sto` file, the rows from `t0` to `t1` (default: all), `physiology` for the
/// muscles' force-length-velocity capacities, `lowpass_hz` to filter the coordinates first,
/// `thelen_deprecated` to read `Thelen2003Muscle` elements as `Thelen2003Muscle_Deprecated`.
/// A dict of `muscles`, `coordinates`, and arrays `times_s` `(rows,)`, `activations` and
/// `forces_n` `(rows, muscles)`, `torques` `(rows, coordinates)` (inverse dynamics, N m or N)
/// and `residuals` (required minus produced), and `infeasible_times_s`.
#[pyfunction]
#[pyo3(signature = (model, coordinates, t0 = None, t1 = None, physiology = false, lowpass_hz = None, thelen_deprecated = false))]
#[allow(clippy::too_many_arguments)]
fn opensim_static_optimization<'py>(
    py: Python<'py>,
    model: PathBuf,
    coordinates: PathBuf,
    t0: Option<f64>,
    t1: Option<f64>,
    physiology: bool,
    lowpass_hz: Option<f64>,
    thelen_deprecated: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let job = stage::opensim::StaticOptimizationJob {
        model,
        coordinates,
        from: t0.unwrap_or(f64::NEG_INFINITY),
        to: t1.unwrap_or(f64::INFINITY),
        physiology,
        lowpass_hz,
        thelen_as_deprecated: thelen_deprecated,
    };
    let run =
        py.detach(move || guarded(|| stage::opensim::run_static_optimization(&job).map_err(err)))?;
    let r = &run.result;
    let (rows, nm, nv) = (r.times.len(), r.muscles.len(), r.coordinates.len());
    let d = PyDict::new(py);
    d.set_item("muscles", r.muscles.clone())?;
    d.set_item("coordinates", r.coordinates.clone())?;
    d.set_item("times_s", r.times.to_pyarray(py))?;
    for (key, v, cols) in [
        ("activations", &r.activations, nm),
        ("forces_n", &r.forces, nm),
        ("torques", &r.torques, nv),
        ("residuals", &r.residuals, nv),
    ] {
        let a = v.to_pyarray(py).reshape([rows, cols]).map_err(err)?;
        d.set_item(key, a)?;
    }
    let infeasible: Vec<f64> = r.infeasible_rows.iter().map(|&k| r.times[k]).collect();
    d.set_item("infeasible_times_s", infeasible)?;
    Ok(d)
}

/// Runs the grasp study of a scene file (its `"grasp"` section), as `mannequin grasp --json`
/// does: a dict of the `study` and the `hands`, one per listed body (status, per-digit
/// contact gaps and closure, palm gap, clearance, discomfort, joint angles in degrees).
/// `diameter_mm` overrides a handle's diameter.
#[pyfunction]
#[pyo3(signature = (path, diameter_mm = None))]
fn grasp<'py>(
    py: Python<'py>,
    path: PathBuf,
    diameter_mm: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let (study, hands) =
        py.detach(|| guarded(|| stage::grasp::study(&path, diameter_mm).map_err(err)))?;
    let d = PyDict::new(py);
    d.set_item("scene", path.display().to_string())?;
    d.set_item("study", to_python(py, &study)?)?;
    d.set_item("hands", to_python(py, &hands)?)?;
    Ok(d.into_any())
}

/// A population study (the spec of `mannequin study`): a scene, an ANSUR II population and
/// a design grid. `Study(spec)` takes a spec as a dict or JSON text (a relative `scene` path
/// starts from `base`, default the working folder) or `Study.load(path)`. Case `i` is the
/// same for every process that builds the study from the same spec, so the cases can be
/// split between processes or machines: [`Study.resolved_json`] gives a spec with the scene
/// inline to send to them, and [`Study.run_cases`] solves a range of cases.
#[pyclass(name = "Study", module = "mannequin", frozen)]
struct PyStudy {
    study: Arc<stage::study::Study>,
}

#[pymethods]
impl PyStudy {
    #[new]
    #[pyo3(signature = (spec, base = None))]
    fn new(py: Python<'_>, spec: &Bound<'_, PyAny>, base: Option<PathBuf>) -> PyResult<Self> {
        let text = json_text(py, spec)?;
        guarded(|| {
            let base = match base {
                Some(b) => b,
                None => std::env::current_dir().map_err(err)?,
            };
            let spec = stage::study::StudySpec::from_json(&text, Some(&base)).map_err(err)?;
            Ok(PyStudy {
                study: Arc::new(stage::study::Study::new(spec).map_err(err)?),
            })
        })
    }

    /// Reads a spec file (its `scene` path starts from the file's folder).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        guarded(|| {
            let spec = stage::study::StudySpec::load(&path).map_err(err)?;
            Ok(PyStudy {
                study: Arc::new(stage::study::Study::new(spec).map_err(err)?),
            })
        })
    }

    /// The number of cases (design points x bodies).
    #[getter]
    fn cases(&self) -> usize {
        self.study.cases()
    }

    /// The number of design points.
    #[getter]
    fn design_points(&self) -> usize {
        self.study.design_points()
    }

    /// The population's size.
    #[getter]
    fn bodies(&self) -> usize {
        self.study.spec().population.bodies
    }

    /// The design variables' names, in the spec's order.
    #[getter]
    fn variables(&self) -> Vec<String> {
        self.study.variable_names().to_vec()
    }

    /// The values of the design variables at design point `point`.
    fn design(&self, point: usize) -> PyResult<Vec<f64>> {
        if point >= self.study.design_points() {
            return Err(err(format!(
                "design point {point} is not below {}",
                self.study.design_points()
            )));
        }
        Ok(self.study.design(point))
    }

    /// The spec with its scene inline, as JSON text: what another process or machine builds
    /// the same study from.
    fn resolved_json(&self) -> PyResult<String> {
        guarded(|| {
            let r = self.study.spec().resolved().map_err(err)?;
            serde_json::to_string(&r).map_err(err)
        })
    }

    /// Solves cases `start` to `end - 1` (the engine's cold solve on each, the GIL released):
    /// a list of dicts, one per case in case order, with the columns of the CSV of
    /// `mannequin study`. A case that cannot be solved is a row whose `status` is `Error`
    /// and whose `error` says why.
    fn run_cases<'py>(
        &self,
        py: Python<'py>,
        start: usize,
        end: usize,
    ) -> PyResult<Bound<'py, PyList>> {
        let n = self.study.cases();
        if start > end || end > n {
            return Err(err(format!("cases {start}..{end} are not within 0..{n}")));
        }
        let study = self.study.clone();
        let rows = py.detach(move || {
            guarded(|| Ok((start..end).map(|c| study.run_case(c)).collect::<Vec<_>>()))
        })?;
        let names = self.study.variable_names();
        let list = PyList::empty(py);
        for r in &rows {
            let d = to_python(py, r)?;
            for (name, v) in names.iter().zip(&r.design) {
                d.set_item(name, *v)?;
            }
            d.del_item("design")?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// The CSV columns, in order (those of `mannequin study`).
    fn columns(&self) -> Vec<String> {
        stage::study::csv_header(&self.study)
            .split(',')
            .map(str::to_owned)
            .collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "Study({} design points x {} bodies = {} cases)",
            self.study.design_points(),
            self.study.spec().population.bodies,
            self.study.cases()
        )
    }
}

/// The native module.
#[pymodule]
fn _mannequin(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("MannequinError", m.py().get_type::<MannequinError>())?;
    m.add_class::<PyModel>()?;
    m.add_class::<PyScene>()?;
    m.add_class::<PySession>()?;
    m.add_class::<PyStudy>()?;
    m.add_class::<PyMotionSession>()?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(ergonomics_of, m)?)?;
    m.add_function(wrap_pyfunction!(export, m)?)?;
    m.add_function(wrap_pyfunction!(motion, m)?)?;
    m.add_function(wrap_pyfunction!(grasp, m)?)?;
    m.add_function(wrap_pyfunction!(opensim_static_optimization, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
