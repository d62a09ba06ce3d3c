//! Virtual links and the virtual linkage (paper §2.1, §3.2, §3.3.1, §3.4).
//!
//! # Conventions (see `paper/equations.md`)
//! - A link is a row of agents evenly spaced along its own x-axis. Its *chain frame* `C_j`
//!   sits at its first agent with x pointing to its last agent; agent m of the link has the
//!   body point `(m·spacing, 0)`. Consecutive links share the joint agent: the last agent of
//!   link j is the first agent of link j + 1.
//! - Joint angle θ_j is the interior angle at joint j (π: straight). Walking the chain, each
//!   joint turns it clockwise by π − θ_j: `C_{j+1} = C_j · Trans(l_j) · Rot(θ_j − π)`.
//! - The linkage frame `F_L` sits at the end of link 1 (joint 1: the arrow's tip for k = 2)
//!   with x pointing back along link 1 to its first agent, so `C_1 = F_L · Trans(l_1) · Rot(π)`
//!   and the linkage attitude ψ is "the direction from the tip to agent 1" of Eq. (14).
//! - k = 1 is the virtual structure.

use crate::error::{ConfigError, Result, require_up_to};
use crate::sim::geometry::{FitSums, Pose2, Vec2, rigid_fit_by, rigid_fit_row};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Largest spacing of agents along a link a config may ask for (m).
pub const MAX_SPACING_M: f64 = 10.0;

/// One link of a linkage config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkConfig {
    /// Agent indices (0-based; the paper's agent 1 is index 0), in order along the link.
    pub agents: Vec<usize>,
    /// Distance between neighbouring agents of the link (m).
    pub spacing_m: f64,
}

/// A linkage config: the agent count and the chain of links.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkageConfig {
    /// Number of agents N; every index 0..N must belong to a link.
    pub n_agents: usize,
    /// The links, from the base of the chain to its end (k ≥ 1 of them).
    pub links: Vec<LinkConfig>,
}

impl LinkageConfig {
    /// A straight chain of `k` links over `n` agents: link j holds agents
    /// `j·(n−1)/k ..= (j+1)·(n−1)/k` (requires k to divide n − 1), all at `spacing_m`.
    pub fn uniform(n: usize, k: usize, spacing_m: f64) -> Result<Self> {
        if k == 0 || n < 2 || (n - 1) % k != 0 {
            return Err(ConfigError::new(
                "linkage",
                format!("a uniform chain needs k >= 1 dividing n - 1 (n = {n}, k = {k})"),
            ));
        }
        let per = (n - 1) / k;
        let links = (0..k).map(|j| LinkConfig { agents: (j * per..=(j + 1) * per).collect(), spacing_m }).collect();
        Ok(Self { n_agents: n, links })
    }
}

/// Names of the formations of the paper's gallery simulations ([`named_linkage`]).
pub const LINKAGE_NAMES: [&str; 2] = ["2link", "3link"];

/// A named formation, spaced 0.1 m: `2link`, the paper's 9 agents in two links of 5
/// (§4.3.1), or `3link`, links of 5, 3 and 3 agents (§4.3.2).
pub fn named_linkage(name: &str) -> Option<LinkageConfig> {
    let link = |agents: std::ops::RangeInclusive<usize>| LinkConfig { agents: agents.collect(), spacing_m: 0.1 };
    match name {
        "2link" => Some(LinkageConfig { n_agents: 9, links: vec![link(0..=4), link(4..=8)] }),
        "3link" => Some(LinkageConfig { n_agents: 9, links: vec![link(0..=4), link(4..=6), link(6..=8)] }),
        _ => None,
    }
}

/// A validated link.
#[derive(Clone, Debug)]
pub struct Link {
    /// Agent indices along the link.
    pub agents: Vec<usize>,
    /// Body points in the chain frame (m).
    pub body: Vec<Vec2>,
    /// Distance between neighbouring agents (m).
    pub spacing: f64,
    /// Length from first to last agent (m).
    pub length: f64,
}

/// A validated serial virtual linkage.
#[derive(Clone, Debug)]
pub struct Linkage {
    /// Shared by clones: many environments' controllers read one copy.
    links: std::sync::Arc<[Link]>,
    n_agents: usize,
    /// ᴸT_1 = Trans(l_1) · Rot(π): the first chain frame, whatever the joint angles.
    first_frame: Pose2,
}

