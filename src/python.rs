//! The `vl_gym._core` extension module: the only file that knows PyO3.
//!
//! It converts arguments, releases the GIL around simulation work and maps core errors to
//! Python exceptions in one place ([`config_error`], [`step_error`]).

use crate::error::{ConfigError, from_json};
use crate::plan::Planner;
use crate::plan::certificate::{CheckConfig, Formation, certify};
use crate::scenario::{BUILTIN_SCENARIOS, Scenario, ScenarioConfig, Trajectory};
use crate::sim::linkage::{LINKAGE_NAMES, named_linkage};
use crate::sim::schedules::{PAPER_SPEED_MPS, paper_theta_keyframes};
use crate::task::config::EnvConfig;
use crate::task::env::{GalleryEnv, StepError, Task};
use crate::task::spec::{Dtype, INFO, INFO_KEYS, Value};
use crate::task::vec_env::{AutoresetMode, StepBuffers, VecEnv};
use crate::world::config::{CourseConfig, FAMILY_NAMES, MAX_POOL};
use crate::world::course::Course;
use crate::world::gallery::QUERY_REACH;
use crate::world::suite::{SUITE, suite_gallery};
use numpy::{
    IntoPyArray, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1,
    PyReadwriteArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// The Python exception type (a module of its own, so that its Python name is `ConfigError`).
mod exception {
    pyo3::create_exception!(
        vl_gym._core,
        ConfigError,
        pyo3::exceptions::PyValueError,
        "A bad config value, argument or input; `key` names the config key at fault (may be empty)."
    );
}
use exception::ConfigError as PyConfigError;

/// The one place config errors become Python exceptions: a `ConfigError(ValueError)` with `.key`.
fn config_error(e: ConfigError) -> PyErr {
    let err = PyConfigError::new_err(e.to_string());
    Python::attach(|py| err.value(py).setattr("key", &e.key)).map_or_else(|set| set, |_| err)
}

/// A refused step: `ValueError` for a malformed action, gymnasium's `ResetNeeded` when the
/// episode has not started or has ended.
fn step_error(e: StepError) -> PyErr {
    match e {
        StepError::BadAction(m) => PyValueError::new_err(m),
        StepError::ResetNeeded(m) => {
            Python::attach(|py| match py.import("gymnasium.error").and_then(|m| m.getattr("ResetNeeded")) {
                Ok(cls) => PyErr::from_type(cls.cast_into().expect("ResetNeeded is a type"), m),
                Err(import) => import,
            })
        }
    }
}

/// The last resort: a panic in the core (a bug) becomes a `RuntimeError` saying so, never a
/// `PanicException` (a `BaseException`, which `except Exception` misses).
fn guarded<T>(what: &str, f: impl FnOnce() -> T) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        let msg = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        PyRuntimeError::new_err(format!(
            "vl_gym internal error in {what} (a bug; please report it with the config): {msg}. Build a new env before going on"
        ))
    })
}

/// A validated task for a config.
fn task(config_json: &str) -> PyResult<Task> {
    let cfg = parse_env_config(config_json)?;
    guarded("config", || Task::new(cfg))?.map_err(config_error)
}

/// A writable contiguous numpy buffer as a slice, or a ValueError naming it.
macro_rules! slice_mut {
    ($arr:expr, $name:literal, $len:expr) => {{
        let s = $arr.as_slice_mut().map_err(|_| PyValueError::new_err(concat!($name, " must be C-contiguous")))?;
        if s.len() != $len {
            return Err(PyValueError::new_err(format!("{} has {} values, expected {}", $name, s.len(), $len)));
        }
        s
    }};
}

fn parse_env_config(json: &str) -> PyResult<EnvConfig> {
    EnvConfig::from_json(json).map_err(config_error)
}

/// A course config from JSON; errors name the key under `gallery`.
fn parse_course(json: Option<&str>) -> PyResult<Option<CourseConfig>> {
    json.map(|j| from_json(j, "gallery")).transpose().map_err(config_error)
}

