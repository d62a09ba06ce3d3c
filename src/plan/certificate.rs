//! The passability certificate: whether a formation can fly a course from its start to past
//! its exit touching no wall, with what margin, and where the course is tightest.
//!
//! The search runs over the formation's configurations: the tip at arc length `s` along the
//! centre line and offset `lateral` across it, the heading off the centre line, and the first
//! joint angle θ (the other joints straight, as the env's passable width assumes), on a
//! lattice that includes the start (straight, on the line, along it), θ_min and the centre
//! line itself. A configuration's clearance is the least of its agents' (the exact footprint:
//! each agent's disc against the walls, read up to the gallery's query reach). The widest
//! path, the one whose least clearance is largest, is found slice by slice along `s` (a move
//! advances one slice or stays in it, and changes the heading and the joint angle by at most
//! one step and the offset by up to the slice's length, so it can follow a wall at 45°;
//! heading and offset are matched in the world across a bend of the centre line; its tip goes
//! nowhere behind its heading unless the formation may back up), then flown
//! again in the world between its lattice points so finely that no agent moves more than
//! `check_m` between two tests. The course is passable when that check keeps a margin of at
//! least `check_m / 2` (clearance is 1-Lipschitz in each agent's position, so the continuous
//! path clears too). A path the search finds is a real one, so "passable" is never wrong; a
//! course passable only by moves the lattice lacks (steps finer than its own) is reported as
//! not passable. With a [`Goal`] the same search finds the oracle's path.

use crate::error::{ConfigError, Result, require_at_most, require_positive};
use crate::plan::field::DistanceField;
use crate::sim::geometry::{Pose2, Vec2, wrap_angle};
use crate::sim::linkage::Linkage;
use crate::sim::schedules::attitude_from_heading;
use crate::task::env::Task;
use crate::world::course::Course;
use crate::world::gallery::QUERY_REACH;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::f64::consts::PI;

/// The lattice and the path check (`check` table); units as the keys say.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CheckConfig {
    /// Step along the centre line (m). Default 0.05.
    pub step_s_m: f64,
    /// Step of the tip's offset across the centre line (m). Default 0.02.
    pub step_lateral_m: f64,
    /// Largest offset of the tip from the centre line (m). Default 0.6.
    pub max_lateral_m: f64,
    /// Step of the heading off the centre line (deg). Default 5.
    pub step_heading_deg: f64,
    /// Largest heading off the centre line (deg). Default 45.
    pub max_heading_deg: f64,
    /// Step of the joint angle between θ_min and 180° (deg, rounded to divide the range). Default 5.
    pub step_theta_deg: f64,
    /// Largest move of an agent between two configurations the path check tests (m). Default 0.001.
    pub check_m: f64,
}

impl Default for CheckConfig {
    fn default() -> Self {
        Self {
            step_s_m: 0.05,
            step_lateral_m: 0.02,
            max_lateral_m: 0.6,
            step_heading_deg: 5.0,
            max_heading_deg: 45.0,
            step_theta_deg: 5.0,
            check_m: 0.001,
        }
    }
}

/// The lever (m) that turns a heading's offset into a distance off the centre line, for a
/// goal's centring: about the formation's half-length.
pub const CENTRING_ARM_M: f64 = 0.2;

/// Most lattice configurations one certificate may hold (about 4 bytes each kept).
pub const MAX_LATTICE: f64 = 5e7;

impl CheckConfig {
    /// Checks every key; errors name `check.<key>`.
    pub fn validate(&self) -> Result<()> {
        for (key, v) in [
            ("check.step_s_m", self.step_s_m),
            ("check.step_lateral_m", self.step_lateral_m),
            ("check.step_heading_deg", self.step_heading_deg),
            ("check.step_theta_deg", self.step_theta_deg),
            ("check.check_m", self.check_m),
        ] {
            require_positive(key, v)?;
        }
        require_at_most("check.max_lateral_m", self.max_lateral_m, 10.0, "m")?;
        require_at_most("check.max_heading_deg", self.max_heading_deg, 90.0, "deg")?;
        require_at_most("check.check_m", self.check_m, 0.05, "m")
    }
}

/// A configuration of the formation (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Configuration {
    /// The tip's arc length along the centre line (m).
    pub s: f64,
    /// The tip's offset across the centre line, + left (m).
    pub lateral_m: f64,
    /// The heading off the centre line's direction at `s` (rad, + left).
    pub heading_offset: f64,
    /// The first joint angle (rad).
    pub theta: f64,
}

/// What the certificate found.
#[derive(Clone, Debug, Serialize)]
pub struct Certificate {
    /// Whether the formation can fly from the start to past the exit touching no wall.
    pub passable: bool,
    /// The least clearance along the widest path (m), from the path check; when the search
    /// found no path clear of the walls, the best the lattice keeps where it is blocked (an
    /// upper bound: the search stops measuring a configuration once one agent touches).
    pub margin_m: f64,
    /// The configuration at the bottleneck: on the path, or the best one where it is blocked.
    pub bottleneck: Configuration,
    /// The agent nearest a wall there, and where it is (m).
    pub bottleneck_agent: usize,
    /// See `bottleneck_agent`.
    pub bottleneck_point: [f64; 2],
    /// The widest path's lattice configurations, start to past the exit (empty if blocked).
    pub path: Vec<Configuration>,
    /// Configurations whose clearance was measured.
    pub measured: usize,
}

/// The formation a course is certified for.
#[derive(Clone, Copy, Debug)]
pub struct Formation<'a> {
    /// Its linkage.
    pub linkage: &'a Linkage,
    /// Agent radius (m).
    pub radius: f64,
    /// The least first joint angle (rad).
    pub theta_min: f64,
    /// Whether it may back up (an env whose `limits.min_speed_mps` is below 0).
    pub reverse: bool,
}

