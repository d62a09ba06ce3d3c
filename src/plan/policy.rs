//! A learned policy in the simulator: a graph written by `vl-gym export` (raw observation rows to
//! action rows, the env config it was trained with in its metadata), run by tract, a pure-Rust
//! ONNX runtime (cargo feature `onnx`).

use crate::error::{ConfigError, Result, from_value};
use crate::scenario::{Scenario, ScenarioConfig, Trajectory};
use crate::task::config::EnvConfig;
use crate::task::env::GalleryEnv;
use crate::task::spec::INFO;
use serde_json::{Value, json};
use std::sync::Arc;
use tract_onnx::prelude::*;
use tract_onnx::tract_hir::infer::Factoid;
use tract_onnx::tract_hir::internal::DimLike;

/// The metadata key of an exported graph's env config (JSON, every key).
pub const ENV_CONFIG_KEY: &str = "vl_gym.env_config";

/// One episode flown by a policy, env step by env step.
#[derive(Clone, Debug, Default)]
pub struct Flight {
    /// Observation rows: the reset's, then one after each step.
    pub obs: Vec<f32>,
    /// Action rows, one per step.
    pub actions: Vec<f32>,
    /// Whether the episode ended with a success (not a collision or the time limit).
    pub terminated: bool,
}

/// An exported policy, optimised for one observation row at a time.
#[derive(Debug)]
pub struct OnnxPolicy {
    plan: Arc<TypedRunnableModel>,
    n_obs: usize,
    n_act: usize,
    env_config: String,
}

impl OnnxPolicy {
    /// Loads `path`; errors name `key`.
    pub fn load(path: &str, key: &str) -> Result<Self> {
        let fail = |what: &str, e: TractError| ConfigError::new(key, format!("{what} {path:?}: {e:#}"));
        let model = tract_onnx::onnx().model_for_path(path).map_err(|e| fail("cannot read the ONNX graph", e))?;
        let meta = |k: &str| model.properties.get(&format!("onnx.metadata_props.{k}"));
        let env_config = meta(ENV_CONFIG_KEY)
            .and_then(|t| t.try_as_plain_ram().ok().and_then(|v| v.to_scalar::<String>().ok().cloned()))
            .ok_or_else(|| {
                ConfigError::new(key, format!("{path:?} was not written by vl-gym export (no {ENV_CONFIG_KEY})"))
            })?;
        let input = model.input_fact(0).map_err(|e| fail("no input in", e))?;
        let n_obs = input
            .shape
            .dims()
            .nth(1)
            .and_then(|d| d.concretize())
            .and_then(|d| d.to_usize().ok())
            .ok_or_else(|| ConfigError::new(key, format!("{path:?}: the input is not [batch, observations]")))?;
        let typed = model
            .with_input_fact(0, f32::fact([1, n_obs]).into())
            .and_then(|m| m.into_optimized())
            .map_err(|e| fail("cannot optimise", e))?;
        let n_act = typed.output_fact(0).ok().and_then(|f| f.shape.as_concrete().map(|s| s[1])).unwrap_or(0);
        let plan = typed.into_runnable().map_err(|e| fail("cannot plan", e))?;
        Ok(Self { plan, n_obs, n_act, env_config })
    }

    /// The env config it was trained with (JSON).
    pub fn env_config(&self) -> &str {
        &self.env_config
    }

    /// Observation and action sizes.
    pub fn sizes(&self) -> (usize, usize) {
        (self.n_obs, self.n_act)
    }

    /// The action for one observation row into `action`.
    pub fn act(&self, obs: &[f32], action: &mut [f32]) -> Result<()> {
        let input = tract_ndarray::Array2::from_shape_vec((1, self.n_obs), obs.to_vec())
            .map_err(|e| ConfigError::new("obs", format!("expected {} observations: {e}", self.n_obs)))?;
        let out =
            self.plan.run(tvec!(input.into_tensor().into())).map_err(|e| ConfigError::new("obs", format!("{e:#}")))?;
        let view = out[0].to_plain_array_view::<f32>().map_err(|e| ConfigError::new("obs", format!("{e:#}")))?;
        action.iter_mut().zip(view.iter()).for_each(|(a, v)| *a = *v);
        Ok(())
    }

    /// Flies one episode of `env` from `seed` (its own courses) to its end; an env whose
    /// observations or actions are not the graph's is an error naming `model`.
    pub fn fly(&self, env: &mut GalleryEnv, seed: Option<u64>) -> Result<Flight> {
        let (mut obs_rows, mut actions) = (Vec::new(), Vec::new());
        let terminated = self.fly_visiting(env, seed, "model", |_, obs, action| {
            actions.extend_from_slice(action.unwrap_or_default());
            obs_rows.extend_from_slice(obs);
        })?;
        Ok(Flight { obs: obs_rows, actions, terminated })
    }