fn course_dict<'py>(py: Python<'py>, c: &Course) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let walls: Vec<Vec<[f64; 2]>> =
        c.gallery.walls().iter().map(|w| w.points().iter().map(|p| [p.x, p.y]).collect()).collect();
    d.set_item("walls", walls)?;
    let solid: Vec<&str> = c.gallery.walls().iter().map(|w| if w.solid_left() { "left" } else { "right" }).collect();
    d.set_item("solid", solid)?;
    d.set_item("centerline", c.centerline().iter().map(|p| [p.x, p.y]).collect::<Vec<_>>())?;
    d.set_item("start_s", c.start_s)?;
    d.set_item("exit_s", c.exit_s)?;
    d.set_item("shortest_way_m", crate::world::bound::shortest_way_bound(c))?;
    Ok(d)
}

/// The course's free corridor every `step_m` along the centre line: `s`, `lo`, `hi` (m;
/// offsets + left, NaN where nothing is free within ±`reach_m`).
fn corridor_dict<'py>(py: Python<'py>, c: &Course, step_m: f64, reach_m: f64) -> PyResult<Bound<'py, PyDict>> {
    if !(0.001..=1.0).contains(&step_m) || !(0.01..=100.0).contains(&reach_m) {
        return Err(PyValueError::new_err("corridor needs 0.001 <= step_m <= 1 and 0.01 <= reach_m <= 100"));
    }
    let n = (c.length() / step_m).floor() as usize + 1;
    let s: Vec<f64> = (0..n).map(|i| i as f64 * step_m).collect();
    let (lo, hi): (Vec<f64>, Vec<f64>) =
        s.iter().map(|&s| c.free_interval(s, reach_m, step_m / 4.0).unwrap_or((f64::NAN, f64::NAN))).unzip();
    let d = PyDict::new(py);
    d.set_item("s", s.into_pyarray(py))?;
    d.set_item("lo", lo.into_pyarray(py))?;
    d.set_item("hi", hi.into_pyarray(py))?;
    Ok(d)
}

fn state_dict<'py>(py: Python<'py>, e: &GalleryEnv) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let flat = |v: &[crate::sim::geometry::Vec2]| v.iter().flat_map(|p| [p.x, p.y]).collect::<Vec<f64>>();
    let n = e.positions().len();
    d.set_item("positions", flat(e.positions()).into_pyarray(py).reshape([n, 2])?)?;
    d.set_item("placeholders", flat(e.placeholders()).into_pyarray(py).reshape([n, 2])?)?;
    d.set_item("theta", e.theta().to_vec().into_pyarray(py))?;
    d.set_item("elapsed_steps", e.elapsed_steps())?;
    Ok(d)
}

fn render_array<'py>(
    py: Python<'py>,
    e: &GalleryEnv,
    width: usize,
    height: usize,
    span_m: f64,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    if !(1..=4096).contains(&width) || !(1..=4096).contains(&height) || !(0.1..=1000.0).contains(&span_m) {
        return Err(PyValueError::new_err("render needs 1 <= width, height <= 4096 and 0.1 <= span_m <= 1000"));
    }
    let px = guarded("render", || crate::task::render::render(e, width, height, span_m))?;
    px.into_pyarray(py).reshape([height, width, 3])
}

fn values<'py>(py: Python<'py>, vs: &[Value]) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for v in vs {
        let d = PyDict::new(py);
        d.set_item("name", v.name)?;
        d.set_item("label", &v.label)?;
        d.set_item("index", v.index)?;
        d.set_item("station_m", v.station_m)?;
        d.set_item("unit", v.unit)?;
        d.set_item("doc", v.doc)?;
        d.set_item("low", v.low)?;
        d.set_item("high", v.high)?;
        list.append(d)?;
    }
    Ok(list)
}

