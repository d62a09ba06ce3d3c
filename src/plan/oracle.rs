//! OraclePlanner, an upper bound in fact: before it flies a course it searches the formation's
//! configurations for the whole of it ([`super::certificate`]'s search: the tip along and across
//! the centre line, the heading off the line, the joint angle), for the path that keeps
//! `margin_m` from the walls where the course allows it (else as much as it allows), the widest
//! formation across the corridor, and then the fewest moves. A coarse lattice is tried first,
//! then the certificate's own, then the certificate itself (the widest path), so every course
//! the certificate passes has a checked path, smoothed where the smoothing keeps its clearance
//! (the lattice's steps would make every command a jolt). It flies the path by commanding,
//! each env step, the farthest point of it the reference can reach within the action limits
//! (the reference integrates an action in closed form, so the command is exact); that is the
//! fastest way along the path, slowed while the agents trail their placeholders. Where another hand moved the
//! reference (a student it teaches, action noise), it goes on from the path's nearest point, so
//! its action is one of the state, not of its own history. Without a path (a course the
//! certificate does not pass) it flies as [`super::centreline`] does.
//!
//! With `rule_first`, it flies [`super::centreline`]'s rule on every course where that rule
//! reaches the exit without a collision in a nominal episode (flown in a copy of the env's
//! task, undisturbed, before the course's first episode), and searches only the others: a
//! teacher that acts like the rule wherever the rule passes, and passes the rest as the
//! search does.

use crate::error::{ConfigError, Result, require_at_most, require_non_negative};
use crate::plan::centreline::{self, CentreLine};
use crate::plan::certificate::{
    CheckConfig, Configuration, Formation, Goal, Rates, certify, check_configurations, search_path, tip_pose,
};
use crate::plan::layout::Layout;
use crate::sim::geometry::{Vec2, wrap_angle};
use crate::task::config::RandomizeConfig;
use crate::task::env::{GalleryEnv, Task};
use crate::task::spec::INFO_KEYS;
use crate::world::build::CourseSource;
use crate::world::config::CourseConfig;
use crate::world::course::Course;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::{Arc, Mutex};

/// Fractions of a lattice move between the points the carrot tests, and bisections of the
/// last step.
const CARROT_STEPS: usize = 8;
const BISECTIONS: usize = 6;
/// Slack on the action limits when testing a carrot (relative).
const SLACK: f64 = 1e-6;
/// Half-widths of the moving averages tried on a searched path (m of arc length), widest
/// first: the lattice's steps of offset, heading and joint angle made gradual, so the commands
/// that fly it are too (a student can learn them). A smoothed path is kept if its clearance is
/// at least `KEEP` of the searched path's (or of the margin, if less); else the path as searched.
const SMOOTHING_M: [f64; 3] = [0.3, 0.15, 0.05];
const KEEP: f64 = 0.9;
/// How far off its path (m) the reference is still on it, and the moves behind and ahead of
/// the route's progress searched for the nearest point when it is not.
const ON_PATH_M: f64 = 1e-6;
const ANCHOR_BACK: f64 = 2.0;
const ANCHOR_AHEAD: f64 = 8.0;

/// OraclePlanner's settings.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct OracleConfig {
    /// Clearance beyond which paths tie and coverage decides (m). Default 0.04.
    pub margin_m: f64,
    /// What a metre of width across the corridor, kept over one slice of the lattice, is worth
    /// in seconds of flight. Default 0.5.
    pub coverage_weight: f64,
    /// What a metre off the centre line, kept over one slice of the lattice, costs in seconds
    /// of flight (the heading's offset counted at a 0.2 m lever): the path keeps to the centre
    /// line where the clearance allows. Default 0.
    pub centring_weight: f64,
    /// What stopping to fold, turn or shift costs on top of the move's time (s). Default 0.1.
    pub stop_weight: f64,
    /// The lattice tried first (keys as the certificate's `check` table). Default: steps of
    /// 0.1 m along, 0.04 m across, 10° of heading and 10° of joint angle.
    pub coarse: CheckConfig,
    /// The lattice tried next, then for the certificate's own widest path. Default: the
    /// certificate's.
    pub fine: CheckConfig,
    /// Slow down while the agents trail their placeholders. Default true.
    pub follow: bool,
    /// CentreLinePlanner's settings, to fly its rule on the courses it passes nominally and
    /// search only the others (see the module's docs). Default none: every course searched.
    pub rule_first: Option<centreline::CentreLineConfig>,
}

