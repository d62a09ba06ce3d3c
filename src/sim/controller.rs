//! One control period of the moving-in-formation algorithm (paper Table 1, §3.3), written
//! once, over L formations at a time ([`LaneBlock::control`]):
//! 1. fit the linkage to the agents the link servers see (stage A per link, stage B through
//!    the tetrahedra, or one rigid body for the virtual structure);
//! 2. move it along the reference, never leading the fitted pose by more than a set
//!    distance and angle (formation feedback);
//! 3. update the placeholders (each link server from the joint angles it heard);
//! 4. run each agent's local controller `u_i = ṗ_i^d + k_p (p_i^d − p_i)`.
//!
//! [`Controller`] is one formation's state between periods, and its period
//! ([`Controller::step`]) is a block of one lane. What has no lane form (sine, cosine,
//! arctangent, the held-back pose of a lead-limited lane, placeholders from stale joint
//! angles) runs per lane as scalar code.

// Lane loops index several arrays with one lane index.
#![allow(clippy::needless_range_loop)]

use crate::error::{Result, require_positive, require_up_to};
use crate::sim::disturbances::Sensed;
use crate::sim::geometry::{Pose2, Vec2, rigid_fit_by};
use crate::sim::lanes::{Lane, Poses, Sums, fit_linkage, fit_rows, fit_rows_seen, place, relative_frames};
use crate::sim::linkage::Linkage;
use serde::{Deserialize, Serialize};

/// How the formation is fitted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FitMode {
    /// The two-stage virtual-linkage fit (§3.3.1).
    #[default]
    Linkage,
    /// One rigid body over all agents (§4.4, k = 1), its body points redefined from the
    /// commanded joint angles whenever the shape changes.
    VirtualStructure,
}

/// Controller parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Proportional gain k_p of the local controller (1/s). Default 10.
    pub kp: f64,
    /// Most the commanded linkage position may lead the fitted one (m). Default 0.5.
    pub max_lead_m: f64,
    /// Most the commanded attitude may lead the fitted one (deg). Default 30.
    pub max_lead_deg: f64,
    /// Fit mode. Default `linkage`.
    pub mode: FitMode,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self { kp: 10.0, max_lead_m: 0.5, max_lead_deg: 30.0, mode: FitMode::Linkage }
    }
}

impl ControllerConfig {
    /// Checks every field against the time step `dt` (s).
    pub fn validate(&self, dt: f64) -> Result<()> {
        require_positive("controller.kp", self.kp)?;
        if self.kp * dt > 1.0 {
            return Err(crate::error::ConfigError::new(
                "controller.kp",
                format!("kp * dt = {} > 1 makes explicit Euler overshoot; lower kp or dt", self.kp * dt),
            ));
        }
        require_up_to("controller.max_lead_m", self.max_lead_m, 100.0, "m")?;
        require_up_to("controller.max_lead_deg", self.max_lead_deg, 180.0, "deg")
    }

    /// The most the commanded attitude may lead (rad) and its cosine (−1 when no turn is too large).
    pub fn max_lead_turn(&self) -> (f64, f64) {
        let rad = self.max_lead_deg.to_radians();
        (rad, if self.max_lead_deg >= 180.0 { -1.0 } else { rad.cos() })
    }
}

/// The controller's constants, as a period reads them.
#[derive(Clone, Copy, Debug)]
pub struct Gains {
    kp: f64,
    max_lead_m: f64,
    max_lead_rad: f64,
    cos_max_lead: f64,
    mode: FitMode,
}

impl Gains {
    /// From a validated controller config.
    pub fn new(cfg: &ControllerConfig) -> Self {
        let (max_lead_rad, cos_max_lead) = cfg.max_lead_turn();
        Self { kp: cfg.kp, max_lead_m: cfg.max_lead_m, max_lead_rad, cos_max_lead, mode: cfg.mode }
    }
}

