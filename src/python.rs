//! The `vl_gym._core` extension module: the only file that knows PyO3.
//!
//! It converts arguments, releases the GIL around simulation work and maps every core error
//! to `ValueError` in one place ([`value_error`]).

use crate::world::config::CourseConfig;
use crate::world::course::Course;
use crate::task::env::{ActionError, EnvConfig, GalleryEnv, INFO_KEYS};
use crate::error::ConfigError;
use crate::scenario::{BUILTIN_SCENARIOS, Scenario, ScenarioConfig};
use crate::task::vec_env::{AutoresetMode, StepBuffers, VecEnv};
use numpy::{
    IntoPyArray, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1, PyReadwriteArray2,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The one place core errors become Python exceptions.
fn value_error(e: ConfigError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn action_error(e: ActionError) -> PyErr {
    PyValueError::new_err(e.0)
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
    EnvConfig::from_json(json).map_err(value_error)
}

/// A course config from JSON, validated; errors name the key under `gallery`.
fn parse_course(json: &str) -> PyResult<CourseConfig> {
    let cfg: CourseConfig = serde_json::from_str::<serde_json::Value>(json)
        .map_err(|e| ConfigError::new("gallery", format!("invalid JSON: {e}")))
        .and_then(|v| serde_path_to_error::deserialize(v).map_err(|e| {
            ConfigError::new(format!("gallery.{}", e.path()).trim_end_matches('.'), e.into_inner().to_string())
        }))
        .map_err(value_error)?;
    if let CourseConfig::Random(r) = &cfg {
        r.validate("gallery").map_err(value_error)?;
    }
    Ok(cfg)
}

/// Resets `env` with this episode's course built from `cfg` (random ones from the env's own
/// RNG, after reseeding), exactly as a configured course would be.
fn reset_with_course(env: &mut GalleryEnv, seed: Option<u64>, cfg: &CourseConfig, obs: &mut [f32], info: &mut [f64]) -> PyResult<()> {
    if let Some(s) = seed {
        env.reseed(s);
    }
    let course = env.course_from_config(cfg).map_err(value_error)?;
    env.reset(None, Some(course), obs, info);
    Ok(())
}

fn course_dict<'py>(py: Python<'py>, c: &Course) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let walls: Vec<Vec<[f64; 2]>> =
        c.gallery.walls().iter().map(|w| w.points().iter().map(|p| [p.x, p.y]).collect()).collect();
    d.set_item("walls", walls)?;
    d.set_item("centerline", c.centerline().iter().map(|p| [p.x, p.y]).collect::<Vec<_>>())?;
    d.set_item("start_s", c.start_s)?;
    d.set_item("exit_s", c.exit_s)?;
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

fn render_array<'py>(py: Python<'py>, e: &GalleryEnv, width: usize, height: usize, span_m: f64) -> PyResult<Bound<'py, PyArray3<u8>>> {
    if !(1..=4096).contains(&width) || !(1..=4096).contains(&height) || !(0.1..=1000.0).contains(&span_m) {
        return Err(PyValueError::new_err("render needs 1 <= width, height <= 4096 and 0.1 <= span_m <= 1000"));
    }
    let px = crate::task::render::render(e, width, height, span_m);
    px.into_pyarray(py).reshape([height, width, 3])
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
        Ok(Self { env: GalleryEnv::new(parse_env_config(config_json)?, seed).map_err(value_error)? })
    }

    #[getter]
    fn observation_dim(&self) -> usize {
        self.env.observation_dim()
    }
    #[getter]
    fn action_dim(&self) -> usize {
        self.env.action_dim()
    }
    #[getter]
    fn observation_names(&self) -> Vec<String> {
        self.env.observation_names()
    }
    #[getter]
    fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        self.env.observation_bounds()
    }
    #[getter]
    fn config_json(&self) -> String {
        serde_json::to_string(self.env.config()).expect("configs serialise")
    }
    #[getter]
    fn passable_half_width(&self) -> f64 {
        self.env.passable_half_width()
    }
    fn half_span(&self, theta: f64) -> f64 {
        self.env.half_span(theta)
    }

    /// Resets into `obs`/`info`; `gallery_json` is a course config for this episode only.
    #[pyo3(signature = (obs, info, seed=None, gallery_json=None))]
    fn reset(&mut self, mut obs: PyReadwriteArray1<f32>, mut info: PyReadwriteArray1<f64>, seed: Option<u64>, gallery_json: Option<&str>) -> PyResult<()> {
        let course = gallery_json.map(parse_course).transpose()?;
        let o = slice_mut!(obs, "obs", self.env.observation_dim());
        let i = slice_mut!(info, "info", INFO_KEYS.len());
        match course {
            Some(c) => reset_with_course(&mut self.env, seed, &c, o, i)?,
            None => self.env.reset(seed, None, o, i),
        }
        Ok(())
    }

    /// Steps into `obs`/`info`; returns (reward, terminated, truncated).
    fn step(&mut self, action: PyReadonlyArray1<f32>, mut obs: PyReadwriteArray1<f32>, mut info: PyReadwriteArray1<f64>) -> PyResult<(f64, bool, bool)> {
        let a = action.as_slice().map_err(|_| PyValueError::new_err("action must be contiguous"))?;
        let o = slice_mut!(obs, "obs", self.env.observation_dim());
        let i = slice_mut!(info, "info", INFO_KEYS.len());
        let r = self.env.step(a, o, i).map_err(action_error)?;
        Ok((r.reward, r.terminated, r.truncated))
    }

    fn course<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        course_dict(py, self.env.course())
    }
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        state_dict(py, &self.env)
    }
    fn render<'py>(&self, py: Python<'py>, width: usize, height: usize, span_m: f64) -> PyResult<Bound<'py, PyArray3<u8>>> {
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
        let mode = AutoresetMode::parse(autoreset_mode).map_err(value_error)?;
        let cfg = parse_env_config(config_json)?;
        Ok(Self { inner: VecEnv::new(&cfg, num_envs, num_threads, mode).map_err(value_error)? })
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
    fn reset(&mut self, py: Python<'_>, seeds: Vec<Option<u64>>, mut obs: PyReadwriteArray2<f32>, mut info: PyReadwriteArray2<f64>, mask: Option<PyReadonlyArray1<bool>>, gallery_json: Option<&str>) -> PyResult<()> {
        let b = self.inner.num_envs();
        if seeds.len() != b {
            return Err(PyValueError::new_err(format!("seeds has {} entries, expected {b}", seeds.len())));
        }
        let (od, id) = (self.inner.observation_dim(), self.inner.info_dim());
        let m = mask.as_ref().map(|m| m.as_slice().map(|s| s.to_vec())).transpose().map_err(|_| PyValueError::new_err("reset_mask must be contiguous"))?;
        if let Some(m) = &m {
            if m.len() != b {
                return Err(PyValueError::new_err(format!("reset_mask has {} entries, expected {b}", m.len())));
            }
        }
        let o = slice_mut!(obs, "obs", b * od);
        let inf = slice_mut!(info, "info", b * id);
        match gallery_json {
            None => py.detach(|| self.inner.reset(&seeds, m.as_deref(), o, inf)),
            Some(j) => {
                let cfg = parse_course(j)?;
                for i in 0..b {
                    if m.as_ref().is_none_or(|m| m[i]) {
                        let env = &mut self.inner.envs_mut()[i];
                        reset_with_course(env, seeds[i], &cfg, &mut o[i * od..(i + 1) * od], &mut inf[i * id..(i + 1) * id])?;
                        self.inner.mark_reset(i);
                    }
                }
                self.inner.mark_started();
            }
        }
        Ok(())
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
        py.detach(|| inner.step(a, out)).map_err(action_error)
    }

    fn course<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyDict>> {
        course_dict(py, self.env(index)?.course())
    }
    fn state<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyDict>> {
        state_dict(py, self.env(index)?)
    }
    fn render<'py>(&self, py: Python<'py>, index: usize, width: usize, height: usize, span_m: f64) -> PyResult<Bound<'py, PyArray3<u8>>> {
        render_array(py, self.env(index)?, width, height, span_m)
    }
}