impl Default for OracleConfig {
    fn default() -> Self {
        let coarse = CheckConfig {
            step_s_m: 0.1,
            step_lateral_m: 0.04,
            step_heading_deg: 10.0,
            step_theta_deg: 10.0,
            ..CheckConfig::default()
        };
        Self {
            margin_m: 0.04,
            coverage_weight: 0.5,
            centring_weight: 0.0,
            stop_weight: 0.1,
            coarse,
            fine: CheckConfig::default(),
            follow: true,
            rule_first: None,
        }
    }
}

/// A course's checked path: its configurations and the tip's position (m) and world heading
/// (rad) at each.
#[derive(Debug)]
pub struct Path {
    configurations: Vec<Configuration>,
    tips: Vec<(Vec2, f64)>,
}

/// One episode's route: the course's path and how far along it the reference was last sent
/// (in moves, fractional), or the fallback's plan.
#[derive(Clone, Debug)]
pub enum Route {
    Searched { path: Arc<Path>, progress: f64 },
    Fallback(centreline::Plan),
}

/// Most courses whose paths one planner keeps (about 10 kB each).
const CACHED_PATHS: usize = 1024;

/// OraclePlanner, ready to plan.
#[derive(Clone, Debug)]
pub struct Oracle {
    cfg: OracleConfig,
    fallback: CentreLine,
    /// The formation's widest half-span (m): the lever that weighs an angle against a distance
    /// when finding the point of a path nearest the reference.
    arm: f64,
    /// The paths of the courses planned so far, by fingerprint (`None`: the fallback flies
    /// it), shared by the envs and the threads: an episode on a course already planned starts
    /// at once.
    paths: Arc<Mutex<HashMap<u64, Option<Arc<Path>>>>>,
    /// With `rule_first`: the env's task, undisturbed, that the rule is tried in.
    nominal: Option<Arc<Task>>,
}

impl Oracle {
    /// Validates `cfg` for `lay`, the layout of `task`.
    pub fn new(cfg: OracleConfig, lay: &Layout, task: &Task) -> Result<Self> {
        require_at_most("planner.margin_m", cfg.margin_m, 0.5, "m")?;
        require_non_negative("planner.coverage_weight", cfg.coverage_weight)?;
        require_non_negative("planner.centring_weight", cfg.centring_weight)?;
        require_non_negative("planner.stop_weight", cfg.stop_weight)?;
        for (key, lattice) in [("planner.coarse", &cfg.coarse), ("planner.fine", &cfg.fine)] {
            lattice.validate().map_err(|e| ConfigError::new(e.key.replacen("check", key, 1), e.reason))?;
        }
        let (fallback, nominal) = match &cfg.rule_first {
            Some(rule) => {
                let rule = CentreLine::new(rule.clone(), lay)
                    .map_err(|e| ConfigError::new(e.key.replacen("planner", "planner.rule_first", 1), e.reason))?;
                (rule, Some(Arc::new(nominal_task(task)?)))
            }
            None => {
                (CentreLine::new(centreline::CentreLineConfig { follow: cfg.follow, ..Default::default() }, lay)?, None)
            }
        };
        let arm = lay.spans.iter().copied().fold(0.0, f64::max);
        Ok(Self { cfg, fallback, arm, paths: Arc::default(), nominal })
    }

    /// Its settings.
    pub fn config(&self) -> &OracleConfig {
        &self.cfg
    }

    /// The route of `env`'s course, from its start.
    pub fn plan(&self, lay: &Layout, env: &GalleryEnv) -> Route {
        let key = env.course().fingerprint();
        let known = self.paths.lock().expect("no panic while held").get(&key).cloned();
        let path = known.unwrap_or_else(|| {
            let path = self.search(lay, env);
            let mut paths = self.paths.lock().expect("no panic while held");
            if paths.len() >= CACHED_PATHS {
                paths.clear();
            }
            paths.insert(key, path.clone());
            path
        });
        match path {
            Some(path) => Route::Searched { path, progress: 0.0 },
            None => Route::Fallback(self.fallback.plan(lay, env.course())),
        }
    }