impl<'a> Formation<'a> {
    /// The formation of `task`'s envs.
    pub fn of(task: &'a Task) -> Self {
        Self {
            linkage: &task.linkage,
            radius: task.cfg.agents.radius_m,
            theta_min: task.theta_min,
            reverse: task.cfg.limits.min_speed_mps < 0.0,
        }
    }
}

/// The lattice over one course and formation.
struct Lattice<'a> {
    course: &'a Course,
    form: Formation<'a>,
    s0: f64,
    ds: f64,
    slices: usize,
    nl: usize,
    dl: f64,
    nh: usize,
    dh: f64,
    nt: usize,
    dt: f64,
    /// The formation's agents at the origin, heading +x, for each lattice θ.
    shapes: Vec<Vec<Vec2>>,
    /// The width across the centre line at each heading and θ cell (m).
    widths: Vec<f64>,
    /// The centre line at each slice: its point, and the sine and cosine of its heading.
    centre: Vec<(Vec2, f64, f64)>,
    /// Each offset cell's offset (m).
    across: Vec<f64>,
    /// The sine and cosine of each heading cell's offset.
    offsets: Vec<(f64, f64)>,
    /// Distance bounds, and scratch for the agents' lower bounds.
    field: RefCell<(DistanceField<'a>, Vec<f64>)>,
    /// The goal's rates, if it counts time.
    rates: Option<Rates>,
}

impl Lattice<'_> {
    fn lateral_cells(&self) -> usize {
        2 * self.nl + 1
    }
    fn heading_cells(&self) -> usize {
        2 * self.nh + 1
    }
    fn cells(&self) -> usize {
        self.lateral_cells() * self.heading_cells() * (self.nt + 1)
    }
    fn index(&self, i: usize, h: usize, t: usize) -> usize {
        (i * self.heading_cells() + h) * (self.nt + 1) + t
    }
    fn coords(&self, c: usize) -> (usize, usize, usize) {
        let t = c % (self.nt + 1);
        let ih = c / (self.nt + 1);
        (ih / self.heading_cells(), ih % self.heading_cells(), t)
    }

    /// The tip at offset cell `i` of slice `k`, and the unit direction of heading cell `h` there.
    fn tip_and_direction(&self, k: usize, i: usize, h: usize) -> (Vec2, Vec2) {
        let (p, sin_c, cos_c) = self.centre[k];
        let (sin_o, cos_o) = self.offsets[h];
        let normal = Vec2::new(-sin_c, cos_c);
        (p + self.across[i] * normal, Vec2::new(cos_c * cos_o - sin_c * sin_o, sin_c * cos_o + cos_c * sin_o))
    }

    /// The cost of the move from `(ka, ia, ha)` to `(kb, ib, hb)` (slice, offset and heading
    /// cells) without its fold: `None` if the formation cannot make it (its tip would go behind
    /// the mean of the two headings, and it may not back up); else, with the goal's rates, the
    /// least time its shift and turn take (s), and without, its steps.
    fn travel(&self, (ka, ia, ha): (usize, usize, usize), (kb, ib, hb): (usize, usize, usize)) -> Option<f64> {
        let ((pa, da), (pb, db)) = (self.tip_and_direction(ka, ia, ha), self.tip_and_direction(kb, ib, hb));
        let (d, mean) = (pb - pa, da + db);
        if !self.form.reverse && d.dot(&mean) < -1e-9 {
            return None;
        }
        Some(match &self.rates {
            None => (ia.abs_diff(ib) + ha.abs_diff(hb)) as f64,
            Some(r) => {
                let mean = mean / mean.norm();
                let (along, across) = (d.dot(&mean), mean.perp(&d));
                (along.abs() / r.speed).max(across.abs() / r.lateral).max(da.perp(&db).abs().asin() / r.turn)
            }
        })
    }

    /// The cost of a move whose shift and turn cost `travel` and which folds by `folds` steps.
    fn move_cost(&self, travel: f64, folds: usize) -> f64 {
        match &self.rates {
            None => travel + folds as f64,
            Some(r) => travel.max(folds as f64 * self.dt / r.fold),
        }
    }

    /// How far cell `c` is from the centre line: the tip's offset plus [`CENTRING_ARM_M`] times
    /// the heading's (m).
    fn off_centre(&self, c: usize) -> f64 {
        let (i, h, _) = self.coords(c);
        self.across[i].abs() + CENTRING_ARM_M * ((h as f64 - self.nh as f64) * self.dh).abs()
    }

    /// The formation's width across the centre line at cell `c` (m).
    fn coverage(&self, c: usize) -> f64 {
        self.widths[c % (self.heading_cells() * (self.nt + 1))]
    }

    fn configuration(&self, k: usize, c: usize) -> Configuration {
        let (i, h, t) = self.coords(c);
        Configuration {
            s: self.s0 + k as f64 * self.ds,
            lateral_m: (i as f64 - self.nl as f64) * self.dl,
            heading_offset: (h as f64 - self.nh as f64) * self.dh,
            theta: if t == self.nt { PI } else { self.form.theta_min + t as f64 * self.dt },
        }
    }

    /// The agents' positions at lattice configuration `(k, c)` into `out`.
    fn place_cell(&self, k: usize, c: usize, out: &mut [Vec2]) {
        let (i, h, t) = self.coords(c);
        let (tip, dir) = self.tip_and_direction(k, i, h);
        pose_world(tip, (dir.y, dir.x), &self.shapes[t], out);
    }

    /// A lower bound of the capped signed distance at `p` (m).
    fn low_bound(&self, p: Vec2) -> f64 {
        self.field.borrow_mut().0.bounds(p).0
    }

    /// The least clearance of the agents at `pts` (m), each capped as the gallery's indexed
    /// queries are; stops at the first below `floor` (then an upper bound below `floor`).
    /// Only the agents whose distance bounds could make them the least are measured exactly.
    fn clearance(&self, pts: &[Vec2], floor: f64) -> (f64, usize) {
        let mut field = self.field.borrow_mut();
        let (field, low) = &mut *field;
        low.clear();
        let (mut least_high, mut at) = (f64::INFINITY, 0);
        for (a, p) in pts.iter().enumerate() {
            let (lo, hi) = field.bounds(*p);
            low.push(lo);
            if hi < least_high || a == 0 {
                (least_high, at) = (hi, a);
            }
        }
        if least_high - self.form.radius < floor {
            return (least_high - self.form.radius, at);
        }
        let mut least = QUERY_REACH - self.form.radius;
        for a in std::iter::once(at).chain(0..pts.len()) {
            if low[a] - self.form.radius < least {
                let c = self.course.gallery.signed_distance_capped(pts[a]) - self.form.radius;
                if c < least {
                    (least, at) = (c, a);
                    if least < floor {
                        break;
                    }
                }
                low[a] = f64::INFINITY;
            }
        }
        (least, at)
    }
}