/// What the link servers of each lane have this period, as [`Sensed`] says it (the positions
/// are already in the block).
#[derive(Clone, Copy, Debug)]
pub struct Sensing<'a, const L: usize> {
    /// Which agents each lane's link servers see (`None`: all).
    pub seen: [Option<&'a [bool]>; L],
    /// The joint angles each link server of a lane last heard, when one differs from the
    /// broadcast (`None`: all heard it).
    pub heard: [Option<&'a [Vec<f64>]>; L],
}

impl<const L: usize> Sensing<'_, L> {
    /// Every agent seen and the broadcast heard, in every lane.
    pub const PERFECT: Self = Self { seen: [None; L], heard: [None; L] };
}

/// The state of L formations of one linkage in one control period, lane `l` being formation
/// `l`. Allocated once; a formation's state between periods is loaded from and stored into a
/// [`Controller`].
#[derive(Clone, Debug)]
pub struct LaneBlock<const L: usize> {
    /// The agent positions the link servers fit (m), x and y, one row per agent.
    pub px: Vec<Lane<L>>,
    /// See `px`.
    pub py: Vec<Lane<L>>,
    /// Commanded velocities of the last period (m/s).
    pub ux: Vec<Lane<L>>,
    /// See `ux`.
    pub uy: Vec<Lane<L>>,
    /// Placeholders of the last period (m).
    pub pdx: Vec<Lane<L>>,
    /// See `pdx`.
    pub pdy: Vec<Lane<L>>,
    /// Fitted chain frames, one per link, kept between periods for degenerate fits.
    pub links: Vec<Poses<L>>,
    /// Fitted linkage pose.
    pub fitted: Poses<L>,
    /// Commanded linkage pose of the last period.
    pub commanded: Poses<L>,
    /// Whether the formation feedback held the commanded pose back in the last period.
    pub limited: [bool; L],
    // Scratch. `rel` holds the shape's relative frames, `rel_next` and `nd*` the frames and
    // placeholders one step ahead, valid in lane l for the pose `key` and shape `key_theta`
    // when `keyed[l]` (the look-ahead of the last period, reused when it asked for this one).
    ndx: Vec<Lane<L>>,
    ndy: Vec<Lane<L>>,
    bx: Vec<Lane<L>>,
    by: Vec<Lane<L>>,
    rel: Vec<Poses<L>>,
    rel_next: Vec<Poses<L>>,
    frames: Vec<Poses<L>>,
    key: Poses<L>,
    key_theta: Vec<Lane<L>>,
    keyed: [bool; L],
    // One lane's placeholders from the joint angles its link servers heard.
    heard_frames: Vec<Pose2>,
    heard_at: Vec<Vec2>,
}

impl<const L: usize> LaneBlock<L> {
    /// A block for formations of `linkage`, every value zero.
    pub fn new(linkage: &Linkage) -> Self {
        let (n, k) = (linkage.n_agents(), linkage.k());
        let rows = vec![[0.0; L]; n];
        Self {
            px: rows.clone(),
            py: rows.clone(),
            ux: rows.clone(),
            uy: rows.clone(),
            pdx: rows.clone(),
            pdy: rows.clone(),
            ndx: rows.clone(),
            ndy: rows.clone(),
            bx: rows.clone(),
            by: rows,
            links: vec![Poses::default(); k],
            fitted: Poses::default(),
            commanded: Poses::default(),
            limited: [false; L],
            rel: vec![Poses::default(); k],
            rel_next: vec![Poses::default(); k],
            frames: vec![Poses::default(); k],
            key: Poses::default(),
            key_theta: vec![[0.0; L]; linkage.n_joints()],
            keyed: [false; L],
            heard_frames: vec![Pose2::IDENTITY; k],
            heard_at: vec![Vec2::zeros(); n],
        }
    }

    /// Forgets the look-ahead of the last period (it is recomputed).
    pub fn forget_lookahead(&mut self) {
        self.keyed = [false; L];
    }

    /// Loads into lane `l` what a period keeps of `ctrl`'s formation: its fitted frames and pose.
    pub fn load(&mut self, l: usize, ctrl: &Controller) {
        for (f, frame) in self.links.iter_mut().zip(&ctrl.link_frames) {
            f.set(l, *frame);
        }
        self.fitted.set(l, ctrl.fitted);
    }

