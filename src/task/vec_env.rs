//! MANY gallery episodes: B [`GalleryEnv`]s stepped in parallel, on the calling thread and
//! worker threads (see [`workers`](crate::task::workers)), writing into caller-owned buffers (no
//! allocation per step), with Gymnasium's autoreset modes.
//!
//! Every env has its own RNG, so results are bit-identical whatever the thread count.

use crate::error::{ConfigError, Result};
use crate::task::config::EnvConfig;
use crate::task::env::{GalleryEnv, StepError, Task, check_action};
use crate::task::spec::INFO_KEYS;
use crate::world::config::CourseConfig;
use std::sync::Arc;
use crate::task::workers::{Workers, for_each_shared};

/// When a finished sub-env starts its next episode (Gymnasium's `AutoresetMode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AutoresetMode {
    /// On the step after the one that ended it: that step returns the first observation,
    /// reward 0 and no termination.
    NextStep,
    /// Within the step that ended it: the final observation and info go to `final_*`.
    SameStep,
    /// Never: the caller resets finished envs with a mask.
    Disabled,
}

impl AutoresetMode {
    /// Parses Gymnasium's string values `next_step`, `same_step` and `disabled`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "next_step" | "NextStep" => Ok(Self::NextStep),
            "same_step" | "SameStep" => Ok(Self::SameStep),
            "disabled" | "Disabled" => Ok(Self::Disabled),
            other => Err(ConfigError::new(
                "autoreset_mode",
                format!("must be 'next_step', 'same_step' or 'disabled', got '{other}'"),
            )),
        }
    }
}

/// Output buffers of one batch step, B rows each; `final_obs`/`final_info`/`has_final` are
/// written only in SAME_STEP mode where an episode ended.
pub struct StepBuffers<'a> {
    /// `[B, obs_dim]`
    pub obs: &'a mut [f32],
    /// `[B]`
    pub rewards: &'a mut [f64],
    /// `[B]`
    pub terminated: &'a mut [bool],
    /// `[B]`
    pub truncated: &'a mut [bool],
    /// `[B, info_dim]`
    pub info: &'a mut [f64],
    /// `[B, obs_dim]`
    pub final_obs: &'a mut [f32],
    /// `[B, info_dim]`
    pub final_info: &'a mut [f64],
    /// `[B]`
    pub has_final: &'a mut [bool],
}

/// A batch of gallery environments.
pub struct VecEnv {
    envs: Vec<GalleryEnv>,
    /// Threads stepping the batch: the caller and `threads - 1` workers.
    threads: usize,
    workers: Option<Workers>,
    mode: AutoresetMode,
    /// Sub-envs whose episode ended on the previous step (NEXT_STEP) or that need a reset.
    done: Vec<bool>,
    obs_dim: usize,
    act_dim: usize,
    started: bool,
}

impl VecEnv {
    /// `num_envs` copies of `cfg`, stepped by `threads` threads, the calling one included
    /// (0: one per core; threads beyond one per core are not started, as threads sharing a
    /// core only take turns).
    pub fn new(cfg: &EnvConfig, num_envs: usize, threads: usize, mode: AutoresetMode) -> Result<Self> {
        if num_envs == 0 {
            return Err(ConfigError::new("num_envs", "must be >= 1"));
        }
        let task = Arc::new(Task::new(cfg.clone())?);
        let envs: Vec<GalleryEnv> = (0..num_envs).map(|_| GalleryEnv::with_task(task.clone(), None)).collect();
        let threads = if threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { threads };
        let workers = (threads > 1)
            .then(|| Workers::new(threads - 1))
            .transpose()
            .map_err(|e| ConfigError::new("num_threads", format!("cannot start {} worker threads: {e}", threads - 1)))?;
        let (obs_dim, act_dim) = (envs[0].observation_dim(), envs[0].action_dim());
        Ok(Self { envs, threads, workers, mode, done: vec![true; num_envs], obs_dim, act_dim, started: false })
    }

    /// Number of sub-envs B.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Observation length per sub-env.
    pub fn observation_dim(&self) -> usize {
        self.obs_dim
    }

    /// Action length per sub-env.
    pub fn action_dim(&self) -> usize {
        self.act_dim
    }

    /// Info entries per sub-env ([`INFO_KEYS`]).
    pub fn info_dim(&self) -> usize {
        INFO_KEYS.len()
    }

    /// Threads asked for, the calling thread included (no more than one per core run).
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// The autoreset mode.
    pub fn mode(&self) -> AutoresetMode {
        self.mode
    }