    /// The path of `env`'s course: the first found by the coarse lattice, the fine one, then
    /// the certificate; `None` if the certificate does not pass the course, or if the rule
    /// passes it and flies first.
    fn search(&self, lay: &Layout, env: &GalleryEnv) -> Option<Arc<Path>> {
        let (course, form) = (env.course(), Formation::of(env.task()));
        if let Some(nominal) = &self.nominal
            && self.rule_passes(lay, nominal, course)
        {
            return None;
        }
        let c = &self.cfg;
        let rates = Rates { speed: lay.speed_range.1, lateral: lay.lat_max, turn: lay.turn_max, fold: lay.rate_max };
        let goal = Goal {
            cap_m: c.margin_m,
            coverage_weight: c.coverage_weight,
            centring_weight: c.centring_weight,
            stop_weight: c.stop_weight,
            rates: Some(rates),
        };
        let tries = [(&c.coarse, Some(goal)), (&c.fine, Some(goal)), (&c.fine, None)];
        tries.into_iter().find_map(|(lattice, goal)| {
            let found = match goal {
                Some(g) => search_path(course, &form, lattice, g),
                None => certify(course, &form, lattice),
            };
            // The lattices were validated with the settings, so a search fails only on size.
            let found = found.ok().filter(|c| c.passable)?;
            let keep = KEEP * found.margin_m.min(c.margin_m);
            let configurations = SMOOTHING_M
                .iter()
                .map(|&half| smoothed(&found.path, (half / lattice.step_s_m).round() as usize))
                .find(|path| check_configurations(course, &form, path, lattice.check_m).clearance_m >= keep)
                .unwrap_or(found.path);
            let tips = configurations.iter().map(|q| tip_pose(course, q)).collect();
            Some(Arc::new(Path { configurations, tips }))
        })
    }

    /// Whether the fallback's rule flies `course` in `nominal` to the exit without a collision.
    fn rule_passes(&self, lay: &Layout, nominal: &Arc<Task>, course: &Course) -> bool {
        let mut sim = GalleryEnv::with_task(nominal.clone(), Some(0));
        let (mut obs, mut info) = (vec![0f32; sim.observation_dim()], vec![0f64; INFO_KEYS.len()]);
        let (mut o, mut action) = (vec![0f64; obs.len()], vec![0f32; sim.action_dim()]);
        let at = |key: &str| INFO_KEYS.iter().position(|k| *k == key).expect("an info key");
        let (success, collisions) = (at("success"), at("collisions"));
        sim.reset(Some(0), Some(&CourseSource::Fixed(Arc::new(course.clone()))), &mut obs, &mut info);
        let plan = self.fallback.plan(lay, sim.course());
        loop {
            o.iter_mut().zip(&obs).for_each(|(o, &v)| *o = v as f64);
            action.fill(0.0);
            self.fallback.act(lay, &o, &plan, &sim, &mut action);
            let end =
                sim.step(&action, &mut obs, &mut info).expect("the rule's actions are finite, the episode running");
            if info[collisions] > 0.0 {
                return false;
            }
            if end.terminated || end.truncated {
                return info[success] > 0.0;
            }
        }
    }