impl Linkage {
    /// Validates a config. Errors name the key: every link ≥ 2 distinct agents, spacing > 0,
    /// indices < N, consecutive links share exactly their joint agent, every agent in a link.
    pub fn new(cfg: &LinkageConfig) -> Result<Self> {
        let n = cfg.n_agents;
        if !(2..=1_000_000).contains(&n) {
            return Err(ConfigError::new("linkage.n_agents", format!("must lie in [2, 1000000], got {n}")));
        }
        if cfg.links.is_empty() {
            return Err(ConfigError::new("linkage.links", "needs at least one link"));
        }
        let mut owner: Vec<Option<usize>> = vec![None; n];
        let mut links = Vec::with_capacity(cfg.links.len());
        for (j, l) in cfg.links.iter().enumerate() {
            let key = format!("linkage.links[{j}]");
            if l.agents.len() < 2 {
                return Err(ConfigError::new(
                    format!("{key}.agents"),
                    format!("a link needs at least 2 agents, got {}", l.agents.len()),
                ));
            }
            require_up_to(&format!("{key}.spacing_m"), l.spacing_m, MAX_SPACING_M, "m")?;
            for (m, &a) in l.agents.iter().enumerate() {
                if a >= n {
                    return Err(ConfigError::new(
                        format!("{key}.agents"),
                        format!("agent index {a} is out of range for n_agents = {n}"),
                    ));
                }
                let is_joint = j > 0 && m == 0;
                match owner[a] {
                    Some(prev) if !(is_joint && prev == j - 1) => {
                        return Err(ConfigError::new(
                            format!("{key}.agents"),
                            format!(
                                "agent {a} already belongs to link {prev}; links may share only \
                                 their joint agent (the last of one is the first of the next)"
                            ),
                        ));
                    }
                    _ => owner[a] = Some(j),
                }
            }
            if j > 0 {
                let prev_last = *cfg.links[j - 1].agents.last().unwrap();
                if l.agents[0] != prev_last {
                    return Err(ConfigError::new(
                        format!("{key}.agents"),
                        format!(
                            "must start with the joint agent {prev_last} (the last agent of link {}), \
                             got {}",
                            j - 1,
                            l.agents[0]
                        ),
                    ));
                }
            }
            let body = (0..l.agents.len()).map(|m| Vec2::new(m as f64 * l.spacing_m, 0.0)).collect();
            let length = (l.agents.len() - 1) as f64 * l.spacing_m;
            links.push(Link { agents: l.agents.clone(), body, spacing: l.spacing_m, length });
        }
        if let Some(a) = owner.iter().position(Option::is_none) {
            return Err(ConfigError::new("linkage.links", format!("agent {a} belongs to no link")));
        }
        let first_frame = Pose2::new(links[0].length, 0.0, PI);
        Ok(Self { links: links.into(), n_agents: n, first_frame })
    }

    /// ᴸT_1, the first chain frame relative to the linkage frame.
    pub fn first_frame(&self) -> Pose2 {
        self.first_frame
    }

    /// Number of agents N.
    pub fn n_agents(&self) -> usize {
        self.n_agents
    }

    /// Number of links k.
    pub fn k(&self) -> usize {
        self.links.len()
    }

    /// Number of joint angles, k − 1.
    pub fn n_joints(&self) -> usize {
        self.links.len() - 1
    }

    /// The links.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// Degrees of freedom of the planar serial linkage: 3 for the pose plus k − 1 joints.
    pub fn dof(&self) -> usize {
        3 + self.n_joints()
    }

    /// The largest number of agents one link server talks to.
    pub fn max_link_size(&self) -> usize {
        self.links.iter().map(|l| l.agents.len()).max().unwrap_or(0)
    }

    /// Chain frames relative to the linkage frame, ᴸT_j(θ), written into `out` (length k).
    /// `theta` holds the k − 1 joint angles (rad).
    pub fn relative_frames(&self, theta: &[f64], out: &mut [Pose2]) {
        debug_assert_eq!(theta.len(), self.n_joints());
        let mut frame = self.first_frame;
        out[0] = frame;
        for j in 1..self.links.len() {
            frame = frame.compose(&Pose2::new(self.links[j - 1].length, 0.0, theta[j - 1] - PI));
            out[j] = frame;
        }
    }