    /// Stores lane `l`'s period outputs into `ctrl`.
    pub fn store(&self, l: usize, ctrl: &mut Controller) {
        for (frame, f) in ctrl.link_frames.iter_mut().zip(&self.links) {
            *frame = f.get(l);
        }
        (ctrl.fitted, ctrl.commanded, ctrl.lead_limited) = (self.fitted.get(l), self.commanded.get(l), self.limited[l]);
        for (i, p) in ctrl.placeholders.iter_mut().enumerate() {
            *p = Vec2::new(self.pdx[i][l], self.pdy[i][l]);
        }
    }

    /// Lane `l`'s velocity command to agent `i` (m/s).
    #[inline(always)]
    pub fn u(&self, i: usize, l: usize) -> Vec2 {
        Vec2::new(self.ux[i][l], self.uy[i][l])
    }

    /// One control period of every lane from the positions in `px`, `py`: the desired pose
    /// and shape `desired`, `theta` (one row per joint, rad), the same one step `dt` (s) later
    /// for the feed-forward, and what the link servers have (`sense`); writes `ux`, `uy`.
    #[allow(clippy::too_many_arguments)] // the period's inputs, as the paper's Table 1 lists them
    #[inline(always)] // into the callers compiled for each instruction set
    pub fn control(
        &mut self,
        lk: &Linkage,
        g: &Gains,
        desired: &Poses<L>,
        theta: &[Lane<L>],
        desired_next: &Poses<L>,
        theta_next: &[Lane<L>],
        dt: f64,
        sense: &Sensing<L>,
    ) {
        // The shape's frames: last period's look-ahead where it was for this shape.
        let mut hit = self.keyed;
        for (kt, th) in self.key_theta.iter().zip(theta) {
            for l in 0..L {
                hit[l] &= kt[l] == th[l];
            }
        }
        if hit.iter().all(|&h| h) {
            std::mem::swap(&mut self.rel, &mut self.rel_next);
        } else {
            relative_frames(lk, theta, &mut self.rel);
            for l in (0..L).filter(|&l| hit[l]) {
                for (r, n) in self.rel.iter_mut().zip(&self.rel_next) {
                    r.set(l, n.get(l));
                }
            }
        }
        self.fit(lk, g.mode, &sense.seen);
        // Formation feedback: the lanes whose desired pose leads too far are held back.
        let (f, d) = (&self.fitted, desired);
        let mut dist = [0.0; L];
        for l in 0..L {
            let (lx, ly) = (d.x[l] - f.x[l], d.y[l] - f.y[l]);
            dist[l] = (lx * lx + ly * ly).sqrt();
            let cos = f.c[l] * d.c[l] + f.s[l] * d.s[l];
            self.limited[l] = dist[l] > g.max_lead_m || cos < g.cos_max_lead;
        }
        self.commanded = *desired;
        for l in (0..L).filter(|&l| self.limited[l]) {
            let (fl, dl) = (f.get(l), d.get(l));
            let lead = dl.origin() - fl.origin();
            let o = fl.origin() + lead * (g.max_lead_m / dist[l]).min(1.0);
            let turn = fl.angle_to(&dl);
            let turn = turn * (g.max_lead_rad / turn.abs()).min(1.0);
            self.commanded.set(l, fl.compose(&Pose2::rotation(turn)).with_origin(o));
        }
        // Lanes whose link servers all heard the broadcast place the linkage as the planner does.
        if sense.heard.iter().any(Option::is_none) {
            self.place_and_follow(lk, g.kp, desired_next, theta_next, dt, &hit, &sense.heard);
        }
        for l in 0..L {
            if let Some(heard) = sense.heard[l] {
                self.control_heard(lk, l, heard, desired_next.get(l), g.kp, dt);
            }
        }
    }

