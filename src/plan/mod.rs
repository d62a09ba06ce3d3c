//! Planners over a task: the analytic baselines that the learned policies are measured
//! against, batched over a [`VecEnv`](crate::task::vec_env::VecEnv)'s envs (or one
//! [`GalleryEnv`]), reading the courses and the agents directly.
//!
//! - [`paper`]: PaperSchedule, the paper's Eqs. 13–15 replayed in time (observation only);
//! - [`geometric`]: GeometricPlanner, the largest joint angle that fits the look-ahead rays
//!   (observation only);
//! - [`centreline`]: CentreLinePlanner, the widest joint angle that fits the corridor along the
//!   centre line, with the heading on it (reads the env's course: a heuristic that sees the map);
//! - [`oracle`]: OraclePlanner, an upper bound in fact: it searches the formation's
//!   configurations for the whole course and flies the path it finds (reads the env; with
//!   `rule_first`, it flies CentreLinePlanner's rule wherever a nominal episode of it passes);
//! - [`certificate`]: whether a course can be flown at all, by a search of the formation's
//!   configurations (a course and a linkage, no env), and the search the oracle plans with;
//! - [`field`]: the distance bounds behind the search;
//! - [`policy`]: the learned planner, an exported policy flying an env or a scenario;
//! - [`onnx`]: the graphs `vl-gym export` writes, read and run.
//!
//! Every planner reads the observation's columns and writes the action's entries by name
//! ([`layout`]), so neither a position in the observation nor one in the action is written
//! here.

pub mod centreline;
pub mod certificate;
pub mod field;
pub mod geometric;
pub mod layout;
pub mod onnx;
pub mod oracle;
pub mod paper;
pub mod policy;

use crate::error::{ConfigError, Result, from_json};
use crate::task::env::{GalleryEnv, Task};
use crate::task::vec_env::VecEnv;
use crate::task::workers::{Workers, for_each_shared};
use centreline::CentreLine;
use geometric::Geometric;
use layout::Layout;
use oracle::{Oracle, Route};
use paper::Paper;

/// The planners by name.
pub const PLANNER_KINDS: [&str; 4] = ["paper", "geometric", "centreline", "oracle"];

#[derive(Clone, Debug)]
enum Kind {
    Paper(Paper),
    Geometric(Geometric),
    CentreLine(CentreLine),
    /// Boxed: its settings and caches are several times the others' size.
    Oracle(Box<Oracle>),
}

/// What a planner that reads the course keeps of each env's episode.
#[derive(Clone, Debug)]
enum Memory {
    CentreLine(centreline::Plan),
    Oracle(Route),
}

/// A planner for the envs of one task, acting on a batch of observation rows (row i is env i's).
#[derive(Clone, Debug)]
pub struct Planner {
    layout: Layout,
    kind: Kind,
    /// The plan of each env's course, made when its episode starts.
    plans: Vec<Option<Memory>>,
}

impl Planner {
    /// The planner `kind` (one of [`PLANNER_KINDS`]) with its settings as JSON (an object;
    /// missing keys take their defaults), for `task`'s envs.
    pub fn new(task: &Task, kind: &str, settings_json: &str) -> Result<Self> {
        let layout = Layout::new(task)?;
        let kind = match kind {
            "paper" => Kind::Paper(Paper::new(from_json(settings_json, "planner")?)?),
            "geometric" => Kind::Geometric(Geometric::new(from_json(settings_json, "planner")?, &layout)?),
            "centreline" => Kind::CentreLine(CentreLine::new(from_json(settings_json, "planner")?, &layout)?),
            "oracle" => Kind::Oracle(Box::new(Oracle::new(from_json(settings_json, "planner")?, &layout, task)?)),
            other => {
                return Err(ConfigError::new(
                    "planner",
                    format!("unknown planner {other:?}; one of {}", PLANNER_KINDS.join(", ")),
                ));
            }
        };
        Ok(Self { layout, kind, plans: Vec::new() })
    }

    /// Whether it reads the envs (not only the observation).
    pub fn needs_envs(&self) -> bool {
        matches!(self.kind, Kind::CentreLine(_) | Kind::Oracle(_))
    }