/// The env's interface for a config, without building an env: every observation, action and
/// info entry with its name, unit and bounds or dtype, and the task's constants.
#[pyfunction]
fn env_spec<'py>(py: Python<'py>, config_json: &str) -> PyResult<Bound<'py, PyDict>> {
    let task = task(config_json)?;
    let s = &task.spec;
    let d = PyDict::new(py);
    d.set_item("observation", values(py, &s.observation())?)?;
    d.set_item("observation_names", s.observation_names())?;
    d.set_item("action", values(py, &s.action())?)?;
    let info = PyList::empty(py);
    for e in &INFO {
        let dtype = match e.dtype {
            Dtype::Bool => "bool",
            Dtype::Int => "int64",
            Dtype::Float => "float64",
        };
        info.append((e.name, dtype, e.unit, e.doc))?;
    }
    d.set_item("info", info)?;
    d.set_item("env_step_s", s.env_step_s)?;
    d.set_item("max_episode_steps", s.max_episode_steps)?;
    d.set_item("stations_m", s.stations_m.clone())?;
    d.set_item("n_joints", s.n_joints)?;
    d.set_item("theta_min_rad", task.theta_min)?;
    d.set_item("passable_half_width_m", task.passable_half_width)?;
    Ok(d)
}

/// Validates an env config (no env built) and returns it as JSON with every default filled.
#[pyfunction]
fn env_config(config_json: &str) -> PyResult<String> {
    let task = task(config_json)?;
    Ok(serde_json::to_string(&task.cfg).expect("configs serialise"))
}

/// The bytes a batch of `num_envs` envs of a config allocates, as the memory budget estimates.
#[pyfunction]
fn memory_estimate(config_json: &str, num_envs: usize) -> PyResult<f64> {
    Ok(parse_env_config(config_json)?.estimate().bytes(num_envs))
}

/// The passability certificate of the env config's gallery (a random one drawn with `seed`)
/// for its formation, on the lattice `check_json` (see `plan::certificate`), as JSON.
#[pyfunction]
fn check_gallery(py: Python<'_>, config_json: &str, check_json: &str, seed: u64) -> PyResult<String> {
    use rand::SeedableRng;
    let task = task(config_json)?;
    let check: CheckConfig = from_json(check_json, "check").map_err(config_error)?;
    let mut course = std::sync::Arc::new(Course::paper());
    let cert = py.detach(|| {
        guarded("check_gallery", || {
            task.courses.draw_into(&mut rand::rngs::StdRng::seed_from_u64(seed), &mut course);
            certify(&course, &Formation::of(&task), &check)
        })
    })?;
    Ok(serde_json::to_string(&cert.map_err(config_error)?).expect("certificates serialise"))
}

/// The core's constants that Python reports: the generator's family names, the reach of the
/// clearance queries (m) and the largest gallery pool.
#[pyfunction]
fn constants(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("families", FAMILY_NAMES.to_vec())?;
    d.set_item("query_reach_m", QUERY_REACH)?;
    d.set_item("max_pool", MAX_POOL)?;
    Ok(d)
}

/// The named formations as `{name: linkage JSON}`.
#[pyfunction]
fn named_linkages(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for name in LINKAGE_NAMES {
        d.set_item(name, serde_json::to_string(&named_linkage(name)).expect("linkages serialise"))?;
    }
    Ok(d)
}

/// The paper's gallery schedule, Eqs. (13) and (15): speed (m/s) and θ keyframes `[t_s, deg]`.
#[pyfunction]
fn paper_schedule(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("speed_mps", PAPER_SPEED_MPS)?;
    d.set_item("theta_keyframes_deg", paper_theta_keyframes())?;
    Ok(d)
}

/// One gallery episode (the core of `vl_gym.GalleryEnv`).
#[pyclass(module = "vl_gym._core", name = "GalleryEnv")]
struct PyGalleryEnv {
    env: GalleryEnv,
}