/// The agents of a linkage at pose `(0, 0)` heading +x with the first joint at a given angle
/// and the others straight; scratch allocated once.
struct Shaper<'a> {
    linkage: &'a Linkage,
    theta: Vec<f64>,
    frames: Vec<Pose2>,
}

impl<'a> Shaper<'a> {
    fn new(linkage: &'a Linkage) -> Self {
        Self { linkage, theta: vec![PI; linkage.n_joints()], frames: vec![Pose2::IDENTITY; linkage.k()] }
    }

    /// The shape at first joint angle `theta` (rad) into `out`.
    fn shape(&mut self, theta: f64, out: &mut [Vec2]) {
        if let Some(t) = self.theta.first_mut() {
            *t = theta;
        }
        let base = Pose2::new(0.0, 0.0, attitude_from_heading(0.0, &self.theta));
        self.linkage.link_frames(&base, &self.theta, &mut self.frames);
        self.linkage.placeholders_from_frames(&self.frames, out);
    }
}

/// `shape` (agents at the origin, heading +x) with its tip at `tip` facing the heading whose
/// sine and cosine are `(sin, cos)`, into `out`.
fn pose_world(tip: Vec2, (sin, cos): (f64, f64), shape: &[Vec2], out: &mut [Vec2]) {
    for (o, b) in out.iter_mut().zip(shape) {
        *o = tip + Vec2::new(cos * b.x - sin * b.y, sin * b.x + cos * b.y);
    }
}

/// Certifies `course` for `form` on the lattice and check of `cfg` (validated first).
pub fn certify(course: &Course, form: &Formation, cfg: &CheckConfig) -> Result<Certificate> {
    search_path(course, form, cfg, Goal::widest(form.radius))
}

/// The best path by `goal` on the lattice of `cfg`, checked as [`certify`] checks its own.
pub fn search_path(course: &Course, form: &Formation, cfg: &CheckConfig, goal: Goal) -> Result<Certificate> {
    cfg.validate()?;
    let Formation { linkage, radius, theta_min, .. } = *form;
    let mut shaper = Shaper::new(linkage);
    let mut shapes_at = |theta: f64| {
        let mut out = vec![Vec2::zeros(); linkage.n_agents()];
        shaper.shape(theta, &mut out);
        out
    };
    let straight = shapes_at(PI);
    // Past the exit: the tip at least the straight formation's reach beyond it.
    let reach = straight.iter().map(|p| p.norm()).fold(0.0, f64::max);
    let goal_s = (course.exit_s + reach).min(course.length());
    let ds = cfg.step_s_m;
    let slices = ((goal_s - course.start_s).max(0.0) / ds).ceil() as usize + 1;
    let span = PI - theta_min;
    let nt = if span > 0.0 { (span / cfg.step_theta_deg.to_radians()).round().max(1.0) as usize } else { 0 };
    let dt = if nt > 0 { span / nt as f64 } else { 0.0 };
    let (dh, dl) = (cfg.step_heading_deg.to_radians(), cfg.step_lateral_m);
    let nh = (cfg.max_heading_deg.to_radians() / dh + 1e-9).floor() as usize;
    let nl = (cfg.max_lateral_m / dl).floor() as usize;
    let centre: Vec<(Vec2, f64, f64)> = (0..slices)
        .map(|k| {
            let (p, h) = course.point_at(course.start_s + k as f64 * ds);
            let (sin, cos) = h.sin_cos();
            (p, sin, cos)
        })
        .collect();
    // The field covers every agent of every configuration.
    let pad = Vec2::repeat(cfg.max_lateral_m + reach + radius + 0.05);
    let (lo, hi) = centre.iter().fold((Vec2::repeat(f64::INFINITY), Vec2::repeat(f64::NEG_INFINITY)), |(lo, hi), c| {
        (lo.inf(&c.0), hi.sup(&c.0))
    });
    let mut lat = Lattice {
        course,
        form: *form,
        s0: course.start_s,
        ds,
        slices,
        nl,
        dl,
        nh,
        dh,
        nt,
        dt,
        shapes: Vec::new(),
        widths: Vec::new(),
        centre,
        across: (0..=2 * nl).map(|i| (i as f64 - nl as f64) * dl).collect(),
        offsets: (0..=2 * nh).map(|h| ((h as f64 - nh as f64) * dh).sin_cos()).collect(),
        field: RefCell::new((DistanceField::new(&course.gallery, lo - pad, hi + pad), Vec::new())),
        rates: goal.rates,
    };
    let size = lat.cells() as f64 * slices as f64;
    if size > MAX_LATTICE {
        return Err(ConfigError::new(
            "check",
            format!("the lattice would hold {size:.2e} configurations (more than {MAX_LATTICE:e}); coarsen the steps"),
        ));
    }
    lat.shapes = (0..=nt).map(|t| shapes_at(if t == nt { PI } else { theta_min + t as f64 * dt })).collect();
    lat.widths = (0..lat.heading_cells() * (nt + 1))
        .map(|ht| {
            let (sin, cos) = lat.offsets[ht / (nt + 1)];
            let across = lat.shapes[ht % (nt + 1)].iter().map(|p| sin * p.x + cos * p.y);
            across.clone().fold(f64::NEG_INFINITY, f64::max) - across.fold(f64::INFINITY, f64::min)
        })
        .collect();
    Ok(search(&lat, cfg.check_m, goal))
}

