//! A learned policy in the simulator: a graph written by `vl-gym export` (raw observation rows to
//! action rows, the env config it was trained with in its metadata), run by [`super::onnx`].

use super::onnx::Graph;
use crate::error::{ConfigError, Result, from_value};
use crate::scenario::{Scenario, ScenarioConfig, Trajectory};
use crate::task::config::EnvConfig;
use crate::task::env::GalleryEnv;
use crate::task::spec::INFO;
use serde_json::{Value, json};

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

/// An exported policy.
#[derive(Debug)]
pub struct OnnxPolicy {
    graph: Graph,
    env_config: String,
}

impl OnnxPolicy {
    /// Loads `path`; errors name `key`.
    pub fn load(path: &str, key: &str) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| ConfigError::new(key, format!("cannot read {path:?}: {e}")))?;
        let mut graph = Graph::parse(&bytes)
            .map_err(|e| ConfigError::new(key, format!("cannot read the ONNX graph {path:?}: {e}")))?;
        let env_config = graph.metadata.remove(ENV_CONFIG_KEY).ok_or_else(|| {
            ConfigError::new(key, format!("{path:?} was not written by vl-gym export (no {ENV_CONFIG_KEY})"))
        })?;
        Ok(Self { graph, env_config })
    }

    /// The env config it was trained with (JSON).
    pub fn env_config(&self) -> &str {
        &self.env_config
    }

    /// Observation and action sizes.
    pub fn sizes(&self) -> (usize, usize) {
        (self.graph.n_in, self.graph.n_out)
    }

    /// The action for one observation row into `action`.
    pub fn act(&self, obs: &[f32], action: &mut [f32]) -> Result<()> {
        let out = self.graph.run(obs, 1).map_err(|e| ConfigError::new("obs", e))?;
        action.copy_from_slice(&out);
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
        let (graph_obs, graph_act) = self.sizes();
        if (n_obs, n_act) != (graph_obs, graph_act) {
            return Err(ConfigError::new(
                key,
                format!("the graph maps {graph_obs} observations to {graph_act} actions, the env {n_obs} to {n_act}"),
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