    /// Its settings, every key with its value (defaults filled), as JSON.
    pub fn settings_json(&self) -> String {
        let json = match &self.kind {
            Kind::Paper(p) => serde_json::to_string(p.config()),
            Kind::Geometric(g) => serde_json::to_string(g.config()),
            Kind::CentreLine(o) => serde_json::to_string(o.config()),
            Kind::Oracle(o) => serde_json::to_string(o.config()),
        };
        json.expect("settings serialise")
    }

    /// What it reads and writes.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Actions [B, act_dim] for observations [B, obs_dim] (row i from `envs[i]`, which a
    /// planner that [needs envs](Self::needs_envs) reads). Every action entry a planner does
    /// not drive is 0. With `active`, only its rows are acted for: the others get zeros and
    /// are not planned (e.g. envs whose episode a rollout no longer counts), and plan afresh
    /// when next active.
    pub fn act(
        &mut self,
        obs: &[f64],
        envs: Option<&[GalleryEnv]>,
        active: Option<&[bool]>,
        out: &mut [f32],
    ) -> Result<()> {
        self.act_shared(obs, envs, None, active, out)
    }

    /// [`act`](Self::act) for the envs of `vec` (row i from sub-env i), shared between the
    /// threads that step them.
    pub fn act_vec(&mut self, obs: &[f64], vec: &mut VecEnv, active: Option<&[bool]>, out: &mut [f32]) -> Result<()> {
        let (envs, workers) = vec.envs_and_workers();
        self.act_shared(obs, Some(envs), workers, active, out)
    }

    fn act_shared(
        &mut self,
        obs: &[f64],
        envs: Option<&[GalleryEnv]>,
        workers: Option<&mut Workers>,
        active: Option<&[bool]>,
        out: &mut [f32],
    ) -> Result<()> {
        let (od, ad) = (self.layout.obs_dim, self.layout.act_dim);
        if obs.len() % od != 0 || obs.is_empty() {
            return Err(ConfigError::new(
                "observation",
                format!("has {} values, not a whole number of rows of {od} (this env's observation size)", obs.len()),
            ));
        }
        let rows = obs.len() / od;
        if out.len() != rows * ad {
            return Err(ConfigError::new("actions", format!("has {} values, expected {rows} x {ad}", out.len())));
        }
        if let Some(m) = active.filter(|m| m.len() != rows) {
            return Err(ConfigError::new("active", format!("has {} entries for {rows} rows", m.len())));
        }
        if let Some(i) = obs.iter().position(|v| !v.is_finite()) {
            return Err(ConfigError::new("observation", format!("value {i} is {} (must be finite)", obs[i])));
        }
        let envs: Vec<Option<&GalleryEnv>> = match envs {
            Some(e) if e.len() == rows => e.iter().map(Some).collect(),
            Some(e) => {
                return Err(ConfigError::new(
                    "observation",
                    format!("has {rows} rows for {} envs (row i is env i's observation)", e.len()),
                ));
            }
            None if self.needs_envs() => {
                return Err(ConfigError::new("env", "this planner reads its env's course: build it from the env"));
            }
            None => vec![None; rows],
        };
        self.plans.resize(rows, None);
        out.fill(0.0);
        let (lay, kind) = (&self.layout, &self.kind);
        let on = (0..rows).map(|i| active.is_none_or(|m| m[i]));
        let items = obs.chunks(od).zip(out.chunks_mut(ad)).zip(self.plans.iter_mut().zip(envs)).zip(on);
        for_each_shared(workers, items, |(((o, a), (plan, env)), on)| match kind {
            _ if !on => *plan = None,
            Kind::Paper(p) => p.act(lay, o, a),
            Kind::Geometric(g) => g.act(lay, o, a),
            Kind::CentreLine(cl) => {
                let env = env.expect("envs checked");
                if !matches!(plan, Some(Memory::CentreLine(_))) || o[lay.time] == 0.0 {
                    *plan = Some(Memory::CentreLine(cl.plan(lay, env.course())));
                }
                let Some(Memory::CentreLine(p)) = plan else { unreachable!("planned") };
                cl.act(lay, o, p, env, a);
            }
            Kind::Oracle(orc) => {
                let env = env.expect("envs checked");
                if !matches!(plan, Some(Memory::Oracle(_))) || o[lay.time] == 0.0 {
                    *plan = Some(Memory::Oracle(orc.plan(lay, env)));
                }
                let Some(Memory::Oracle(route)) = plan else { unreachable!("planned") };
                orc.act(lay, o, route, env, a);
            }
        });
        Ok(())
    }
}