/// `v` (m) rounded down to the micrometre: the search's values, so that paths equally wide
/// to the micrometre tie (and the fewest moves decide).
fn micrometres(v: f64) -> f64 {
    (v * 1e6).floor() / 1e6
}

/// Clearance below which a configuration counts as near a wall (m), and what a move there
/// costs against one elsewhere (for ties of the widest path).
const NEAR: f64 = 0.005;
const NEAR_MOVE: f64 = 1000.0;

/// The formation's top rates, for a goal that counts the time of its moves.
#[derive(Clone, Copy, Debug)]
pub struct Rates {
    /// Forward speed (m/s).
    pub speed: f64,
    /// Lateral speed (m/s).
    pub lateral: f64,
    /// Heading rate (rad/s).
    pub turn: f64,
    /// Joint rate (rad/s).
    pub fold: f64,
}

/// What the search maximises: the least clearance along the path, capped at `cap_m` (m), then
/// `coverage_weight` times the formation's width across the centre line summed over the
/// slices (m), less `centring_weight` times its distance off the line summed likewise, less
/// the cost of the moves: with `rates`, the least time each takes (s), else
/// its steps of offset, heading and joint angle; `stop_weight` more where the formation stops
/// to make it.
#[derive(Clone, Copy, Debug)]
pub struct Goal {
    /// Clearance beyond which paths tie (m).
    pub cap_m: f64,
    /// What a metre of coverage in one slice is worth, in the moves' cost (steps, or seconds
    /// with `rates`).
    pub coverage_weight: f64,
    /// What a metre of the tip's offset from the centre line (its heading's offset counted
    /// as [`CENTRING_ARM_M`] times it) costs over one slice, in the moves' cost.
    pub centring_weight: f64,
    /// What stopping for a move costs on top of it, in the moves' cost.
    pub stop_weight: f64,
    /// The rates that make a move's cost its time.
    pub rates: Option<Rates>,
}

impl Goal {
    /// The certificate's: the widest path (as the gallery's queries reach), then the fewest moves.
    pub fn widest(radius: f64) -> Self {
        Self { cap_m: QUERY_REACH - radius, coverage_weight: 0.0, centring_weight: 0.0, stop_weight: 0.0, rates: None }
    }
}

/// The cells a cell of the next slice can come from: about `(i0, h0, t)`, the offset within
/// `reach` steps, heading and joint angle within one.
struct Around<'m> {
    /// The cost of each offset and heading move into `(i, h)` (`None`: not allowed), by
    /// `(di + reach) * 3 + dh + 1`.
    moves: &'m [Option<f64>],
    /// Below it a cell's path is lost: it leads nowhere.
    floor: f64,
    i0: isize,
    h0: isize,
    t: usize,
    reach: isize,
    nt: isize,
}

impl Around<'_> {
    /// The cost of each offset and heading move from slice `k - 1` into `(k, i, h)`, into `out`.
    fn moves_into(
        lat: &Lattice,
        (k, i, h): (usize, usize, usize),
        (i0, h0, reach): (isize, isize, isize),
        out: &mut Vec<Option<f64>>,
    ) {
        out.clear();
        let (ni, nh) = (lat.lateral_cells() as isize, lat.heading_cells() as isize);
        for ii in i0 - reach..=i0 + reach {
            for hh in h0 - 1..=h0 + 1 {
                let inside = (0..ni).contains(&ii) && (0..nh).contains(&hh);
                out.push(if inside { lat.travel((k - 1, ii as usize, hh as usize), (k, i, h)) } else { None });
            }
        }
    }

    /// The best of them by value, ties to the least cost (a step costing `weight`): its
    /// value, cell and cost, and the runner-up's value and cell.
    fn scan(&self, lat: &Lattice, prev: &[f64], costs: &[f64], weight: f64) -> (f64, u32, f64, (f64, u32)) {
        let (mut best, mut arg, mut least_cost, mut second) = (NONE, START, f64::INFINITY, (NONE, START));
        for (j, travel) in self.moves.iter().enumerate() {
            let Some(travel) = *travel else { continue };
            let (ii, hh) = ((self.i0 + j as isize / 3 - self.reach) as usize, (self.h0 + j as isize % 3 - 1) as usize);
            for dt in -1..=1isize {
                let tt = self.t as isize + dt;
                if !(0..self.nt).contains(&tt) {
                    continue;
                }
                let p = lat.index(ii, hh, tt as usize);
                if prev[p] < self.floor {
                    continue;
                }
                let m = costs[p] + weight * lat.move_cost(travel, dt.unsigned_abs());
                if prev[p] > best || (prev[p] == best && m < least_cost) {
                    if prev[p] > best {
                        second = (best, arg);
                    }
                    (best, arg, least_cost) = (prev[p], p as u32, m);
                } else if prev[p] > second.0 {
                    second = (prev[p], p as u32);
                }
            }
        }
        (best, arg, least_cost, second)
    }
}

/// A cell's best bottleneck not yet reached.
const NONE: f64 = f64::NEG_INFINITY;
/// A back-pointer to no cell.
const START: u32 = u32::MAX;

