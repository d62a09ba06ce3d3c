//! One control period of the moving-in-formation algorithm (paper Table 1, §3.3):
//! 1. fit the linkage to the agents (stage A per link, stage B through the tetrahedra);
//! 2. move it along the reference, never leading the fitted pose by more than a set
//!    distance and angle (formation feedback);
//! 3. update the placeholders;
//! 4. run each agent's local controller `u_i = ṗ_i^d + k_p (p_i^d − p_i)`.

use crate::error::{Result, require_positive, require_up_to};
use crate::sim::disturbances::Sensed;
use crate::sim::geometry::{Pose2, Vec2, rigid_fit_by};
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

/// A control period's outputs, written in place (see [`Controller::period_state`]).
pub(crate) struct PeriodState<'a> {
    pub link_frames: &'a mut [Pose2],
    pub fitted: &'a mut Pose2,
    pub commanded: &'a mut Pose2,
    pub lead_limited: &'a mut bool,
    pub placeholders: &'a mut [Vec2],
}

/// The formation controller's state and outputs for one linkage.
#[derive(Clone, Debug)]
pub struct Controller {
    linkage: Linkage,
    cfg: ControllerConfig,
    max_lead_rad: f64,
    /// Cosine of `max_lead_rad` (−1 when no turn is too large).
    cos_max_lead: f64,
    /// Fitted chain frames (stage A), kept between periods for degenerate fits.
    link_frames: Vec<Pose2>,
    /// Fitted linkage pose (stage B, or the whole-body fit).
    fitted: Pose2,
    commanded: Pose2,
    lead_limited: bool,
    placeholders: Vec<Vec2>,
    // Scratch, allocated once. `rel` holds ᴸT_j for the current shape, `rel_next` for the
    // shape one step ahead; `next` the placeholders one step ahead, valid for `next_key`.
    rel: Vec<Pose2>,
    rel_next: Vec<Pose2>,
    frames: Vec<Pose2>,
    next: Vec<Vec2>,
    next_key: Option<(Pose2, Vec<f64>)>,
}