    /// The env a policy's scenario flies: the graph's env config with the scenario's world
    /// (`dt`, linkage, controller, agents, disturbances) on the paper's course, nothing
    /// randomised, no start noise, collisions not ending the episode (as a schedule's run does
    /// not stop at one) and a time limit of `duration_s`.
    pub fn scenario_env_config(&self, sc: &ScenarioConfig) -> Result<EnvConfig> {
        let bad = |e: serde_json::Error| ConfigError::new("schedule.model", format!("its env config: {e}"));
        let mut cfg: Value = serde_json::from_str(&self.env_config).map_err(bad)?;
        let table =
            cfg.as_object_mut().ok_or_else(|| ConfigError::new("schedule.model", "its env config is not a table"))?;
        let frame_skip = table.get("frame_skip").and_then(Value::as_u64).unwrap_or(10).max(1) as f64;
        let world = |v: serde_json::Result<Value>| v.expect("configs serialise");
        for (key, value) in [
            ("dt", json!(sc.dt)),
            ("linkage", world(serde_json::to_value(&sc.linkage))),
            ("controller", world(serde_json::to_value(&sc.controller))),
            ("agents", world(serde_json::to_value(&sc.agents))),
            ("disturbances", world(serde_json::to_value(&sc.disturbances))),
            ("gallery", json!({"kind": "paper"})),
            ("randomize", json!({})),
            ("start_noise_m", json!(0.0)),
            ("terminate_on_collision", json!(false)),
            ("max_episode_steps", json!((sc.duration_s / (sc.dt * frame_skip)).ceil().max(1.0) as u64)),
        ] {
            table.insert(key.into(), value);
        }
        from_value(cfg, "")
    }

    /// Flies `sc` (a scenario whose schedule is this policy): the env of
    /// [`scenario_env_config`](Self::scenario_env_config) from the scenario's seed, recorded
    /// after its reset and after every env step (every `frame_skip · dt` s) until every agent is
    /// past the exit or `duration_s` is up. Returns the run and the env config it flew.
    pub fn fly_scenario(&self, sc: &Scenario) -> Result<(Trajectory, EnvConfig)> {
        let cfg = self.scenario_env_config(sc.config())?;
        let mut env = GalleryEnv::new(cfg.clone(), None)?;
        let (n, k) = (env.linkage().n_agents(), env.linkage().k());
        let (radius, period) = (cfg.agents.radius_m, cfg.dt * cfg.frame_skip as f64);
        let mut tr = Trajectory::with_capacity(n, k, env.max_steps() + 1);
        let mut clear = vec![0.0; n];
        self.fly_visiting(&mut env, Some(sc.config().seed), "schedule.model", |env, _, _| {
            let theta = env.theta();
            let min_clear = env.course().gallery.clearances(env.positions(), radius, &mut clear);
            let t = env.elapsed_steps() as f64 * period;
            tr.record(t, env.positions(), env.controller(), &env.reference_pose(), theta, &clear, min_clear, radius);
            tr.record_course(Some(env.course()), env.positions());
        })?;
        tr.metrics = Some(sc.metrics(&tr));
        Ok((tr, cfg))
    }

    /// Flies one episode of `env` from `seed`, calling `visit(env, obs, action)` after the reset
    /// (no action) and after every step; returns whether it ended with a success. Errors name
    /// `key` (the graph's).
    fn fly_visiting(
        &self,
        env: &mut GalleryEnv,
        seed: Option<u64>,
        key: &str,
        mut visit: impl FnMut(&GalleryEnv, &[f32], Option<&[f32]>),
    ) -> Result<bool> {
        let (n_obs, n_act) = (env.observation_dim(), env.action_dim());
        if (n_obs, n_act) != (self.n_obs, self.n_act) {
            return Err(ConfigError::new(
                key,
                format!(
                    "the graph maps {} observations to {} actions, the env {n_obs} to {n_act}",
                    self.n_obs, self.n_act
                ),
            ));
        }
        let (mut obs, mut info, mut action) = (vec![0f32; n_obs], vec![0f64; INFO.len()], vec![0f32; n_act]);
        env.reset(seed, None, &mut obs, &mut info);
        visit(env, &obs, None);
        loop {
            self.act(&obs, &mut action)?;
            let out = env.step(&action, &mut obs, &mut info).map_err(|e| ConfigError::new(key, e.to_string()))?;
            visit(env, &obs, Some(&action));
            if out.terminated || out.truncated {
                return Ok(out.terminated);
            }
        }
    }
}