    /// The action for one observation row of `env`, along `route`.
    pub fn act(&self, lay: &Layout, o: &[f64], route: &mut Route, env: &GalleryEnv, out: &mut [f32]) {
        let (path, progress) = match route {
            Route::Searched { path, progress } => (&**path, progress),
            Route::Fallback(plan) => return self.fallback.act(lay, o, plan, env, out),
        };
        let (position, heading) = env.reference();
        let theta = env.theta().first().copied().unwrap_or(PI);
        // The share of the limits the reference may use: less while the agents trail.
        let share = if self.cfg.follow { lay.follow(o, 1.0) } else { 1.0 };
        let now = (position, heading, theta);
        let (last, step) = ((path.configurations.len() - 1) as f64, 1.0 / CARROT_STEPS as f64);
        // Another hand may have moved the reference since (a student, action noise): the
        // route goes on from the nearest point of the path to where the reference is.
        *progress = path.nearest(now, *progress, self.arm);
        if *progress >= last {
            // Past the path's end (beyond the exit): straight on at the top speed.
            let cmd = Command { speed: share * lay.speed_range.1, lateral: 0.0, turn: 0.0, joint_rate: 0.0 };
            return write(lay, o, &cmd, out);
        }
        let (mut chosen, mut u) = (None, *progress);
        let feasible = |u: f64| Some(command(lay, now, path.at(u))).filter(|c| c.within(lay, share));
        while u < last {
            let next = (u + step).min(last);
            let Some(cmd) = feasible(next) else {
                // The farthest reach lies between u and next: bisected.
                let (mut lo, mut hi) = (u, next);
                for _ in 0..BISECTIONS {
                    let mid = 0.5 * (lo + hi);
                    match feasible(mid) {
                        Some(cmd) => (lo, chosen) = (mid, Some((mid, cmd))),
                        None => hi = mid,
                    }
                }
                break;
            };
            (u, chosen) = (next, Some((next, cmd)));
        }
        // Nothing within reach (a move the limits cannot make exactly, such as backing up):
        // towards the next point as far as the limits go, and on from there.
        let (u, cmd) = chosen.unwrap_or_else(|| {
            let u = (*progress + step).min(last);
            (u, command(lay, now, path.at(u)))
        });
        *progress = u;
        write(lay, o, &cmd, out);
    }
}

/// `task` undisturbed, with nothing randomised and no start noise; its courses are given
/// episode by episode (a pool's generator stands in for the pool, which is not built again).
fn nominal_task(task: &Task) -> Result<Task> {
    let mut cfg = task.cfg.clone();
    cfg.disturbances = Default::default();
    cfg.randomize = RandomizeConfig::default();
    cfg.start_noise_m = 0.0;
    if let CourseConfig::Pool { random, .. } = &cfg.gallery {
        cfg.gallery = CourseConfig::Random(random.clone());
    }
    Task::new(cfg)
}

/// `path` averaged over `k` configurations either side of each (fewer near the ends, so the
/// start and the end stay where they are).
fn smoothed(path: &[Configuration], k: usize) -> Vec<Configuration> {
    let n = path.len();
    (0..n)
        .map(|i| {
            let k = k.min(i).min(n - 1 - i);
            let window = &path[i - k..=i + k];
            let mean = |f: fn(&Configuration) -> f64| window.iter().map(f).sum::<f64>() / window.len() as f64;
            Configuration {
                s: mean(|q| q.s),
                lateral_m: mean(|q| q.lateral_m),
                heading_offset: mean(|q| q.heading_offset),
                theta: mean(|q| q.theta),
            }
        })
        .collect()
}

/// Writes `cmd` as actions (each clipped to [−1, 1]), the other joints straightened.
fn write(lay: &Layout, o: &[f64], cmd: &Command, out: &mut [f32]) {
    out[lay.speed] = lay.speed_action(cmd.speed) as f32;
    out[lay.lateral_rate] = lay.lateral_action(cmd.lateral) as f32;
    out[lay.turn] = lay.turn_action(cmd.turn) as f32;
    if let Some(&a) = lay.joint_rate.first() {
        out[a] = (cmd.joint_rate / lay.rate_max.max(1e-12)).clamp(-1.0, 1.0) as f32;
    }
    lay.straighten_others(o, out);
}

impl Path {
    /// The point of the path nearest `now` (tip position, heading and joint angle, the angles
    /// weighed by `arm` m), within `ANCHOR_BACK` moves behind and `ANCHOR_AHEAD` ahead of
    /// `from`, in steps of a carrot; `from` itself while `now` is on it.
    fn nearest(&self, now: (Vec2, f64, f64), from: f64, arm: f64) -> f64 {
        let off = |u: f64| {
            let (p, h, t) = self.at(u);
            (p - now.0).norm_squared() + arm * arm * (wrap_angle(h - now.1).powi(2) + (t - now.2).powi(2))
        };
        if off(from) < ON_PATH_M * ON_PATH_M {
            return from;
        }
        let last = (self.configurations.len() - 1) as f64;
        let (lo, hi) = ((from - ANCHOR_BACK).max(0.0), (from + ANCHOR_AHEAD).min(last));
        let steps = ((hi - lo) * CARROT_STEPS as f64).ceil() as usize;
        (0..=steps)
            .map(|k| (lo + k as f64 / CARROT_STEPS as f64).min(hi))
            .min_by(|&a, &b| off(a).total_cmp(&off(b)))
            .unwrap_or(from)
    }