    /// World chain frames `F_L · ᴸT_j(θ)` for the linkage pose `base`, into `out` (length k).
    pub fn link_frames(&self, base: &Pose2, theta: &[f64], out: &mut [Pose2]) {
        self.relative_frames(theta, out);
        for f in out.iter_mut() {
            *f = base.compose(f);
        }
    }

    /// [`link_frames`](Self::link_frames) from relative frames already computed.
    pub fn link_frames_from(&self, base: &Pose2, relative: &[Pose2], out: &mut [Pose2]) {
        for (f, r) in out.iter_mut().zip(relative) {
            *f = base.compose(r);
        }
    }

    /// Placeholders `p_i^d = C_j · ʲP_i` for given world chain frames, into `out` (length N).
    pub fn placeholders_from_frames(&self, frames: &[Pose2], out: &mut [Vec2]) {
        for (link, frame) in self.links.iter().zip(frames) {
            for (&a, b) in link.agents.iter().zip(&link.body) {
                out[a] = frame.apply(*b);
            }
        }
    }

    /// Stage A: fits each chain frame to its agents' positions, in place. A link whose
    /// agents coincide keeps its previous frame. Returns the number of such links.
    pub fn fit_links(&self, positions: &[Vec2], frames: &mut [Pose2]) -> usize {
        let mut degenerate = 0;
        for (link, frame) in self.links.iter().zip(frames.iter_mut()) {
            match rigid_fit_row(link.agents.len(), link.spacing, |m| positions[link.agents[m]]) {
                Some(f) => *frame = f,
                None => degenerate += 1,
            }
        }
        degenerate
    }

    /// [`fit_links`](Self::fit_links) from the agents in `seen` only: a link with fewer than
    /// two seen agents keeps its previous frame. Returns the number of such links.
    pub fn fit_links_seen(&self, positions: &[Vec2], seen: &[bool], frames: &mut [Pose2]) -> usize {
        let mut kept = 0;
        for (link, frame) in self.links.iter().zip(frames.iter_mut()) {
            let pair =
                |m: usize| (link.body[m], positions[link.agents[m]], if seen[link.agents[m]] { 1.0 } else { 0.0 });
            let enough = link.agents.iter().filter(|&&a| seen[a]).count() >= 2;
            match enough.then(|| rigid_fit_by(link.agents.len(), pair)).flatten() {
                Some(f) => *frame = f,
                None => kept += 1,
            }
        }
        kept
    }

    /// The placeholders of link `j` alone for world chain frames `frames`, into `out` (length N).
    pub fn link_placeholders(&self, j: usize, frames: &[Pose2], out: &mut [Vec2]) {
        let link = &self.links[j];
        for (&a, b) in link.agents.iter().zip(&link.body) {
            out[a] = frames[j].apply(*b);
        }
    }

    /// Stage B: the linkage pose that best carries the shape `theta` onto the fitted chain
    /// frames, measured through the tetrahedron vertices (in 2-D the three planar ones: the
    /// fourth, off the plane, adds the same term for every frame pair). `relative` is scratch of length k.
    /// Keeps `previous` if the fit is degenerate.
    pub fn fit_linkage(&self, frames: &[Pose2], theta: &[f64], relative: &mut [Pose2], previous: Pose2) -> Pose2 {
        self.relative_frames(theta, relative);
        self.fit_linkage_from(frames, relative, previous)
    }

    /// [`fit_linkage`](Self::fit_linkage) from the shape's relative frames ᴸT_j(θ).
    pub fn fit_linkage_from(&self, frames: &[Pose2], rel: &[Pose2], previous: Pose2) -> Pose2 {
        let perp = |v: Vec2| Vec2::new(-v.y, v.x);
        let mut sums = FitSums::new(rel[0].origin(), frames[0].origin());
        for (r, f) in rel.iter().zip(frames) {
            // The tetrahedron's planar vertices (0, 0), (1, 0), (0, 1) in each frame.
            let (ro, fo, rx, fx) = (r.origin(), f.origin(), r.axis(), f.axis());
            sums.add(ro, fo, 1.0);
            sums.add(ro + rx, fo + fx, 1.0);
            sums.add(ro + perp(rx), fo + perp(fx), 1.0);
        }
        sums.solve().unwrap_or(previous)
    }