fn search(lat: &Lattice, check_m: f64, goal: Goal) -> Certificate {
    let cells = lat.cells();
    let floor = 0.5 * check_m;
    let n = lat.shapes[0].len();
    let mut pts = vec![Vec2::zeros(); n];
    let (mut prev, mut cur) = (vec![NONE; cells], vec![NONE; cells]);
    // Ties of the widest path go to the one of least cost: the least_cost steps of offset, heading
    // and joint angle (a path that needs no move makes none, so it grazes no corner making
    // one), less its coverage as the goal weighs it.
    let (mut costs_prev, mut costs) = (vec![0.0; cells], vec![0.0; cells]);
    let cover = |c: usize| goal.coverage_weight * lat.coverage(c) - goal.centring_weight * lat.off_centre(c);
    let (mut clear, mut clear_prev) = (vec![f64::NAN; cells], vec![f64::NAN; cells]);
    // `from[k * cells + c]`: the cell of slice k − 1 (< cells) or of slice k (cells + cell) it came from.
    let mut from = vec![START; lat.slices * cells];
    let mut measured = 0usize;
    let mut measure = |k: usize, c: usize, clear: &mut [f64]| {
        if clear[c].is_nan() {
            lat.place_cell(k, c, &mut pts);
            clear[c] = micrometres(lat.clearance(&pts, floor).0.min(goal.cap_m));
            measured += 1;
        }
        clear[c]
    };
    // The least clearance on the way of the move from `(ka, a)` to `(kb, b)` (in the world),
    // where a move that clears at both ends can graze a corner: +∞ when the ends' clearance
    // `ends` less half the farthest any agent moves stays at `need` or above, else the least
    // over the agents that could fall short of `need` of each one's chord swept against the
    // walls, less how far the move's middle leaves the chord (the path check is exact).
    let mut shaper = Shaper::new(lat.form.linkage);
    let (mut at_a, mut at_b, mut mid_shape, mut mid_pts) =
        (vec![Vec2::zeros(); n], vec![Vec2::zeros(); n], vec![Vec2::zeros(); n], vec![Vec2::zeros(); n]);
    let mut critical = Vec::with_capacity(n);
    let mut on_the_way = |ka: usize, a: usize, kb: usize, b: usize, ends: f64, need: f64| {
        lat.place_cell(ka, a, &mut at_a);
        lat.place_cell(kb, b, &mut at_b);
        let moved = at_a.iter().zip(&at_b).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max);
        if ends - 0.5 * moved >= need {
            return f64::INFINITY;
        }
        // Only an agent whose ends' bounds less half its move fall short of `need` can.
        critical.clear();
        for (i, (p, q)) in at_a.iter().zip(&at_b).enumerate() {
            if 0.5 * (lat.low_bound(*p) + lat.low_bound(*q) - (p - q).norm()) - lat.form.radius < need {
                critical.push(i);
            }
        }
        if critical.is_empty() {
            return f64::INFINITY;
        }
        // Each of those swept along its chord, less how far the move's middle leaves the chord.
        let (qa, qb) = (lat.configuration(ka, a), lat.configuration(kb, b));
        let ((ta, ha), (tb, hb)) = (tip_pose(lat.course, &qa), tip_pose(lat.course, &qb));
        let shape = if qa.theta == qb.theta {
            &lat.shapes[lat.coords(a).2]
        } else {
            shaper.shape(0.5 * (qa.theta + qb.theta), &mut mid_shape);
            &mid_shape
        };
        pose_world(0.5 * (ta + tb), (ha + 0.5 * wrap_angle(hb - ha)).sin_cos(), shape, &mut mid_pts);
        let gallery = &lat.course.gallery;
        critical
            .iter()
            .map(|&i| {
                let off = (mid_pts[i] - 0.5 * (at_a[i] + at_b[i])).norm();
                micrometres((gallery.sweep_distance(at_a[i], at_b[i]) - lat.form.radius - off).min(goal.cap_m))
            })
            .fold(f64::INFINITY, f64::min)
    };
    let start = lat.index(lat.nl, lat.nh, lat.nt);
    // Offset steps per slice: enough to follow a wall at 45° across the centre line.
    let reach = (lat.ds / lat.dl).ceil() as isize;
    let (ni, nh, nt) = (lat.lateral_cells() as isize, lat.heading_cells() as isize, lat.nt as isize + 1);
    let mut blocked: Option<(usize, usize, f64)> = None;
    let mut lateral_from = vec![0isize; lat.lateral_cells()];
    let mut moves = Vec::with_capacity(3 * (2 * reach as usize + 1));
    for k in 0..lat.slices {
        clear.iter_mut().for_each(|c| *c = f64::NAN);
        cur.iter_mut().for_each(|c| *c = NONE);
        costs.iter_mut().for_each(|m| *m = f64::INFINITY);
        if k == 0 {
            (cur[start], costs[start]) = (measure(0, start, &mut clear), -cover(start));
        } else {
            // From the slice behind: each coordinate kept or moved by one step, about the cell
            // of the same world heading and (nearly) the same tip position, as the centre line
            // may bend between the slices.
            let ((ck, sk, ck_cos), (cp, sp, cp_cos)) = (lat.centre[k], lat.centre[k - 1]);
            let turn = (sk * cp_cos - ck_cos * sp).atan2(ck_cos * cp_cos + sk * sp);
            let shift_h = (turn / lat.dh).round() as isize;
            let (nk, np) = (Vec2::new(-sk, ck_cos), Vec2::new(-sp, cp_cos));
            for (i, from_i) in lateral_from.iter_mut().enumerate() {
                let tip = ck + lat.across[i] * nk;
                *from_i = ((tip - cp).dot(&np) / lat.dl).round() as isize + lat.nl as isize;
            }
            for c in 0..cells {
                let (i, h, t) = lat.coords(c);
                let (i0, h0) = (lateral_from[i], h as isize + shift_h);
                if t == 0 {
                    // The offset and heading moves, the same for every joint angle.
                    Around::moves_into(lat, (k, i, h), (i0, h0, reach), &mut moves);
                }
                let around = Around { moves: &moves, floor, i0, h0, t, reach, nt };
                let (mut best, mut arg, mut least_cost, mut second) = around.scan(lat, &prev, &costs_prev, 1.0);
                if best == NONE {
                    continue;
                }
                costs[c] = least_cost - cover(c);
                let here = measure(k, c, &mut clear);
                if here < NEAR {
                    // Near a wall a move costs more: ties go to the paths that make theirs elsewhere.
                    (best, arg, least_cost, second) = around.scan(lat, &prev, &costs_prev, NEAR_MOVE);
                    costs[c] = least_cost - cover(c);
                }
                let mut v = best.min(here);
                if v >= floor {
                    v = v.min(on_the_way(k - 1, arg as usize, k, c, here.min(clear_prev[arg as usize]), v));
                    // If the best move grazes on the way: the move straight ahead, then the runner-up.
                    let ahead = ((0..ni).contains(&i0) && (0..nh).contains(&h0))
                        .then_some((i0 as usize, h0 as usize))
                        .filter(|&(ii, hh)| lat.travel((k - 1, ii, hh), (k, i, h)).is_some())
                        .map(|(ii, hh)| lat.index(ii, hh, t));
                    for p in [ahead, Some(second.1 as usize).filter(|_| second.1 != START)].into_iter().flatten() {
                        if prev[p] > v && prev[p] >= floor {
                            let w = prev[p].min(here);
                            let w = w.min(on_the_way(k - 1, p, k, c, here.min(clear_prev[p]), w));
                            if w > v {
                                (v, arg) = (w, p as u32);
                                costs[c] = f64::INFINITY;
                            }
                        }
                    }
                }
                (cur[c], from[k * cells + c]) = (v, arg);
            }
        }
        // Within the slice (stopping to fold, turn or shift): one sweep each way along the cells.
        let strides = [1usize, lat.nt + 1, (lat.nt + 1) * lat.heading_cells()];
        for forward in [true, false] {
            for step in 0..cells {
                let c = if forward { step } else { cells - 1 - step };
                let (i, h, t) = lat.coords(c);
                let pos = [t, h, i];
                let lim = [lat.nt + 1, lat.heading_cells(), lat.lateral_cells()];
                for a in 0..3 {
                    for side in [false, true] {
                        let nb = match side {
                            false if pos[a] > 0 => c - strides[a],
                            true if pos[a] + 1 < lim[a] => c + strides[a],
                            _ => continue,
                        };
                        if cur[nb] < floor || cur[nb] < cur[c] {
                            continue;
                        }
                        // A fold (a = 0) moves neither the tip nor the heading.
                        let (ib, hb, _) = lat.coords(nb);
                        let travel = if a == 0 { Some(0.0) } else { lat.travel((k, ib, hb), (k, i, h)) };
                        let Some(travel) = travel else { continue };
                        let step = lat.move_cost(travel, usize::from(a == 0));
                        // This slice's coverage becomes c's, and stopping costs extra.
                        let swap = cover(nb) - cover(c) + goal.stop_weight;
                        if cur[nb] == cur[c] && costs[nb] + step + swap >= costs[c] {
                            continue;
                        }
                        let mut v = cur[nb].min(measure(k, c, &mut clear));
                        if v > cur[c] && v >= floor {
                            v = v.min(on_the_way(k, nb, k, c, clear[c].min(clear[nb]), v));
                        }
                        let m = costs[nb] + swap + step * if clear[c] < NEAR { NEAR_MOVE } else { 1.0 };
                        if v > cur[c] || (v == cur[c] && m < costs[c]) {
                            (cur[c], costs[c]) = (v, m);
                            from[k * cells + c] = (cells + nb) as u32;
                        }
                    }
                }
            }
        }
        if !cur.iter().any(|&v| v >= floor) {
            // The first slice the search cannot reach clear: its best measured configuration
            // (a path is as wide as its narrowest cell, so none gets further).
            let measured_best = (0..cells).filter(|&c| !clear[c].is_nan()).max_by(|&a, &b| cur[a].total_cmp(&cur[b]));
            blocked = Some(measured_best.map_or((k, start, NONE), |c| (k, c, cur[c])));
            break;
        }
        std::mem::swap(&mut prev, &mut cur);
        std::mem::swap(&mut costs_prev, &mut costs);
        std::mem::swap(&mut clear_prev, &mut clear);
    }
    if let Some((k, c, margin)) = blocked {
        let q = lat.configuration(k, c);
        lat.place_cell(k, c, &mut pts);
        let (_, agent) = lat.clearance(&pts, f64::NEG_INFINITY);
        return Certificate {
            passable: false,
            margin_m: margin,
            bottleneck: q,
            bottleneck_agent: agent,
            bottleneck_point: [pts[agent].x, pts[agent].y],
            path: Vec::new(),
            measured,
        };
    }
    let last = lat.slices - 1;
    let goal = (0..cells)
        .max_by(|&a, &b| prev[a].total_cmp(&prev[b]).then(costs_prev[b].total_cmp(&costs_prev[a])))
        .unwrap_or(0);
    // The widest path, back from the goal.
    let mut cells_on_path = vec![(last, goal)];
    let (mut k, mut c) = (last, goal);
    loop {
        let p = from[k * cells + c] as usize;
        if p == START as usize {
            break;
        }
        (k, c) = if p < cells { (k - 1, p) } else { (k, p - cells) };
        cells_on_path.push((k, c));
    }
    cells_on_path.reverse();
    let path: Vec<Configuration> = cells_on_path.iter().map(|&(k, c)| lat.configuration(k, c)).collect();
    let closest = check_configurations(lat.course, &lat.form, &path, check_m);
    Certificate {
        passable: closest.clearance_m >= floor,
        margin_m: closest.clearance_m,
        bottleneck: closest.at,
        bottleneck_agent: closest.agent,
        bottleneck_point: closest.point,
        path,
        measured,
    }
}