#[pymethods]
impl PyGalleryEnv {
    #[new]
    #[pyo3(signature = (config_json, seed=None))]
    fn new(config_json: &str, seed: Option<u64>) -> PyResult<Self> {
        let cfg = parse_env_config(config_json)?;
        Ok(Self { env: guarded("GalleryEnv()", || GalleryEnv::new(cfg, seed))?.map_err(config_error)? })
    }

    #[getter]
    fn observation_dim(&self) -> usize {
        self.env.observation_dim()
    }
    #[getter]
    fn action_dim(&self) -> usize {
        self.env.action_dim()
    }
    fn half_span(&self, theta: f64) -> f64 {
        self.env.task().half_span(theta)
    }

    /// Resets into `obs`/`info`; `gallery_json` is a course config for this episode only.
    #[pyo3(signature = (obs, info, seed=None, gallery_json=None))]
    fn reset(
        &mut self,
        mut obs: PyReadwriteArray1<f32>,
        mut info: PyReadwriteArray1<f64>,
        seed: Option<u64>,
        gallery_json: Option<&str>,
    ) -> PyResult<()> {
        let course = parse_course(gallery_json)?;
        let task = self.env.task().clone();
        let source = guarded("reset", || course.map(|c| task.course_source(&c)).transpose())?.map_err(config_error)?;
        let o = slice_mut!(obs, "obs", self.env.observation_dim());
        let i = slice_mut!(info, "info", INFO_KEYS.len());
        guarded("reset", || self.env.reset(seed, source.as_ref(), o, i))
    }

    /// Steps into `obs`/`info`; returns (reward, terminated, truncated).
    fn step(
        &mut self,
        action: PyReadonlyArray1<f32>,
        mut obs: PyReadwriteArray1<f32>,
        mut info: PyReadwriteArray1<f64>,
    ) -> PyResult<(f64, bool, bool)> {
        let a = action.as_slice().map_err(|_| PyValueError::new_err("action must be contiguous"))?;
        let o = slice_mut!(obs, "obs", self.env.observation_dim());
        let i = slice_mut!(info, "info", INFO_KEYS.len());
        let r = guarded("step", || self.env.step(a, o, i))?.map_err(step_error)?;
        Ok((r.reward, r.terminated, r.truncated))
    }

    fn course<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        course_dict(py, self.env.course())
    }
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        state_dict(py, &self.env)
    }
    #[pyo3(signature = (step_m=0.02, reach_m=3.0))]
    fn corridor<'py>(&self, py: Python<'py>, step_m: f64, reach_m: f64) -> PyResult<Bound<'py, PyDict>> {
        corridor_dict(py, self.env.course(), step_m, reach_m)
    }
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: usize,
        height: usize,
        span_m: f64,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        render_array(py, &self.env, width, height, span_m)
    }
}