    /// The placeholders at the commanded pose, the look-ahead at `desired_next`, `theta_next`
    /// and the local controller, for every lane (`hit`: the lanes whose look-ahead of the last
    /// period was for this shape); the lanes that `heard` other angles are redone after.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn place_and_follow(
        &mut self,
        lk: &Linkage,
        kp: f64,
        desired_next: &Poses<L>,
        theta_next: &[Lane<L>],
        dt: f64,
        hit: &[bool; L],
        heard: &[Option<&[Vec<f64>]>; L],
    ) {
        let mut hit = *hit;
        // The placeholders: last period's look-ahead where it asked for this pose.
        for l in 0..L {
            hit[l] &= self.key.get(l) == self.commanded.get(l);
        }
        if hit.iter().all(|&h| h) {
            std::mem::swap(&mut self.pdx, &mut self.ndx);
            std::mem::swap(&mut self.pdy, &mut self.ndy);
        } else {
            place(lk, &self.commanded, &self.rel, &mut self.frames, &mut self.pdx, &mut self.pdy);
            for l in (0..L).filter(|&l| hit[l]) {
                for i in 0..self.pdx.len() {
                    (self.pdx[i][l], self.pdy[i][l]) = (self.ndx[i][l], self.ndy[i][l]);
                }
            }
        }
        // The look-ahead, for the feed-forward of the lanes not held back.
        relative_frames(lk, theta_next, &mut self.rel_next);
        place(lk, desired_next, &self.rel_next, &mut self.frames, &mut self.ndx, &mut self.ndy);
        self.key = *desired_next;
        for (kt, th) in self.key_theta.iter_mut().zip(theta_next) {
            *kt = *th;
        }
        for l in 0..L {
            self.keyed[l] = !self.limited[l] && heard[l].is_none();
        }
        let held = self.limited;
        for i in 0..self.px.len() {
            let (px, py, pdx, pdy) = (self.px[i], self.py[i], self.pdx[i], self.pdy[i]);
            let (ndx, ndy) = (self.ndx[i], self.ndy[i]);
            let (mut ux, mut uy) = ([0.0; L], [0.0; L]);
            for l in 0..L {
                let (fbx, fby) = (kp * (pdx[l] - px[l]), kp * (pdy[l] - py[l]));
                let (ffx, ffy) = ((ndx[l] - pdx[l]) / dt + fbx, (ndy[l] - pdy[l]) / dt + fby);
                ux[l] = if held[l] { fbx } else { ffx };
                uy[l] = if held[l] { fby } else { ffy };
            }
            (self.ux[i], self.uy[i]) = (ux, uy);
        }
    }

    /// Stage A from what each lane sees, then stage B or the virtual structure's fit.
    #[inline(always)]
    fn fit(&mut self, lk: &Linkage, mode: FitMode, seen: &[Option<&[bool]>; L]) {
        let masked = seen.map(|s| s.is_some());
        if masked.iter().any(|&m| !m) {
            fit_rows(lk, &self.px, &self.py, masked.map(|m| !m), &mut self.links);
        }
        if masked.iter().any(|&m| m) {
            fit_rows_seen(lk, &self.px, &self.py, seen, &mut self.links);
        }
        match mode {
            FitMode::Linkage => fit_linkage(lk, &self.rel, &self.links, &mut self.fitted),
            FitMode::VirtualStructure => {
                // One rigid body: the shape seen from the linkage frame onto the seen agents.
                place(lk, &Poses::default(), &self.rel, &mut self.frames, &mut self.bx, &mut self.by);
                let mut sums = Sums::new((self.bx[0], self.by[0]), (self.px[0], self.py[0]));
                for i in 0..self.px.len() {
                    let w = std::array::from_fn(|l| if seen[l].is_none_or(|s| s[i]) { 1.0 } else { 0.0 });
                    sums.add((self.bx[i], self.by[i]), (self.px[i], self.py[i]), w);
                }
                sums.solve([true; L], &mut self.fitted);
            }
        }
    }

    /// Lane `l` whose link servers heard other joint angles (`heard[j]` for link j) than the
    /// planner's: each places its own link, at the commanded pose and one step ahead at
    /// `desired_next`, and the local controller follows those placeholders.
    fn control_heard(&mut self, lk: &Linkage, l: usize, heard: &[Vec<f64>], desired_next: Pose2, kp: f64, dt: f64) {
        let held = self.limited[l];
        self.keyed[l] = false;
        place_heard(lk, &self.commanded.get(l), heard, &mut self.heard_frames, &mut self.heard_at);
        for (i, p) in self.heard_at.iter().enumerate() {
            (self.pdx[i][l], self.pdy[i][l]) = (p.x, p.y);
        }
        if !held {
            place_heard(lk, &desired_next, heard, &mut self.heard_frames, &mut self.heard_at);
        }
        for i in 0..self.px.len() {
            let (pdx, pdy) = (self.pdx[i][l], self.pdy[i][l]);
            let (ffx, ffy) =
                if held { (0.0, 0.0) } else { ((self.heard_at[i].x - pdx) / dt, (self.heard_at[i].y - pdy) / dt) };
            self.ux[i][l] = ffx + kp * (pdx - self.px[i][l]);
            self.uy[i][l] = ffy + kp * (pdy - self.py[i][l]);
        }
    }
}