/// The tip's position (m) and the world heading (rad) at configuration `q` of `course`.
pub fn tip_pose(course: &Course, q: &Configuration) -> (Vec2, f64) {
    let (p, h) = course.point_at(q.s);
    (p + q.lateral_m * Vec2::new(-h.sin(), h.cos()), h + q.heading_offset)
}

/// Where a checked path comes closest to the walls.
#[derive(Clone, Copy, Debug)]
pub struct Closest {
    /// The least clearance (m).
    pub clearance_m: f64,
    /// The configuration there.
    pub at: Configuration,
    /// The agent, and where it is (m).
    pub agent: usize,
    pub point: [f64; 2],
}

/// Flies `path` in the world (each move from one configuration to the next as a straight move
/// of the tip, a turn and a fold, continuous where the centre line bends), cut until no agent
/// moves more than `check_m` between two tests, each agent measured as the env measures it.
pub fn check_configurations(course: &Course, form: &Formation, path: &[Configuration], check_m: f64) -> Closest {
    let n = form.linkage.n_agents();
    let mut shaper = Shaper::new(form.linkage);
    let (mut shape, mut last, mut prev, mut pts) =
        (vec![Vec2::zeros(); n], vec![Vec2::zeros(); n], vec![Vec2::zeros(); n], vec![Vec2::zeros(); n]);
    let measure = |pts: &[Vec2], q: Configuration| {
        let (clearance_m, agent) = exact_clearance(course, form.radius, pts);
        Closest { clearance_m, at: q, agent, point: [pts[agent].x, pts[agent].y] }
    };
    let (tip, heading) = tip_pose(course, &path[0]);
    shaper.shape(path[0].theta, &mut shape);
    pose_world(tip, heading.sin_cos(), &shape, &mut last);
    let mut worst = measure(&last, path[0]);
    for w in path.windows(2) {
        let (qa, qb) = (w[0], w[1]);
        let ((ta, ha), (tb, hb)) = (tip_pose(course, &qa), tip_pose(course, &qb));
        let turn = wrap_angle(hb - ha);
        let mut cuts = 1usize;
        // More cuts of this move until successive tests are at most `check_m` apart.
        worst = loop {
            prev.copy_from_slice(&last);
            let mut found = worst;
            let mut need = None;
            for j in 1..=cuts {
                let f = j as f64 / cuts as f64;
                let lerp = |a: f64, b: f64| a + f * (b - a);
                let q = Configuration {
                    s: lerp(qa.s, qb.s),
                    lateral_m: lerp(qa.lateral_m, qb.lateral_m),
                    heading_offset: lerp(qa.heading_offset, qb.heading_offset),
                    theta: lerp(qa.theta, qb.theta),
                };
                shaper.shape(q.theta, &mut shape);
                pose_world(ta + f * (tb - ta), (ha + f * turn).sin_cos(), &shape, &mut pts);
                let moved = prev.iter().zip(&pts).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
                if moved > check_m && cuts < 1 << 20 {
                    need = Some((cuts * 2).max((cuts as f64 * moved / check_m).ceil() as usize));
                    break;
                }
                let here = measure(&pts, q);
                if here.clearance_m < found.clearance_m {
                    found = here;
                }
                prev.copy_from_slice(&pts);
            }
            match need {
                Some(n) => cuts = n,
                None => break found,
            }
        };
        std::mem::swap(&mut last, &mut prev);
    }
    worst
}