impl PyVecEnv {
    fn env(&self, i: usize) -> PyResult<&GalleryEnv> {
        self.inner.envs().get(i).ok_or_else(|| PyValueError::new_err(format!("env index {i} out of range for {} envs", self.inner.num_envs())))
    }
}

fn parse(text: &str, format: &str) -> PyResult<ScenarioConfig> {
    match format {
        "toml" => ScenarioConfig::from_toml(text),
        "json" => ScenarioConfig::from_json(text),
        other => Err(ConfigError::new("format", format!("must be 'toml' or 'json', got '{other}'"))),
    }
    .map_err(value_error)
}

/// Validates a scenario config and returns it as JSON with every default filled in.
#[pyfunction]
fn load_scenario(text: &str, format: &str) -> PyResult<String> {
    let sc = Scenario::new(parse(text, format)?).map_err(value_error)?;
    Ok(serde_json::to_string(sc.config()).expect("configs serialise"))
}

/// Runs a scenario; returns a dict of numpy arrays plus `metrics_json` and `config_json`.
#[pyfunction]
fn run_scenario<'py>(py: Python<'py>, text: &str, format: &str) -> PyResult<Bound<'py, PyDict>> {
    let sc = Scenario::new(parse(text, format)?).map_err(value_error)?;
    let tr = py.detach(|| sc.run());
    let (t, n, k) = (tr.t.len(), tr.n, tr.k);
    let out = PyDict::new(py);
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
    out.set_item("attitude_error", tr.attitude_error.into_pyarray(py))?;
    out.set_item("min_clearance", tr.min_clearance.into_pyarray(py))?;
    out.set_item("wall_collisions", tr.wall_collisions.into_pyarray(py))?;
    out.set_item("agent_collisions", tr.agent_collisions.into_pyarray(py))?;
    out.set_item("lead_limited", tr.lead_limited.into_pyarray(py))?;
    let links: Vec<Vec<usize>> = sc.linkage().links().iter().map(|l| l.agents.clone()).collect();
    out.set_item("links", links)?;
    let walls: Vec<Vec<[f64; 2]>> =
        sc.gallery().walls().iter().map(|w| w.points().iter().map(|p| [p.x, p.y]).collect()).collect();
    out.set_item("walls", walls)?;
    out.set_item("metrics_json", serde_json::to_string(&tr.metrics).expect("metrics serialise"))?;
    out.set_item("config_json", serde_json::to_string(sc.config()).expect("configs serialise"))?;
    Ok(out)
}

/// The built-in scenarios as `{name: toml_text}`.
#[pyfunction]
fn builtin_scenarios(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for (name, text) in BUILTIN_SCENARIOS {
        d.set_item(name, text)?;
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
    m.add_function(wrap_pyfunction!(load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(default_env_config, m)?)?;
    m.add("INFO_KEYS", INFO_KEYS.to_vec())?;
    m.add_class::<PyGalleryEnv>()?;
    m.add_class::<PyVecEnv>()?;
    Ok(())
}
