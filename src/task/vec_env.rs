//! MANY gallery episodes: B [`GalleryEnv`]s stepped in parallel, on the calling thread and
//! worker threads (see [`workers`](crate::task::workers)), writing into caller-owned buffers (no
//! allocation per step), with Gymnasium's autoreset modes.
//!
//! Every env has its own RNG, so results are bit-identical whatever the thread count.

use crate::error::{ConfigError, Result};
use crate::task::config::EnvConfig;
use crate::task::env::{GalleryEnv, StepError, Task, check_action};
use crate::task::lanes::{self, LANES};
use crate::task::spec::INFO_KEYS;
use crate::task::workers::{Workers, for_each_shared};
use crate::world::build::CourseSource;
use crate::world::config::CourseConfig;
use std::sync::Arc;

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

impl<'a> StepBuffers<'a> {
    /// The buffers in groups of `g` rows (`od`, `id`: observation and info length per row).
    fn groups(self, g: usize, od: usize, id: usize) -> impl DoubleEndedIterator<Item = Self> + ExactSizeIterator {
        let Self { obs, rewards, terminated, truncated, info, final_obs, final_info, has_final } = self;
        let rows = (obs.chunks_mut(g * od).zip(info.chunks_mut(g * id)))
            .zip(rewards.chunks_mut(g).zip(terminated.chunks_mut(g)).zip(truncated.chunks_mut(g)))
            .zip(final_obs.chunks_mut(g * od).zip(final_info.chunks_mut(g * id)).zip(has_final.chunks_mut(g)));
        rows.map(|(((obs, info), ((rewards, terminated), truncated)), ((final_obs, final_info), has_final))| Self {
            obs,
            rewards,
            terminated,
            truncated,
            info,
            final_obs,
            final_info,
            has_final,
        })
    }
}

/// Owned output buffers sized for a batch, for Rust callers (Python hands in numpy arrays).
pub struct Outputs {
    /// `[B, obs_dim]`
    pub obs: Vec<f32>,
    /// `[B]`
    pub rewards: Vec<f64>,
    /// `[B]`
    pub terminated: Vec<bool>,
    /// `[B]`
    pub truncated: Vec<bool>,
    /// `[B, info_dim]`
    pub info: Vec<f64>,
    /// `[B, obs_dim]`
    pub final_obs: Vec<f32>,
    /// `[B, info_dim]`
    pub final_info: Vec<f64>,
    /// `[B]`
    pub has_final: Vec<bool>,
}

impl Outputs {
    /// Zeroed buffers for `v`.
    pub fn new(v: &VecEnv) -> Self {
        let (b, od, id) = (v.num_envs(), v.observation_dim(), v.info_dim());
        Self {
            obs: vec![0.0; b * od],
            rewards: vec![0.0; b],
            terminated: vec![false; b],
            truncated: vec![false; b],
            info: vec![0.0; b * id],
            final_obs: vec![0.0; b * od],
            final_info: vec![0.0; b * id],
            has_final: vec![false; b],
        }
    }

    /// The buffers as one step's outputs.
    pub fn buffers(&mut self) -> StepBuffers<'_> {
        StepBuffers {
            obs: &mut self.obs,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            info: &mut self.info,
            final_obs: &mut self.final_obs,
            final_info: &mut self.final_info,
            has_final: &mut self.has_final,
        }
    }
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
    /// The courses episodes are drawn from when a reset names none (`None`: the config's).
    courses: Option<CourseSource>,
    /// Whether simulator steps run in lanes of envs (see [`set_lanes`](Self::set_lanes)).
    lanes: bool,
}