/// The least clearance of agents of `radius` at `pts` (m) and its agent, each measured exactly
/// as the env measures it (no bounds: where walls end in the open, the capped distance the env
/// reads is not 1-Lipschitz, so the field's bounds may not hold).
fn exact_clearance(course: &Course, radius: f64, pts: &[Vec2]) -> (f64, usize) {
    let least = pts.iter().map(|p| course.gallery.signed_distance_capped(*p)).enumerate();
    let (at, d) = least.min_by(|a, b| a.1.total_cmp(&b.1)).expect("a formation has agents");
    (d - radius, at)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::linkage::LinkageConfig;
    use crate::world::gallery::{Gallery, Side, Wall};

    const RADIUS: f64 = 0.03;

    /// The default lattice over the offsets and headings a straight corridor needs.
    fn small() -> CheckConfig {
        CheckConfig { max_lateral_m: 0.36, max_heading_deg: 20.0, ..Default::default() }
    }

    fn arrow() -> Linkage {
        Linkage::new(&LinkageConfig::uniform(9, 2, 0.1).unwrap()).unwrap()
    }

    /// The certificate of `course` for the arrow folding down to `theta_min`, not backing up.
    fn certify_arrow(course: &Course, theta_min: f64, cfg: &CheckConfig) -> Result<Certificate> {
        let linkage = arrow();
        certify(course, &Formation { linkage: &linkage, radius: RADIUS, theta_min, reverse: false }, cfg)
    }

    /// The half-span of the arrow at joint angle `theta` heading +x, plus the radius: the
    /// narrowest half-corridor it fits at that angle (m).
    fn fits(theta: f64) -> f64 {
        let mut out = vec![Vec2::zeros(); 9];
        Shaper::new(&arrow()).shape(theta, &mut out);
        out.iter().map(|p| p.y.abs()).fold(0.0, f64::max) + RADIUS
    }

    /// The course between the walls `upper` (solid above) and `lower` (solid below) about the
    /// centre line `centre`, starting at s = 0.5.
    fn course(upper: &[[f64; 2]], lower: &[[f64; 2]], centre: &[[f64; 2]], exit_s: f64) -> Course {
        let walls =
            vec![Wall::new(upper, Side::Left, "upper").unwrap(), Wall::new(lower, Side::Right, "lower").unwrap()];
        let cl = centre.iter().map(|p| Vec2::new(p[0], p[1])).collect();
        Course::new(Gallery::from_walls(walls), cl, 0.5, exit_s, "gallery").unwrap()
    }

    /// A straight neck of half-width `hw` from x = 2 to 3.5 with 0.3 m ramps (the centre line
    /// starts at x = −0.5, so s = x + 0.5; the arrow's widest agents trail its tip by 0.39 m).
    fn straight_neck(hw: f64) -> Course {
        let up = [[-1.0, 0.6], [1.7, 0.6], [2.0, hw], [3.5, hw], [3.8, 0.6], [6.0, 0.6]];
        let lo = up.map(|[x, y]| [x, -y]);
        course(&up, &lo, &[[-0.5, 0.0], [5.5, 0.0]], 4.2)
    }

    /// The verdict on a straight neck of half-width `crit + delta` for delta = ±1 mm and
    /// +2 cm; the margin and where the path flies through the neck when it passes.
    fn flips_at(crit: f64, theta_min: f64, cfg: &CheckConfig, through: impl Fn(&Configuration) -> bool) {
        for delta in [0.001, -0.001, 0.02] {
            let c = certify_arrow(&straight_neck(crit + delta), theta_min, cfg).unwrap();
            assert_eq!(c.passable, delta > 0.0, "half-width crit {delta:+}: {c:?}");
            if c.passable {
                assert!((c.margin_m - delta).abs() < 5e-4, "margin {} for {delta}", c.margin_m);
                assert!((2.8..=4.5).contains(&c.bottleneck.s), "the bottleneck is in the neck: {:?}", c.bottleneck);
                let inside: Vec<_> = c.path.iter().filter(|q| (3.0..3.9).contains(&q.s)).collect();
                let off: Vec<_> = inside.iter().filter(|q| !through(q)).collect();
                assert!(!inside.is_empty() && (delta > 0.01 || off.is_empty()), "{off:?}");
            } else {
                assert!(c.path.is_empty() && c.margin_m < 5e-4);
                assert!((2.3..=3.1).contains(&c.bottleneck.s), "blocked at the neck: {:?}", c.bottleneck);
            }
        }
    }

    #[test]
    fn a_straight_neck_is_passable_exactly_when_the_folded_arrow_fits() {
        let theta_min = 30f64.to_radians();
        // Heading along the line: the arrow folded to θ_min, symmetric about it.
        let along = CheckConfig { max_heading_deg: 0.0, ..small() };
        let on_line = |q: &Configuration| q.theta == theta_min && q.lateral_m == 0.0 && q.heading_offset == 0.0;
        flips_at(fits(theta_min), theta_min, &along, on_line);
        // Heading free: the arrow turned by θ_min / 2 lays one arm along the neck and spans
        // only L sin θ_min across it (0.2 m for arms of 0.4 m at 30°, against 2 L sin 15° =
        // 0.207 m), its tip 0.1 m off the line.
        let tilted =
            |q: &Configuration| q.theta == theta_min && (q.heading_offset.abs() - theta_min / 2.0).abs() < 1e-9;
        flips_at(0.4 * theta_min.sin() / 2.0 + RADIUS, theta_min, &small(), tilted);
    }

    #[test]
    fn an_offset_neck_is_flown_translating_with_the_heading_off_the_centre_line() {
        // The hall, then a neck 0.25 m to its left behind 0.3 m ramps: the centre line bends
        // by 40° into it and out again. The certified path keeps the heading on the neck's
        // axis through the bends and folds to fit it with its 1 cm to spare.
        let theta_min = 30f64.to_radians();
        let hw = fits(theta_min) + 0.01;
        let (y, x0, x1) = (0.25, 2.5, 4.0);
        let up = [[-1.0, 0.6], [x0 - 0.3, 0.6], [x0, y + hw], [x1, y + hw], [x1 + 0.3, 0.6], [7.0, 0.6]];
        let lo = [[-1.0, -0.6], [x0 - 0.3, -0.6], [x0, y - hw], [x1, y - hw], [x1 + 0.3, -0.6], [7.0, -0.6]];
        let centre = [[-0.5, 0.0], [x0 - 0.3, 0.0], [x0, y], [x1, y], [x1 + 0.3, 0.0], [6.5, 0.0]];
        let c = course(&up, &lo, &centre, 5.6);
        let cfg = CheckConfig { max_lateral_m: 0.4, ..Default::default() };
        let cert = certify_arrow(&c, theta_min, &cfg).unwrap();
        assert!(cert.passable, "{cert:?}");
        assert!(cert.margin_m > 0.0005 && cert.margin_m < 0.0105, "margin {}", cert.margin_m);
        let bend = (y / 0.3f64).atan();
        let ramp_in = |q: &&Configuration| (2.7..2.7 + 0.3 / bend.cos()).contains(&q.s);
        // Past the bend's first slice (where it turns), the world heading stays near the axis.
        let turned: Vec<_> = cert.path.iter().filter(ramp_in).map(|q| (q.heading_offset + bend).abs()).collect();
        assert!(
            turned.len() > 3 && turned[1..].iter().all(|&e| e < 10f64.to_radians()),
            "heading on the axis: {turned:?}"
        );
    }

    #[test]
    fn a_long_narrow_corridor_needs_theta_min_all_along() {
        let theta_min = 40f64.to_radians();
        let hw = fits(theta_min) + 0.004;
        let up = [[-1.0, 0.6], [1.2, 0.6], [1.5, hw], [6.5, hw]];
        let lo = up.map(|[x, y]| [x, -y]);
        let c = course(&up, &lo, &[[-0.5, 0.0], [6.5, 0.0]], 5.8);
        let cert = certify_arrow(&c, theta_min, &small()).unwrap();
        assert!(cert.passable, "{cert:?}");
        let inside: Vec<_> = cert.path.iter().filter(|q| q.s > 2.6).collect();
        assert!(inside.len() > 50 && inside.iter().all(|q| q.theta == theta_min), "folded all along");
        // Folding 10° less is too wide for it, tilted or not.
        let stiff = certify_arrow(&c, theta_min + 10f64.to_radians(), &small()).unwrap();
        assert!(!stiff.passable && stiff.bottleneck.s < 2.6, "{:?}", stiff.bottleneck);
    }

    #[test]
    fn bad_settings_name_their_key() {
        let c = straight_neck(0.3);
        for (cfg, key) in [
            (CheckConfig { step_s_m: 0.0, ..Default::default() }, "check.step_s_m"),
            (CheckConfig { max_heading_deg: 120.0, ..Default::default() }, "check.max_heading_deg"),
            (CheckConfig { step_lateral_m: 1e-5, ..Default::default() }, "check"),
        ] {
            let e = certify_arrow(&c, 0.5, &cfg).unwrap_err();
            assert_eq!(e.key, key, "{e}");
        }
    }
}