    /// The sub-envs (for rendering and inspection).
    pub fn envs(&self) -> &[GalleryEnv] {
        &self.envs
    }

    /// Resets the sub-envs where `mask` is true (all if `None`), seeding sub-env i with
    /// `seeds[i]` when given; `course` replaces the configured courses of the reset sub-envs
    /// for this episode (random ones drawn from each sub-env's reseeded RNG). Rows of the
    /// other sub-envs are left untouched. A bad `course` or a wrong length is an error that
    /// changes nothing.
    pub fn reset(
        &mut self,
        seeds: &[Option<u64>],
        mask: Option<&[bool]>,
        course: Option<&CourseConfig>,
        obs: &mut [f32],
        info: &mut [f64],
    ) -> Result<()> {
        let b = self.envs.len();
        if seeds.len() != b {
            return Err(ConfigError::new("seed", format!("has {} entries, expected {b}", seeds.len())));
        }
        if let Some(m) = mask.filter(|m| m.len() != b) {
            return Err(ConfigError::new("reset_mask", format!("has {} entries, expected {b}", m.len())));
        }
        let source = course.map(|c| self.envs[0].task().course_source(c)).transpose()?;
        let (od, id) = (self.obs_dim, INFO_KEYS.len());
        let rows = self.envs.iter_mut().zip(obs.chunks_mut(od)).zip(info.chunks_mut(id)).zip(self.done.iter_mut());
        for_each_shared(self.workers.as_mut(), rows.enumerate(), |(i, (((env, o), inf), d))| {
            if mask.is_none_or(|m| m[i]) {
                env.reset(seeds[i], source.as_ref(), o, inf);
                *d = false;
            }
        });
        self.started = true;
        Ok(())
    }

    /// Steps every sub-env with its row of `actions` [B, act_dim]. All actions are checked
    /// first; on an error nothing changes.
    pub fn step(&mut self, actions: &[f32], out: StepBuffers<'_>) -> std::result::Result<(), StepError> {
        let (b, ad, od, id) = (self.envs.len(), self.act_dim, self.obs_dim, INFO_KEYS.len());
        if actions.len() != b * ad {
            return Err(StepError::BadAction(format!(
                "actions have {} values, expected {b} envs x {ad} = {}",
                actions.len(),
                b * ad
            )));
        }
        for (i, a) in actions.chunks(ad).enumerate() {
            check_action(a, ad).map_err(|e| StepError::BadAction(format!("env {i}: {e}")))?;
        }
        if !self.started {
            return Err(StepError::ResetNeeded("step() called before reset()".into()));
        }
        if self.mode != AutoresetMode::NextStep {
            if let Some(i) = self.done.iter().position(|&d| d) {
                return Err(StepError::ResetNeeded(format!(
                    "env {i} has ended (or was never reset) and autoreset is off in this mode; \
                     reset it with options={{'reset_mask': ...}}"
                )));
            }
        }
        let mode = self.mode;
        let StepBuffers { obs, rewards, terminated, truncated, info, final_obs, final_info, has_final } = out;
        let rows = (self.envs.iter_mut().zip(actions.chunks(ad)).zip(obs.chunks_mut(od)).zip(info.chunks_mut(id)))
            .zip(rewards.iter_mut().zip(terminated.iter_mut()).zip(truncated.iter_mut()))
            .zip(final_obs.chunks_mut(od).zip(final_info.chunks_mut(id)).zip(has_final.iter_mut()))
            .zip(self.done.iter_mut());
        // Env, action, obs, info; reward, terminated, truncated; final obs, final info, has-final; done.
        for_each_shared(self.workers.as_mut(), rows, |((((((env, a), o), inf), ((r, te), tr)), ((fo, fi), hf)), d)| {
            *hf = false;
            if *d && mode == AutoresetMode::NextStep {
                env.reset(None, None, o, inf);
                (*r, *te, *tr, *d) = (0.0, false, false, false);
                return;
            }
            let s = env.step(a, o, inf).expect("actions checked and envs reset");
            (*r, *te, *tr) = (s.reward, s.terminated, s.truncated);
            *d = s.terminated || s.truncated;
            if *d && mode == AutoresetMode::SameStep {
                fo.copy_from_slice(o);
                fi.copy_from_slice(inf);
                *hf = true;
                env.reset(None, None, o, inf);
                *d = false;
            }
        });
        Ok(())
    }

    /// Whether sub-env `i` has ended and awaits a reset.
    pub fn needs_reset(&self, i: usize) -> bool {
        self.done[i]
    }
}
