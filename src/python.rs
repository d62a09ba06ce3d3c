//! The `vl_gym._core` extension module: the only file that knows PyO3.
//!
//! It converts arguments, releases the GIL around simulation work and maps every core error
//! to `ValueError` in one place ([`value_error`]).

use crate::error::ConfigError;
use crate::scenario::{BUILTIN_SCENARIOS, Scenario, ScenarioConfig};
use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The one place core errors become Python exceptions.
fn value_error(e: ConfigError) -> PyErr {
    PyValueError::new_err(e.to_string())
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

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scenarios, m)?)?;
    Ok(())
}
