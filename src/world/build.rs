//! Configs to worlds: a scenario's [`GalleryConfig`] to a [`Gallery`], the task's
//! [`CourseConfig`] to a [`Course`] (fixed, explicit or generated).

use crate::error::{ConfigError, Result};
use crate::sim::geometry::Vec2;
use crate::world::config::{CourseConfig, GalleryConfig, RandomGalleryConfig, WallConfig};
use crate::world::course::Course;
use crate::world::gallery::{Gallery, Wall, walls_crossing};
use crate::world::generator::{Footprint, random_course, random_course_into};
use crate::world::suite::suite_gallery;
use rand::{Rng, RngExt, SeedableRng};
use std::sync::{Arc, OnceLock};

/// Builds and validates the gallery a config names.
pub fn build_gallery(cfg: &GalleryConfig) -> Result<Gallery> {
    match cfg {
        GalleryConfig::None {} => Ok(Gallery::default()),
        GalleryConfig::Paper {} => Ok(Gallery::paper()),
        GalleryConfig::Walls { walls } => Ok(Gallery::from_walls(walls_of(walls)?)),
    }
}

/// Builds the course a config names; random courses draw from `rng`, for a formation of
/// footprint `foot` (folded at θ_min).
pub fn build_course(cfg: &CourseConfig, foot: &Footprint, rng: &mut impl Rng) -> Result<Course> {
    match cfg {
        CourseConfig::Paper {} => Ok(Course::paper()),
        CourseConfig::Random(r) => Ok(random_course(r, foot, rng)),
        CourseConfig::Pool { size, seed, random } => Ok(pool_member(random, foot, *seed, rng.random_range(0..*size))),
        CourseConfig::Suite { name } => build_course(&suite_gallery(name)?.course_config(), foot, rng),
        CourseConfig::Walls { walls, centerline, start_s, exit_s } => {
            let cl: Vec<Vec2> = centerline.iter().map(|p| Vec2::new(p[0], p[1])).collect();
            let length: f64 = cl.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
            let course = Course::new(
                Gallery::from_walls(walls_of(walls)?),
                cl,
                *start_s,
                exit_s.unwrap_or(length - 0.5),
                "gallery",
            )?;
            if let Some((i, end, p, s)) = course.open_end_inside() {
                return Err(ConfigError::new(
                    format!("gallery.walls[{i}]"),
                    format!(
                        "its {} point ({:.3}, {:.3}) ends the wall in the open at s = {s:.3} m, between start_s = {} \
                         and exit_s = {}: beyond an open end the solid side runs on along the end segment, an obstacle \
                         nobody drew; run the wall back past the start or on past the exit, or close it (last point = first)",
                        ["first", "last"][end],
                        p.x,
                        p.y,
                        course.start_s,
                        course.exit_s
                    ),
                ));
            }
            Ok(course)
        }
    }
}

/// Most wall vertices and metres of wall in one gallery: the segment grids grow with both.
const MAX_WALL_POINTS: usize = 100_000;
const MAX_WALL_LENGTH_M: f64 = 1e5;

/// Validated walls, named `gallery.walls[i]` in errors.
fn walls_of(cfg: &[WallConfig]) -> Result<Vec<Wall>> {
    let walls = cfg
        .iter()
        .enumerate()
        .map(|(i, w)| Wall::new(&w.points, w.solid, &format!("gallery.walls[{i}]")))
        .collect::<Result<Vec<Wall>>>()?;
    let points: usize = walls.iter().map(|w| w.points().len()).sum();
    let length: f64 = walls.iter().flat_map(|w| w.points().windows(2).map(|p| (p[1] - p[0]).norm())).sum();
    if points > MAX_WALL_POINTS || length > MAX_WALL_LENGTH_M {
        return Err(ConfigError::new(
            "gallery.walls",
            format!(
                "at most {MAX_WALL_POINTS} points and {MAX_WALL_LENGTH_M} m of wall in all, got {points} points and {length:.0} m"
            ),
        ));
    }
    if let Some(((i, a), (j, b))) = walls_crossing(&walls) {
        return Err(ConfigError::new(
            format!("gallery.walls[{j}]"),
            format!(
                "crosses gallery.walls[{i}]: its segment {b} and their segment {a} cross (walls may touch, not cross)"
            ),
        ));
    }
    Ok(walls)
}

/// Member `i` of the pool `seed`: a random course from its own stream.
fn pool_member(cfg: &RandomGalleryConfig, foot: &Footprint, seed: u64, i: usize) -> Course {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&(i as u64).to_le_bytes());
    random_course(cfg, foot, &mut rand::rngs::StdRng::from_seed(key))
}

/// Random courses built once, when an episode first draws from them (so validating a config
/// builds none); member i depends only on the seed and i.
#[derive(Debug)]
pub struct Pool {
    random: RandomGalleryConfig,
    size: usize,
    seed: u64,
    foot: Footprint,
    members: OnceLock<Arc<[Arc<Course>]>>,
}

impl Pool {
    /// The members, built on the first call.
    pub fn members(&self) -> &[Arc<Course>] {
        self.members.get_or_init(|| {
            (0..self.size).map(|i| Arc::new(pool_member(&self.random, &self.foot, self.seed, i))).collect()
        })
    }

    /// Whether the members have been built.
    pub fn is_built(&self) -> bool {
        self.members.get().is_some()
    }
}

/// Where an episode's course comes from: a course built once, a pool of them, or the generator.
#[derive(Clone, Debug)]
pub enum CourseSource {
    /// The same course every episode.
    Fixed(Arc<Course>),
    /// Courses built once; each episode draws one.
    Pool(Arc<Pool>),
    /// A fresh random course every episode, for a formation of this footprint.
    Random(Box<RandomGalleryConfig>, Footprint),
}

impl CourseSource {
    /// Validates `cfg` and builds a fixed course once (a pool is built when first drawn from),
    /// for a formation of footprint `foot`. Errors name keys under `gallery`.
    pub fn new(cfg: &CourseConfig, foot: &Footprint) -> Result<Self> {
        cfg.validate()?;
        match cfg {
            CourseConfig::Random(rc) => Ok(Self::Random(Box::new(rc.clone()), *foot)),
            CourseConfig::Pool { size, seed, random } => Ok(Self::Pool(Arc::new(Pool {
                random: random.clone(),
                size: *size,
                seed: *seed,
                foot: *foot,
                members: OnceLock::new(),
            }))),
            fixed => {
                let mut unused = rand::rngs::StdRng::seed_from_u64(0);
                Ok(Self::Fixed(Arc::new(build_course(fixed, foot, &mut unused)?)))
            }
        }
    }

    /// This episode's course into `course`; random ones draw from `rng` and are built in
    /// `course`'s buffers when no one else holds it.
    pub fn draw_into(&self, rng: &mut impl Rng, course: &mut Arc<Course>) {
        match (self, Arc::get_mut(course)) {
            (Self::Fixed(c), _) => *course = c.clone(),
            (Self::Pool(p), _) => {
                let members = p.members();
                *course = members[rng.random_range(0..members.len())].clone();
            }
            (Self::Random(rc, foot), Some(c)) => random_course_into(rc, foot, rng, c),
            (Self::Random(rc, foot), None) => *course = Arc::new(random_course(rc, foot, rng)),
        }
    }
}