/// A batch of gallery episodes (the core of `vl_gym.GalleryVectorEnv`).
#[pyclass(module = "vl_gym._core", name = "VecEnv")]
struct PyVecEnv {
    inner: VecEnv,
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (config_json, num_envs, num_threads=0, autoreset_mode="next_step"))]
    fn new(config_json: &str, num_envs: usize, num_threads: usize, autoreset_mode: &str) -> PyResult<Self> {
        let mode = AutoresetMode::parse(autoreset_mode).map_err(config_error)?;
        let cfg = parse_env_config(config_json)?;
        Ok(Self {
            inner: guarded("VecEnv()", || VecEnv::new(&cfg, num_envs, num_threads, mode))?.map_err(config_error)?,
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }
    #[getter]
    fn num_threads(&self) -> usize {
        self.inner.threads()
    }
    #[getter]
    fn observation_dim(&self) -> usize {
        self.inner.observation_dim()
    }
    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.action_dim()
    }

    /// Resets where `mask` is true (all if None); `seeds[i]` seeds sub-env i; `gallery_json`
    /// replaces the course of every reset sub-env for this episode.
    #[pyo3(signature = (seeds, obs, info, mask=None, gallery_json=None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seeds: Vec<Option<u64>>,
        mut obs: PyReadwriteArray2<f32>,
        mut info: PyReadwriteArray2<f64>,
        mask: Option<PyReadonlyArray1<bool>>,
        gallery_json: Option<&str>,
    ) -> PyResult<()> {
        let course = parse_course(gallery_json)?;
        let (b, od, id) = (self.inner.num_envs(), self.inner.observation_dim(), self.inner.info_dim());
        let m = mask
            .as_ref()
            .map(|m| m.as_slice())
            .transpose()
            .map_err(|_| PyValueError::new_err("reset_mask must be contiguous"))?;
        let o = slice_mut!(obs, "obs", b * od);
        let inf = slice_mut!(info, "info", b * id);
        let inner = &mut self.inner;
        py.detach(|| guarded("reset", || inner.reset(&seeds, m, course.as_ref(), o, inf)))?.map_err(config_error)
    }

    /// From now on, resets that name no gallery (autoresets included) draw from
    /// `gallery_json` (None: the config's again).
    #[pyo3(signature = (gallery_json=None))]
    fn set_courses(&mut self, gallery_json: Option<&str>) -> PyResult<()> {
        let course = parse_course(gallery_json)?;
        guarded("set_courses", || self.inner.set_courses(course.as_ref()))?.map_err(config_error)
    }

    /// Steps all sub-envs (GIL released), writing into the given buffers.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<f32>,
        mut obs: PyReadwriteArray2<f32>,
        mut rewards: PyReadwriteArray1<f64>,
        mut terminated: PyReadwriteArray1<bool>,
        mut truncated: PyReadwriteArray1<bool>,
        mut info: PyReadwriteArray2<f64>,
        mut final_obs: PyReadwriteArray2<f32>,
        mut final_info: PyReadwriteArray2<f64>,
        mut has_final: PyReadwriteArray1<bool>,
    ) -> PyResult<()> {
        let (b, od, id) = (self.inner.num_envs(), self.inner.observation_dim(), self.inner.info_dim());
        let a = actions.as_slice().map_err(|_| PyValueError::new_err("actions must be C-contiguous"))?;
        let out = StepBuffers {
            obs: slice_mut!(obs, "obs", b * od),
            rewards: slice_mut!(rewards, "rewards", b),
            terminated: slice_mut!(terminated, "terminated", b),
            truncated: slice_mut!(truncated, "truncated", b),
            info: slice_mut!(info, "info", b * id),
            final_obs: slice_mut!(final_obs, "final_obs", b * od),
            final_info: slice_mut!(final_info, "final_info", b * id),
            has_final: slice_mut!(has_final, "has_final", b),
        };
        let inner = &mut self.inner;
        py.detach(|| guarded("step", || inner.step(a, out)))?.map_err(step_error)
    }

    fn course<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyDict>> {
        course_dict(py, self.env(index)?.course())
    }
    fn state<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyDict>> {
        state_dict(py, self.env(index)?)
    }
    #[pyo3(signature = (index, step_m=0.02, reach_m=3.0))]
    fn corridor<'py>(&self, py: Python<'py>, index: usize, step_m: f64, reach_m: f64) -> PyResult<Bound<'py, PyDict>> {
        corridor_dict(py, self.env(index)?.course(), step_m, reach_m)
    }
    fn render<'py>(
        &self,
        py: Python<'py>,
        index: usize,
        width: usize,
        height: usize,
        span_m: f64,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        render_array(py, self.env(index)?, width, height, span_m)
    }
}

impl PyVecEnv {
    fn env(&self, i: usize) -> PyResult<&GalleryEnv> {
        self.inner.envs().get(i).ok_or_else(|| {
            PyValueError::new_err(format!("env index {i} out of range for {} envs", self.inner.num_envs()))
        })
    }
}