impl VecEnv {
    /// `num_envs` copies of `cfg`, stepped by `threads` threads, the calling one included
    /// (0: one per core; threads beyond one per core are not started, as threads sharing a
    /// core only take turns).
    pub fn new(cfg: &EnvConfig, num_envs: usize, threads: usize, mode: AutoresetMode) -> Result<Self> {
        if num_envs == 0 {
            return Err(ConfigError::new("num_envs", "must be >= 1"));
        }
        cfg.estimate().check(num_envs, cfg.memory_budget_mb)?;
        let task = Arc::new(Task::new(cfg.clone())?);
        let envs: Vec<GalleryEnv> = (0..num_envs).map(|_| GalleryEnv::with_task(task.clone(), None)).collect();
        let threads = if threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { threads };
        let workers = (threads > 1).then(|| Workers::new(threads - 1)).transpose().map_err(|e| {
            ConfigError::new("num_threads", format!("cannot start {} worker threads: {e}", threads - 1))
        })?;
        let (obs_dim, act_dim) = (envs[0].observation_dim(), envs[0].action_dim());
        let done = vec![true; num_envs];
        Ok(Self { envs, threads, workers, mode, done, obs_dim, act_dim, started: false, courses: None, lanes: true })
    }

    /// Runs the simulator steps in lanes of [`LANES`] envs (`true`, the default) or one env at
    /// a time; the results are the same bits either way.
    pub fn set_lanes(&mut self, on: bool) {
        self.lanes = on;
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

    /// From now on, episodes that name no course of their own (autoresets included) draw
    /// from `course` (`None`: the config's again), e.g. for a curriculum. A bad `course` is an
    /// error that changes nothing; running episodes keep their course.
    pub fn set_courses(&mut self, course: Option<&CourseConfig>) -> Result<()> {
        self.courses = course.map(|c| self.envs[0].task().course_source(c)).transpose()?;
        Ok(())
    }

    /// Resets the sub-envs where `mask` is true (all if `None`), seeding sub-env i with
    /// `seeds[i]` when given; `course` replaces the configured courses (or those of
    /// [`set_courses`](Self::set_courses)) of the reset sub-envs for this episode (random ones drawn from each sub-env's reseeded RNG). Rows of the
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
        let once = course.map(|c| self.envs[0].task().course_source(c)).transpose()?;
        let source = once.as_ref().or(self.courses.as_ref());
        let (od, id) = (self.obs_dim, INFO_KEYS.len());
        let rows = self.envs.iter_mut().zip(obs.chunks_mut(od)).zip(info.chunks_mut(id)).zip(self.done.iter_mut());
        for_each_shared(self.workers.as_mut(), rows.enumerate(), |(i, (((env, o), inf), d))| {
            if mask.is_none_or(|m| m[i]) {
                env.reset(seeds[i], source, o, inf);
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
        let g = self.group_size();
        let (mode, courses, task) = (self.mode, self.courses.as_ref(), self.envs[0].task().clone());
        // Each group: its envs, their actions, their done flags and their rows of the buffers.
        let groups = self.envs.chunks_mut(g).zip(actions.chunks(g * ad)).zip(self.done.chunks_mut(g));
        for_each_shared(self.workers.as_mut(), groups.zip(out.groups(g, od, id)), |(((envs, a), d), out)| {
            let mut live = [false; LANES];
            for (l, env) in envs.iter_mut().enumerate() {
                out.has_final[l] = false;
                let (o, inf) = (&mut out.obs[l * od..(l + 1) * od], &mut out.info[l * id..(l + 1) * id]);
                if d[l] && mode == AutoresetMode::NextStep {
                    env.reset(None, courses, o, inf);
                    (out.rewards[l], out.terminated[l], out.truncated[l], d[l]) = (0.0, false, false, false);
                    continue;
                }
                env.begin_step(&a[l * ad..(l + 1) * ad]).expect("actions checked and envs reset");
                live[l] = true;
            }
            // The courses the queries after the simulator steps will read, asked for now.
            for (env, _) in envs.iter().zip(live).filter(|(_, live)| *live) {
                env.course().prefetch();
            }
            let mut group = envs.iter_mut().zip(live);
            let kins = std::array::from_fn(|_| match group.next() {
                Some((env, true)) => Some(env.kinematics().1),
                _ => None,
            });
            let tracking = lanes::periods(&task, kins);
            for (l, env) in envs.iter_mut().enumerate().filter(|&(l, _)| live[l]) {
                let (o, inf) = (&mut out.obs[l * od..(l + 1) * od], &mut out.info[l * id..(l + 1) * id]);
                let s = env.finish_step(tracking[l], o, inf);
                (out.rewards[l], out.terminated[l], out.truncated[l]) = (s.reward, s.terminated, s.truncated);
                d[l] = s.terminated || s.truncated;
                if d[l] && mode == AutoresetMode::SameStep {
                    out.final_obs[l * od..(l + 1) * od].copy_from_slice(o);
                    out.final_info[l * id..(l + 1) * id].copy_from_slice(inf);
                    out.has_final[l] = true;
                    env.reset(None, courses, o, inf);
                    d[l] = false;
                }
            }
        });
        Ok(())
    }

    /// Envs per group of a batch step: [`LANES`], their simulator steps run as lanes of one
    /// block (see [`crate::task::lanes`]), when lanes are on and every thread gets a group;
    /// else 1.
    fn group_size(&self) -> usize {
        let threads = self.workers.as_ref().map_or(1, Workers::threads);
        if self.lanes && self.envs.len() >= LANES * threads { LANES } else { 1 }
    }

    /// The envs and the threads that step them, for other work over the batch (a planner's).
    pub(crate) fn envs_and_workers(&mut self) -> (&[GalleryEnv], Option<&mut Workers>) {
        (&self.envs, self.workers.as_mut())
    }

    /// Whether sub-env `i` has ended and awaits a reset.
    pub fn needs_reset(&self, i: usize) -> bool {
        self.done[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::env::StepOutcome;
    use crate::world::course::Course;

    /// A batch with its buffers.
    struct Run {
        v: VecEnv,
        o: Outputs,
    }

    impl Run {
        fn new(cfg: &EnvConfig, b: usize, threads: usize, mode: AutoresetMode) -> Self {
            let v = VecEnv::new(cfg, b, threads, mode).unwrap();
            Self { o: Outputs::new(&v), v }
        }
        fn reset(&mut self, seeds: &[Option<u64>], mask: Option<&[bool]>) -> Result<()> {
            self.v.reset(seeds, mask, None, &mut self.o.obs, &mut self.o.info)
        }
        fn step(&mut self, actions: &[f32]) -> std::result::Result<(), StepError> {
            self.v.step(actions, self.o.buffers())
        }
        fn row(&self, i: usize) -> &[f32] {
            let od = self.v.observation_dim();
            &self.o.obs[i * od..(i + 1) * od]
        }
    }

    /// Episodes of two steps, so that every env ends on steps 2, 4, ...
    fn short() -> EnvConfig {
        EnvConfig { max_episode_steps: Some(2), ..Default::default() }
    }

    /// Action values of the default config's envs.
    fn act_dim() -> usize {
        crate::task::spec::EnvSpec::new(&EnvConfig::default(), 1).action_dim()
    }

    fn actions(b: usize, t: usize) -> Vec<f32> {
        (0..b * act_dim()).map(|k| (((k * 7 + t * 3) % 11) as f32 / 5.0) - 1.0).collect()
    }

    /// A single env stepped with the same actions: (obs, outcome) per step, resets by seed.
    fn single(cfg: &EnvConfig, seed: u64, acts: &[Vec<f32>]) -> Vec<(Vec<f32>, StepOutcome)> {
        let mut e = GalleryEnv::new(cfg.clone(), None).unwrap();
        let (mut o, mut i) = (vec![0.0; e.observation_dim()], vec![0.0; INFO_KEYS.len()]);
        e.reset(Some(seed), None, &mut o, &mut i);
        acts.iter().map(|a| e.step(a, &mut o, &mut i).map(|s| (o.clone(), s)).unwrap()).collect()
    }

    #[test]
    fn next_step_resets_on_the_step_after_the_end() {
        let cfg = short();
        let mut run = Run::new(&cfg, 3, 1, AutoresetMode::NextStep);
        run.reset(&[Some(1), Some(2), Some(3)], None).unwrap();
        let acts: Vec<Vec<f32>> = (0..2).map(|t| actions(1, t)).collect();
        let want = single(&cfg, 2, &acts);
        for (t, a) in acts.iter().enumerate() {
            run.step(&a.repeat(3)).unwrap();
            assert_eq!(
                (run.row(1), run.o.rewards[1], run.o.truncated[1]),
                (&want[t].0[..], want[t].1.reward, want[t].1.truncated)
            );
        }
        assert!(run.o.truncated.iter().all(|&t| t) && !run.o.has_final.iter().any(|&h| h));
        run.step(&actions(3, 5)).unwrap();
        // The step after the end returns the next episode's first observation, reward 0.
        assert!(
            run.o.rewards.iter().all(|&r| r == 0.0)
                && !run.o.terminated.iter().any(|&t| t)
                && !run.o.truncated.iter().any(|&t| t)
        );
        assert!(
            run.o.info.chunks(INFO_KEYS.len()).all(|i| i[INFO_KEYS.iter().position(|&k| k == "time").unwrap()] == 0.0)
        );
    }

    #[test]
    fn same_step_returns_the_final_row_and_the_next_episode() {
        let cfg = short();
        let mut run = Run::new(&cfg, 2, 2, AutoresetMode::SameStep);
        run.reset(&[Some(4), Some(5)], None).unwrap();
        let acts: Vec<Vec<f32>> = (0..2).map(|t| actions(1, t)).collect();
        let want = single(&cfg, 5, &acts);
        run.step(&acts[0].repeat(2)).unwrap();
        assert!(!run.o.has_final.iter().any(|&h| h));
        run.step(&acts[1].repeat(2)).unwrap();
        let od = run.v.observation_dim();
        assert!(run.o.has_final.iter().all(|&h| h) && run.o.truncated.iter().all(|&t| t));
        assert_eq!(&run.o.final_obs[od..], &want[1].0[..], "final observation");
        assert_ne!(run.row(1), &want[1].0[..], "the row holds the next episode");
        run.step(&actions(2, 2)).unwrap();
        assert!(!run.o.has_final.iter().any(|&h| h) && run.o.rewards.iter().all(|&r| r != 0.0));
    }

    #[test]
    fn disabled_needs_a_masked_reset_and_masks_touch_only_their_rows() {
        let mut run = Run::new(&short(), 3, 1, AutoresetMode::Disabled);
        assert!(matches!(run.step(&actions(3, 0)), Err(StepError::ResetNeeded(_))));
        run.reset(&[Some(1), Some(2), Some(3)], None).unwrap();
        run.step(&actions(3, 0)).unwrap();
        run.step(&actions(3, 1)).unwrap();
        let before = run.o.obs.clone();
        assert!(matches!(run.step(&actions(3, 2)), Err(StepError::ResetNeeded(m)) if m.contains("env 0")));
        assert_eq!(run.o.obs, before, "a refused step writes nothing");
        // Bad masks and seed lists are errors that change nothing.
        assert_eq!(run.reset(&[None; 3], Some(&[true, false])).unwrap_err().key, "reset_mask");
        assert_eq!(run.reset(&[None; 2], None).unwrap_err().key, "seed");
        assert_eq!(run.o.obs, before);
        run.reset(&[Some(9), Some(9), Some(9)], Some(&[false, true, false])).unwrap();
        let od = run.v.observation_dim();
        assert_eq!(&run.o.obs[..od], &before[..od]);
        assert_eq!(&run.o.obs[2 * od..], &before[2 * od..]);
        assert_ne!(&run.o.obs[od..2 * od], &before[od..2 * od]);
        assert!(run.v.needs_reset(0) && !run.v.needs_reset(1) && run.v.needs_reset(2));
        run.reset(&[Some(9); 3], Some(&[true, false, true])).unwrap();
        // Rows reset with the same seed start the same episode, whatever came before.
        assert_eq!(run.row(0), run.row(2));
        run.step(&actions(3, 3)).unwrap();
    }

    #[test]
    fn a_bad_course_changes_nothing() {
        let mut run = Run::new(&EnvConfig::default(), 2, 1, AutoresetMode::NextStep);
        run.reset(&[Some(1), Some(2)], None).unwrap();
        let before = run.o.obs.clone();
        let bad =
            CourseConfig::Random(crate::world::config::RandomGalleryConfig { difficulty: 2.0, ..Default::default() });
        let e = run.v.reset(&[Some(3), Some(4)], None, Some(&bad), &mut run.o.obs, &mut run.o.info).unwrap_err();
        assert_eq!(e.key, "gallery.difficulty");
        assert_eq!(run.o.obs, before);
    }

    #[test]
    fn set_courses_applies_to_autoresets_and_later_resets() {
        let paper = CourseConfig::Paper {};
        let length = |run: &Run, i: usize| run.v.envs()[i].course().length();
        let mut run = Run::new(&EnvConfig::default(), 2, 1, AutoresetMode::SameStep);
        run.reset(&[Some(1), Some(2)], None).unwrap();
        let random = length(&run, 0);
        let bad =
            CourseConfig::Random(crate::world::config::RandomGalleryConfig { difficulty: 2.0, ..Default::default() });
        assert_eq!(run.v.set_courses(Some(&bad)).unwrap_err().key, "gallery.difficulty");
        run.v.set_courses(Some(&paper)).unwrap();
        assert_eq!(length(&run, 0), random, "a running episode keeps its course");
        // Backwards at full speed: the time limit ends env 0's episode; its autoreset is the paper's.
        let stop = run.v.envs()[0].spec().action_with(&[("speed", -1.0)]).unwrap().repeat(2);
        for t in 0.. {
            run.step(&stop).unwrap();
            if run.o.has_final[0] {
                break;
            }
            assert!(t < 10_000);
        }
        let paper_length = Course::paper().length();
        assert_eq!(length(&run, 0), paper_length);
        run.v.set_courses(None).unwrap();
        run.reset(&[Some(1), Some(2)], None).unwrap();
        assert_eq!(length(&run, 0), random, "None: the config's courses again");
    }

    #[test]
    fn batched_equals_single_at_every_thread_count() {
        let cfg = EnvConfig::default();
        let b = 9;
        let acts: Vec<Vec<f32>> = (0..25).map(|t| actions(b, t)).collect();
        let mut rows = Vec::new();
        for threads in [1, 2, 4] {
            let mut run = Run::new(&cfg, b, threads, AutoresetMode::Disabled);
            run.reset(&(0..b as u64).map(|i| Some(40 + i)).collect::<Vec<_>>(), None).unwrap();
            let mut all = Vec::new();
            for a in &acts {
                if run.step(a).is_err() {
                    break;
                }
                all.push((run.o.obs.clone(), run.o.rewards.clone()));
            }
            rows.push(all);
        }
        assert!(rows.len() == 3 && rows[0] == rows[1] && rows[0] == rows[2] && !rows[0].is_empty());
        // Row i of the batch is the single env seeded 40 + i.
        for i in [0, 4, 8] {
            let ad = act_dim();
            let mine: Vec<Vec<f32>> =
                acts.iter().map(|a| a[i * ad..(i + 1) * ad].to_vec()).take(rows[0].len()).collect();
            let want = single(&cfg, 40 + i as u64, &mine);
            let od = want[0].0.len();
            for (t, (obs, r)) in rows[0].iter().enumerate() {
                assert_eq!((&obs[i * od..(i + 1) * od], r[i]), (&want[t].0[..], want[t].1.reward));
            }
        }
    }

    #[test]
    fn lanes_of_four_are_one_env_at_a_time_bit_for_bit() {
        use rand::{RngExt, SeedableRng};
        let three = crate::sim::linkage::named_linkage("3link").unwrap();
        let configs = [
            EnvConfig::default(),
            // Scattered starts held back by a tight lead: the lanes' lead-limited path.
            EnvConfig::from_json(r#"{"start_noise_m": 0.05, "controller": {"max_lead_m": 0.01, "max_lead_deg": 1}}"#)
                .unwrap(),
            EnvConfig { linkage: three, frame_skip: 3, ..Default::default() },
            // Lanes that see, hear and move differently: faults, randomised, other models.
            EnvConfig::from_json(
                r#"{"disturbances": {"localisation_noise_m": 0.01, "dropout_prob": 0.05, "broadcast_loss_prob": 0.3,
                    "broadcast_delay_s": 0.02, "velocity_noise_mps": 0.01}, "randomize": {"disturbance_scale": [0, 1]},
                    "controller": {"mode": "virtual_structure"}}"#,
            )
            .unwrap(),
            EnvConfig::from_json(r#"{"agents": {"model": "unicycle"}, "disturbances": {"dropout_prob": 0.05}}"#)
                .unwrap(),
        ];
        for (k, cfg) in configs.iter().enumerate() {
            for (threads, mode) in [(1, AutoresetMode::SameStep), (2, AutoresetMode::NextStep)] {
                // Groups of four and three, or of four, four and a lone env (stepped alone).
                let b = if threads == 1 { 7 } else { 9 };
                let runs: Vec<Run> = [true, false]
                    .map(|on| {
                        let mut run = Run::new(cfg, b, threads, mode);
                        run.v.set_lanes(on);
                        run.reset(&(0..b as u64).map(|i| Some(10 * k as u64 + i)).collect::<Vec<_>>(), None).unwrap();
                        run
                    })
                    .into();
                let [mut on, mut off] = <[Run; 2]>::try_from(runs).ok().unwrap();
                assert_eq!((on.v.group_size(), off.v.group_size()), (LANES, 1));
                let mut rng = rand::rngs::StdRng::seed_from_u64(k as u64);
                let (mut ends, mut held) = (0, 0);
                for _ in 0..120 {
                    let a: Vec<f32> = (0..b * on.v.action_dim()).map(|_| rng.random_range(-1.2..1.2)).collect();
                    on.step(&a).unwrap();
                    off.step(&a).unwrap();
                    let bits = |r: &Run| {
                        let o = &r.o;
                        let mut v: Vec<u64> = o.obs.iter().chain(&o.final_obs).map(|x| x.to_bits() as u64).collect();
                        v.extend(o.info.iter().chain(&o.final_info).chain(&o.rewards).map(|x| x.to_bits()));
                        v.extend(o.terminated.iter().chain(&o.truncated).chain(&o.has_final).map(|&f| f as u64));
                        for e in &r.v.envs {
                            v.extend(e.positions().iter().flat_map(|p| [p.x.to_bits(), p.y.to_bits()]));
                            v.extend(e.placeholders().iter().flat_map(|p| [p.x.to_bits(), p.y.to_bits()]));
                        }
                        v
                    };
                    assert!(bits(&on) == bits(&off), "config {k}, {threads} threads: groups of four and of one differ");
                    ends += on.o.terminated.iter().chain(&on.o.truncated).filter(|&&f| f).count();
                    held += on.v.envs.iter().filter(|e| e.lead_limited()).count();
                }
                assert!(ends > 0, "config {k}: episodes end and reset in the run");
                assert!(k != 1 || held > 0, "config {k}: the lead-limited path is not reached");
            }
        }
    }
}