/// One formation's controller: its state between control periods (fitted frames and pose,
/// commanded pose, placeholders) and its period, [`LaneBlock::control`] in one lane.
#[derive(Clone, Debug)]
pub struct Controller {
    linkage: Linkage,
    cfg: ControllerConfig,
    gains: Gains,
    /// Fitted chain frames (stage A), kept between periods for degenerate fits.
    link_frames: Vec<Pose2>,
    /// Fitted linkage pose (stage B, or the whole-body fit).
    fitted: Pose2,
    commanded: Pose2,
    lead_limited: bool,
    placeholders: Vec<Vec2>,
    /// The one-lane block of [`step`](Self::step), made at its first call.
    block: Option<Box<LaneBlock<1>>>,
    // Scratch of `step` and `fit`.
    theta: Vec<Lane<1>>,
    theta_next: Vec<Lane<1>>,
    rel: Vec<Pose2>,
    frames: Vec<Pose2>,
    body: Vec<Vec2>,
}

impl Controller {
    /// A controller for `linkage`, its link frames initialised from `positions`.
    pub fn new(linkage: Linkage, cfg: ControllerConfig, positions: &[Vec2]) -> Self {
        let (k, n, nj) = (linkage.k(), linkage.n_agents(), linkage.n_joints());
        let mut c = Self {
            gains: Gains::new(&cfg),
            cfg,
            link_frames: vec![Pose2::IDENTITY; k],
            fitted: Pose2::IDENTITY,
            commanded: Pose2::IDENTITY,
            lead_limited: false,
            placeholders: vec![Vec2::zeros(); n],
            block: None,
            theta: vec![[0.0]; nj],
            theta_next: vec![[0.0]; nj],
            rel: vec![Pose2::IDENTITY; k],
            frames: vec![Pose2::IDENTITY; k],
            body: vec![Vec2::zeros(); n],
            linkage,
        };
        c.reset(positions, positions);
        c
    }

    /// Forgets the previous episode: link frames refitted to `positions`, pose at the origin,
    /// the agents' targets at `placeholders` (m) until the first period.
    pub fn reset(&mut self, positions: &[Vec2], placeholders: &[Vec2]) {
        self.placeholders.copy_from_slice(placeholders);
        self.link_frames.iter_mut().for_each(|f| *f = Pose2::IDENTITY);
        self.linkage.fit_links(positions, &mut self.link_frames);
        (self.fitted, self.commanded, self.lead_limited) = (Pose2::IDENTITY, Pose2::IDENTITY, false);
        self.forget_lookahead();
    }

    /// The linkage.
    pub fn linkage(&self) -> &Linkage {
        &self.linkage
    }