impl Controller {
    /// A controller for `linkage`, its link frames initialised from `positions`.
    pub fn new(linkage: Linkage, cfg: ControllerConfig, positions: &[Vec2]) -> Self {
        let (k, n) = (linkage.k(), linkage.n_agents());
        let (max_lead_rad, cos_max_lead) = cfg.max_lead_turn();
        let mut c = Self {
            max_lead_rad,
            cos_max_lead,
            cfg,
            link_frames: vec![Pose2::IDENTITY; k],
            fitted: Pose2::IDENTITY,
            commanded: Pose2::IDENTITY,
            lead_limited: false,
            placeholders: vec![Vec2::zeros(); n],
            rel: vec![Pose2::IDENTITY; k],
            rel_next: vec![Pose2::IDENTITY; k],
            frames: vec![Pose2::IDENTITY; k],
            next: vec![Vec2::zeros(); n],
            next_key: None,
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
        self.next_key = None;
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
    /// starts without one, so that stepping envs one at a time or in lanes agree bit for bit.
    pub fn forget_lookahead(&mut self) {
        self.next_key = None;
    }

    /// The period's outputs, to write when the period ran elsewhere (the lane kernel of
    /// [`crate::sim::lanes`]); forgets what this controller cached for its next period.
    pub(crate) fn period_state(&mut self) -> PeriodState<'_> {
        self.next_key = None;
        PeriodState {
            link_frames: &mut self.link_frames,
            fitted: &mut self.fitted,
            commanded: &mut self.commanded,
            lead_limited: &mut self.lead_limited,
            placeholders: &mut self.placeholders,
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

    /// Step 1: fits links, measured joint angles and the linkage pose for the shape `theta`.
    pub fn fit(&mut self, positions: &[Vec2], theta: &[f64]) {
        self.linkage.relative_frames(theta, &mut self.rel);
        self.fit_with_rel(positions, None);
    }

    /// [`fit`](Self::fit) with `self.rel` already holding the shape's relative frames, from
    /// the agents in `seen` (all if `None`).
    fn fit_with_rel(&mut self, positions: &[Vec2], seen: Option<&[bool]>) {
        let l = &self.linkage;
        match seen {
            None => l.fit_links(positions, &mut self.link_frames),
            Some(seen) => l.fit_links_seen(positions, seen, &mut self.link_frames),
        };
        self.fitted = match self.cfg.mode {
            FitMode::Linkage => l.fit_linkage_from(&self.link_frames, &self.rel, self.fitted),
            FitMode::VirtualStructure => {
                // The structure's body points: the shape seen from the linkage frame.
                self.next_key = None;
                l.link_frames_from(&Pose2::IDENTITY, &self.rel, &mut self.frames);
                l.placeholders_from_frames(&self.frames, &mut self.next);
                let body = &self.next;
                let w = |i: usize| if seen.is_none_or(|s| s[i]) { 1.0 } else { 0.0 };
                rigid_fit_by(body.len(), |i| (body[i], positions[i], w(i))).unwrap_or(self.fitted)
            }
        };
    }

    /// One control period: fit, feedback-limited move toward the `desired` pose and shape
    /// `theta`, placeholders, and the local control law into `u` (m/s). `desired_next` and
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
        // The shape's relative frames: computed one step ahead last period if θ is unchanged.
        if self.next_key.as_ref().is_some_and(|(_, th)| th.as_slice() == theta) {
            std::mem::swap(&mut self.rel, &mut self.rel_next);
        } else {
            self.linkage.relative_frames(theta, &mut self.rel);
        }
        let positions = sensed.positions;
        self.fit_with_rel(positions, sensed.seen);
        let lead = desired.origin() - self.fitted.origin();
        let dist = lead.norm();
        self.lead_limited = dist > self.cfg.max_lead_m || self.fitted.cos_angle_to(desired) < self.cos_max_lead;
        self.commanded = if self.lead_limited {
            let o = self.fitted.origin() + lead * (self.cfg.max_lead_m / dist).min(1.0);
            let turn = self.fitted.angle_to(desired);
            let turn = turn * (self.max_lead_rad / turn.abs()).min(1.0);
            self.fitted.compose(&Pose2::rotation(turn)).with_origin(o)
        } else {
            *desired
        };
        if let Some(heard) = sensed.theta_heard {
            // Link servers that heard other angles than the planner's: each places its own link.
            self.next_key = None;
            place_heard(&self.linkage, &self.commanded, heard, &mut self.frames, &mut self.placeholders);
            if !self.lead_limited {
                place_heard(&self.linkage, desired_next, heard, &mut self.frames, &mut self.next);
            }
            let kp = self.cfg.kp;
            for (i, (v, p)) in u.iter_mut().zip(positions).enumerate() {
                let ff = if self.lead_limited { Vec2::zeros() } else { (self.next[i] - self.placeholders[i]) / dt };
                *v = ff + kp * (self.placeholders[i] - p);
            }
            return;
        }
        let l = &self.linkage;
        // Last period's look-ahead placeholders are this period's when it asked for this pose.
        let cached = self.next_key.as_ref().is_some_and(|(pose, th)| pose == &self.commanded && th.as_slice() == theta);
        if cached {
            std::mem::swap(&mut self.placeholders, &mut self.next);
        } else {
            l.link_frames_from(&self.commanded, &self.rel, &mut self.frames);
            l.placeholders_from_frames(&self.frames, &mut self.placeholders);
        }
        let kp = self.cfg.kp;
        if self.lead_limited {
            // Held back: no feed-forward, the agents close in on the placeholders first.
            self.next_key = None;
            for ((v, pd), p) in u.iter_mut().zip(&self.placeholders).zip(positions) {
                *v = kp * (pd - p);
            }
        } else {
            // Feed-forward: the placeholders' velocity over the coming period.
            l.relative_frames(theta_next, &mut self.rel_next);
            l.link_frames_from(desired_next, &self.rel_next, &mut self.frames);
            l.placeholders_from_frames(&self.frames, &mut self.next);
            match &mut self.next_key {
                Some((pose, th)) => {
                    *pose = *desired_next;
                    th.copy_from_slice(theta_next);
                }
                None => self.next_key = Some((*desired_next, theta_next.to_vec())),
            }
            for (((v, pd), nd), p) in u.iter_mut().zip(&self.placeholders).zip(&self.next).zip(positions) {
                *v = (nd - pd) / dt + kp * (pd - p);
            }
        }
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