    /// Measured joint angles θ_r from fitted chain frames, into `out` (length k − 1), in (0, 2π].
    pub fn joint_angles(&self, frames: &[Pose2], out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate().take(self.n_joints()) {
            *o = Self::joint_angle(frames, j);
        }
    }

    /// Measured joint angle θ_r at joint `j` (0-based) from fitted chain frames (rad), in (0, 2π].
    pub fn joint_angle(frames: &[Pose2], j: usize) -> f64 {
        PI + frames[j].angle_to(&frames[j + 1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper9() -> Linkage {
        Linkage::new(&LinkageConfig::uniform(9, 2, 0.1).unwrap()).unwrap()
    }

    #[test]
    fn straight_line_at_180() {
        let l = paper9();
        let mut frames = [Pose2::IDENTITY; 2];
        let mut p = [Vec2::zeros(); 9];
        // ψ = 90°: tip at the origin, agent 1 straight above it.
        l.link_frames(&Pose2::new(0.0, 0.0, PI / 2.0), &[PI], &mut frames);
        l.placeholders_from_frames(&frames, &mut p);
        for (i, q) in p.iter().enumerate() {
            assert!((q - Vec2::new(0.0, 0.4 - 0.1 * i as f64)).norm() < 1e-12, "agent {i}: {q}");
        }
    }

    #[test]
    fn arrow_is_symmetric_under_eq14() {
        // Heading +x, θ = 60°, ψ = π − θ/2: agents i and 8 − i mirror about y = 0.
        let l = paper9();
        let theta = PI / 3.0;
        let mut frames = [Pose2::IDENTITY; 2];
        let mut p = [Vec2::zeros(); 9];
        l.link_frames(&Pose2::new(0.0, 0.0, PI - theta / 2.0), &[theta], &mut frames);
        l.placeholders_from_frames(&frames, &mut p);
        for i in 0..4 {
            assert!((p[i].x - p[8 - i].x).abs() < 1e-12 && (p[i].y + p[8 - i].y).abs() < 1e-12);
            assert!(p[i].x < 0.0, "the tail trails the tip");
        }
        // Interior angle at the tip is θ.
        let (a, b) = (p[0] - p[4], p[8] - p[4]);
        assert!((a.angle(&b) - theta).abs() < 1e-12);
    }

    #[test]
    fn fit_recovers_pose_and_angles() {
        let l = Linkage::new(&LinkageConfig {
            n_agents: 9,
            links: vec![
                LinkConfig { agents: (0..=4).collect(), spacing_m: 0.1 },
                LinkConfig { agents: vec![4, 5, 6], spacing_m: 0.1 },
                LinkConfig { agents: vec![6, 7, 8], spacing_m: 0.1 },
            ],
        })
        .unwrap();
        let base = Pose2::new(0.3, -1.2, 2.5);
        let theta = [1.9, 2.7];
        let mut frames = [Pose2::IDENTITY; 3];
        let mut p = [Vec2::zeros(); 9];
        l.link_frames(&base, &theta, &mut frames);
        l.placeholders_from_frames(&frames, &mut p);
        let mut fitted = [Pose2::IDENTITY; 3];
        assert_eq!(l.fit_links(&p, &mut fitted), 0);
        let mut rel = [Pose2::IDENTITY; 3];
        let pose = l.fit_linkage(&fitted, &theta, &mut rel, Pose2::IDENTITY);
        assert!((pose.origin() - base.origin()).norm() < 1e-12);
        assert!(pose.angle_to(&base).abs() < 1e-12);
        let mut measured = [0.0; 2];
        l.joint_angles(&fitted, &mut measured);
        assert!((measured[0] - theta[0]).abs() < 1e-12 && (measured[1] - theta[1]).abs() < 1e-12);
    }

    #[test]
    fn degenerate_link_keeps_previous_frame() {
        let l = paper9();
        let keep = Pose2::new(1.0, 2.0, 0.3);
        let mut frames = [keep; 2];
        let p = [Vec2::new(5.0, 5.0); 9];
        assert_eq!(l.fit_links(&p, &mut frames), 2);
        assert_eq!(frames[0], keep);
    }

    #[test]
    fn dof_and_loads() {
        let l = paper9();
        assert_eq!((l.k(), l.dof(), l.max_link_size()), (2, 4, 5));
        let five = Linkage::new(&LinkageConfig::uniform(5, 2, 0.1).unwrap()).unwrap();
        assert_eq!(five.max_link_size(), 3);
    }
}