/// An analytic planner for the envs of one config (the core of `vl_gym.baselines`).
#[pyclass(module = "vl_gym._core", name = "Planner")]
struct PyPlanner {
    inner: Planner,
}

#[pymethods]
impl PyPlanner {
    /// `kind` is "paper", "geometric", "centreline" or "oracle"; `settings_json` its settings (an object).
    #[new]
    #[pyo3(signature = (config_json, kind, settings_json="{}"))]
    fn new(config_json: &str, kind: &str, settings_json: &str) -> PyResult<Self> {
        let task = task(config_json)?;
        Ok(Self { inner: guarded("Planner()", || Planner::new(&task, kind, settings_json))?.map_err(config_error)? })
    }

    /// Its settings as JSON, every key with its value.
    #[getter]
    fn settings_json(&self) -> String {
        self.inner.settings_json()
    }

    /// Whether `act` needs the env the observations come from.
    #[getter]
    fn needs_env(&self) -> bool {
        self.inner.needs_envs()
    }

    /// Actions [B, act_dim] (float32) for observations [B, obs_dim] (float64), row i from sub-env
    /// i of `env` (a core `GalleryEnv` or `VecEnv`), shared between its threads, GIL released;
    /// with `active` [B] (bool), only its rows (the others: zeros, not planned).
    #[pyo3(signature = (obs, env=None, active=None))]
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f64>,
        env: Option<&Bound<'py, PyAny>>,
        active: Option<PyReadonlyArray1<'py, bool>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let active = active.as_ref().map(|m| m.as_slice()).transpose();
        let active = active.map_err(|_| PyValueError::new_err("active must be contiguous"))?;
        let (rows, od, ad) = (obs.shape()[0], self.inner.layout().obs_dim, self.inner.layout().act_dim);
        if obs.shape()[1] != od {
            return Err(PyValueError::new_err(format!(
                "observation has shape ({rows}, {}), expected (B, {od}) for this env",
                obs.shape()[1]
            )));
        }
        let o = obs.as_slice().map_err(|_| PyValueError::new_err("observation must be C-contiguous"))?;
        let out = PyArray2::<f32>::zeros(py, [rows, ad], false);
        {
            let mut w = out.readwrite();
            let a = w.as_slice_mut().expect("a new array is contiguous");
            let inner = &mut self.inner;
            let done = match env {
                None => py.detach(|| guarded("planner", || inner.act(o, None, active, a)))?,
                Some(e) => {
                    if let Ok(mut v) = e.extract::<PyRefMut<'_, PyVecEnv>>() {
                        let vec = &mut v.inner;
                        py.detach(|| guarded("planner", || inner.act_vec(o, vec, active, a)))?
                    } else if let Ok(g) = e.extract::<PyRef<'_, PyGalleryEnv>>() {
                        let envs = std::slice::from_ref(&g.env);
                        py.detach(|| guarded("planner", || inner.act(o, Some(envs), active, a)))?
                    } else {
                        return Err(PyTypeError::new_err("env must be a vl_gym core GalleryEnv or VecEnv"));
                    }
                }
            };
            done.map_err(config_error)?;
        }
        Ok(out)
    }
}

/// A validated scenario from TOML or JSON text.
fn scenario(text: &str, format: &str) -> PyResult<Scenario> {
    let cfg = parse(text, format)?;
    guarded("scenario", || Scenario::new(cfg))?.map_err(config_error)
}

fn parse(text: &str, format: &str) -> PyResult<ScenarioConfig> {
    match format {
        "toml" => ScenarioConfig::from_toml(text),
        "json" => ScenarioConfig::from_json(text),
        other => Err(ConfigError::new("format", format!("must be 'toml' or 'json', got '{other}'"))),
    }
    .map_err(config_error)
}