    /// The tip's position, world heading and joint angle at `u` moves along the path (each
    /// move flown as the certificate's check flies it: straight, turning and folding evenly).
    fn at(&self, u: f64) -> (Vec2, f64, f64) {
        let n = self.configurations.len();
        let j = (u.floor() as usize).min(n - 1);
        let k = (j + 1).min(n - 1);
        let f = u - j as f64;
        let ((pa, ha), (pb, hb)) = (self.tips[j], self.tips[k]);
        let (ta, tb) = (self.configurations[j].theta, self.configurations[k].theta);
        (pa + f * (pb - pa), ha + f * wrap_angle(hb - ha), ta + f * (tb - ta))
    }
}

/// What one env step commands the reference, in SI units.
#[derive(Clone, Copy, Debug)]
struct Command {
    speed: f64,
    lateral: f64,
    turn: f64,
    joint_rate: f64,
}

impl Command {
    /// Whether it is within `share` of every action limit, the speed as a vector as the env
    /// limits it (forward and lateral together).
    fn within(&self, lay: &Layout, share: f64) -> bool {
        let over = |v: f64, max: f64| v.abs() > share * max * (1.0 + SLACK) + 1e-12;
        self.speed >= lay.speed_range.0 - 1e-9
            && !over(self.speed.hypot(self.lateral), lay.speed_range.1)
            && !over(self.lateral, lay.lat_max)
            && !over(self.turn, lay.turn_max)
            && !over(self.joint_rate, lay.rate_max)
    }
}

/// The command that takes the reference from `now` to `target` (tip position, heading and
/// joint angle) in one env step. The reference holds its body-frame velocity through the
/// step's simulator steps while its heading turns evenly, so its move is the velocity turned
/// by the sum of those headings: solved here as a complex division (the headings rotated one
/// step at a time, as the simulator steps do).
fn command(lay: &Layout, now: (Vec2, f64, f64), target: (Vec2, f64, f64)) -> Command {
    let (t_env, dt) = (lay.env_dt, lay.sim_dt);
    let turn = wrap_angle(target.1 - now.1) / t_env;
    let ((mut s, mut c), (sd, cd)) = (now.1.sin_cos(), (dt * turn).sin_cos());
    let (mut zx, mut zy) = (0.0, 0.0);
    for _ in 0..lay.frame_skip {
        (zx, zy) = (zx + c, zy + s);
        (s, c) = (s * cd + c * sd, c * cd - s * sd);
    }
    let d = (target.0 - now.0) / dt;
    let norm = zx * zx + zy * zy;
    let (speed, lateral) = ((d.x * zx + d.y * zy) / norm, (d.y * zx - d.x * zy) / norm);
    Command { speed, lateral, turn, joint_rate: (target.2 - now.2) / t_env }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothing_ramps_a_step_and_keeps_the_ends() {
        let q = |s: f64, lateral_m: f64| Configuration { s, lateral_m, heading_offset: 0.0, theta: PI };
        let path: Vec<_> = (0..9).map(|i| q(0.1 * i as f64, if i < 4 { 0.0 } else { 0.04 })).collect();
        let smooth = smoothed(&path, 2);
        assert_eq!((smooth[0].lateral_m, smooth[8].lateral_m), (0.0, 0.04));
        let lateral: Vec<f64> = smooth.iter().map(|q| q.lateral_m).collect();
        assert!(lateral.windows(2).all(|w| w[1] >= w[0] && w[1] - w[0] <= 0.04 / 3.0 + 1e-12), "{lateral:?}");
        assert!(smooth.iter().zip(&path).all(|(a, b)| (a.s - b.s).abs() < 1e-12));
    }
}