    /// The parameters.
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }

    /// Fitted linkage pose of the last period.
    pub fn fitted_pose(&self) -> Pose2 {
        self.fitted
    }

    /// Commanded linkage pose of the last period.
    pub fn commanded_pose(&self) -> Pose2 {
        self.commanded
    }

    /// Forgets the look-ahead cached for the next period (it is recomputed): each env step
    /// starts without one, and so does a period run in another block.
    pub fn forget_lookahead(&mut self) {
        if let Some(b) = self.block.as_mut() {
            b.forget_lookahead();
        }
    }

    /// Whether formation feedback held the commanded pose back in the last period.
    pub fn lead_limited(&self) -> bool {
        self.lead_limited
    }

    /// Fitted chain frames of the last period.
    pub fn link_frames(&self) -> &[Pose2] {
        &self.link_frames
    }

    /// Measured joint angle θ_r at joint `j` (0-based) in the last period (rad), from the
    /// fitted chain frames.
    pub fn theta_real(&self, j: usize) -> f64 {
        Linkage::joint_angle(&self.link_frames, j)
    }

    /// Placeholders p_i^d of the last period (m).
    pub fn placeholders(&self) -> &[Vec2] {
        &self.placeholders
    }

    /// Fits links, measured joint angles and the linkage pose for the shape `theta` to the
    /// agents at `positions`, all seen (as a period does, without moving anything).
    pub fn fit(&mut self, positions: &[Vec2], theta: &[f64]) {
        let l = &self.linkage;
        l.relative_frames(theta, &mut self.rel);
        l.fit_links(positions, &mut self.link_frames);
        self.fitted = match self.cfg.mode {
            FitMode::Linkage => l.fit_linkage_from(&self.link_frames, &self.rel, self.fitted),
            FitMode::VirtualStructure => {
                l.link_frames_from(&Pose2::IDENTITY, &self.rel, &mut self.frames);
                l.placeholders_from_frames(&self.frames, &mut self.body);
                let body = &self.body;
                rigid_fit_by(body.len(), |i| (body[i], positions[i], 1.0)).unwrap_or(self.fitted)
            }
        };
    }

    /// One control period ([`LaneBlock::control`] in one lane): fit to what the link servers
    /// have (`sensed`), feedback-limited move toward the `desired` pose and shape `theta`,
    /// placeholders, and the local control law into `u` (m/s). `desired_next` and
    /// `theta_next` are the reference one step `dt` (s) later, for the feed-forward.
    #[allow(clippy::too_many_arguments)] // the period's inputs, as the paper's Table 1 lists them
    pub fn step(
        &mut self,
        sensed: &Sensed,
        desired: &Pose2,
        theta: &[f64],
        desired_next: &Pose2,
        theta_next: &[f64],
        dt: f64,
        u: &mut [Vec2],
    ) {
        let mut b = self.block.take().unwrap_or_else(|| Box::new(LaneBlock::new(&self.linkage)));
        for (i, p) in sensed.positions.iter().enumerate() {
            (b.px[i], b.py[i]) = ([p.x], [p.y]);
        }
        for ((t, n), (&a, &c)) in
            self.theta.iter_mut().zip(self.theta_next.iter_mut()).zip(theta.iter().zip(theta_next))
        {
            (*t, *n) = ([a], [c]);
        }
        b.load(0, self);
        let sense = Sensing { seen: [sensed.seen], heard: [sensed.theta_heard] };
        let (now, next) = (Poses::splat(*desired), Poses::splat(*desired_next));
        b.control(&self.linkage, &self.gains, &now, &self.theta, &next, &self.theta_next, dt, &sense);
        b.store(0, self);
        for (i, v) in u.iter_mut().enumerate() {
            *v = b.u(i, 0);
        }
        self.block = Some(b);
    }
}

/// Each link server's placeholders at `pose` for the joint angles it last heard (`heard[j]`
/// for link j), into `out`; `frames` is scratch.
fn place_heard(l: &Linkage, pose: &Pose2, heard: &[Vec<f64>], frames: &mut [Pose2], out: &mut [Vec2]) {
    for (j, theta) in heard.iter().enumerate() {
        l.link_frames(pose, theta, frames);
        l.link_placeholders(j, frames, out);
    }
}