/// Validates a scenario config and returns it as JSON with every default filled in.
#[pyfunction]
fn load_scenario(text: &str, format: &str) -> PyResult<String> {
    let sc = scenario(text, format)?;
    Ok(serde_json::to_string(sc.config()).expect("configs serialise"))
}

/// Runs a scenario; returns a dict of numpy arrays plus `metrics_json` and `config_json`.
#[pyfunction]
fn run_scenario<'py>(py: Python<'py>, text: &str, format: &str) -> PyResult<Bound<'py, PyDict>> {
    let sc = scenario(text, format)?;
    let out = PyDict::new(py);
    let tr = match sc.policy_model() {
        None => py.detach(|| guarded("run_scenario", || sc.run()))?,
        Some(path) => {
            let (tr, env) = fly_policy_scenario(py, &sc, path)?;
            out.set_item("env_config_json", serde_json::to_string(&env).expect("configs serialise"))?;
            tr
        }
    };
    let (t, n, k) = (tr.t.len(), tr.n, tr.k);
    let put = |name: &str, v: Vec<f64>, shape: &[usize]| -> PyResult<()> {
        out.set_item(name, v.into_pyarray(py).reshape(shape)?)
    };
    put("positions", tr.positions, &[t, n, 2])?;
    put("placeholders", tr.placeholders, &[t, n, 2])?;
    put("pose_desired", tr.pose_desired, &[t, 3])?;
    put("pose_commanded", tr.pose_commanded, &[t, 3])?;
    put("pose_fitted", tr.pose_fitted, &[t, 3])?;
    put("link_frames", tr.link_frames, &[t, k, 3])?;
    put("theta_desired", tr.theta_desired, &[t, k - 1])?;
    put("theta_real", tr.theta_real, &[t, k - 1])?;
    put("clearance", tr.clearance, &[t, n])?;
    out.set_item("t", tr.t.into_pyarray(py))?;
    out.set_item("tracking_max", tr.tracking_max.into_pyarray(py))?;
    out.set_item("tracking_mean", tr.tracking_mean.into_pyarray(py))?;
    out.set_item("formation_error", tr.formation_error.into_pyarray(py))?;
    out.set_item("attitude_error", tr.attitude_error.into_pyarray(py))?;
    out.set_item("min_clearance", tr.min_clearance.into_pyarray(py))?;
    out.set_item("wall_collisions", tr.wall_collisions.into_pyarray(py))?;
    out.set_item("agent_collisions", tr.agent_collisions.into_pyarray(py))?;
    out.set_item("lead_limited", tr.lead_limited.into_pyarray(py))?;
    out.set_item("coverage", tr.coverage.into_pyarray(py))?;
    out.set_item("past_exit", tr.past_exit.into_pyarray(py))?;
    let links: Vec<Vec<usize>> = sc.linkage().links().iter().map(|l| l.agents.clone()).collect();
    out.set_item("links", links)?;
    let walls: Vec<Vec<[f64; 2]>> =
        sc.gallery().walls().iter().map(|w| w.points().iter().map(|p| [p.x, p.y]).collect()).collect();
    out.set_item("walls", walls)?;
    out.set_item("metrics_json", serde_json::to_string(&tr.metrics).expect("metrics serialise"))?;
    out.set_item("config_json", serde_json::to_string(sc.config()).expect("configs serialise"))?;
    Ok(out)
}

/// A policy's scenario flown by the exported policy at `path`, the GIL released: the run and
/// the env config it flew.
fn fly_policy_scenario(py: Python<'_>, sc: &Scenario, path: &str) -> PyResult<(Trajectory, EnvConfig)> {
    let policy = crate::plan::policy::OnnxPolicy::load(path, "schedule.model").map_err(config_error)?;
    py.detach(|| guarded("run_scenario", || policy.fly_scenario(sc)))?.map_err(config_error)
}

/// The actions of the exported policy at `path` (`vl-gym export`) for each row of `obs`, run by
/// the simulator's reader of it, the GIL released.
#[pyfunction]
fn onnx_actions<'py>(
    py: Python<'py>,
    path: &str,
    obs: PyReadonlyArray2<'py, f32>,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let policy = crate::plan::policy::OnnxPolicy::load(path, "model").map_err(config_error)?;
    let (n_obs, n_act) = policy.sizes();
    let obs = obs.as_array();
    if obs.ncols() != n_obs {
        return Err(PyValueError::new_err(format!("obs: expected rows of {n_obs} observations, got {}", obs.ncols())));
    }
    let rows: Vec<f32> = obs.iter().copied().collect();
    let mut out = vec![0f32; obs.nrows() * n_act];
    py.detach(|| rows.chunks(n_obs).zip(out.chunks_mut(n_act)).try_for_each(|(o, a)| policy.act(o, a)))
        .map_err(config_error)?;
    out.into_pyarray(py).reshape([obs.nrows(), n_act])
}

/// One episode of the env `config_json` from `seed` flown by the exported policy at `path`, in
/// Rust (env and graph), the GIL released: `{"obs": rows, "actions": rows, "terminated"}`.
#[pyfunction]
fn onnx_flight<'py>(py: Python<'py>, path: &str, config_json: &str, seed: u64) -> PyResult<Bound<'py, PyDict>> {
    let policy = crate::plan::policy::OnnxPolicy::load(path, "model").map_err(config_error)?;
    let mut env = GalleryEnv::new(parse_env_config(config_json)?, None).map_err(config_error)?;
    let flight = py.detach(|| guarded("flight", || policy.fly(&mut env, Some(seed))))?.map_err(config_error)?;
    let (n_obs, n_act) = policy.sizes();
    let steps = flight.actions.len() / n_act;
    let d = PyDict::new(py);
    d.set_item("obs", flight.obs.into_pyarray(py).reshape([steps + 1, n_obs])?)?;
    d.set_item("actions", flight.actions.into_pyarray(py).reshape([steps, n_act])?)?;
    d.set_item("terminated", flight.terminated)?;
    Ok(d)
}

/// The built-in scenarios as `{name: toml_text}`, in the paper's order.
#[pyfunction]
fn builtin_scenarios(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for (name, text) in BUILTIN_SCENARIOS {
        d.set_item(name, text)?;
    }
    Ok(d)
}

/// The hand-designed suite as `{name: description}`.
#[pyfunction]
fn suite_galleries(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for (name, _) in SUITE {
        d.set_item(name, suite_gallery(name).map_err(config_error)?.description)?;
    }
    Ok(d)
}

/// The gallery env's default config as JSON.
#[pyfunction]
fn default_env_config() -> String {
    serde_json::to_string(&EnvConfig::default()).expect("configs serialise")
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ConfigError", m.py().get_type::<PyConfigError>())?;
    m.add_function(wrap_pyfunction!(load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(default_env_config, m)?)?;
    m.add_function(wrap_pyfunction!(env_config, m)?)?;
    m.add_function(wrap_pyfunction!(env_spec, m)?)?;
    m.add_function(wrap_pyfunction!(memory_estimate, m)?)?;
    m.add_function(wrap_pyfunction!(constants, m)?)?;
    m.add_function(wrap_pyfunction!(check_gallery, m)?)?;
    m.add_function(wrap_pyfunction!(named_linkages, m)?)?;
    m.add_function(wrap_pyfunction!(paper_schedule, m)?)?;
    m.add_function(wrap_pyfunction!(suite_galleries, m)?)?;
    m.add_function(wrap_pyfunction!(onnx_actions, m)?)?;
    m.add_function(wrap_pyfunction!(onnx_flight, m)?)?;
    m.add("INFO_KEYS", INFO_KEYS.to_vec())?;
    m.add_class::<PyGalleryEnv>()?;
    m.add_class::<PyVecEnv>()?;
    m.add_class::<PyPlanner>()?;
    Ok(())
}
