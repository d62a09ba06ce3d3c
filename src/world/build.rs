//! Configs to worlds: a scenario's [`GalleryConfig`] to a [`Gallery`], the task's
//! [`CourseConfig`] to a [`Course`] (fixed, explicit or generated).

use crate::error::{ConfigError, Result};
use crate::sim::geometry::Vec2;
use crate::world::config::{CourseConfig, GalleryConfig, RandomGalleryConfig, WallConfig};
use crate::world::course::Course;
use crate::world::gallery::{Gallery, MAX_COORD_M, Wall, walls_crossing};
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
        CourseConfig::Random(r) => {
            fits_the_world(r, foot, "gallery")?;
            Ok(random_course(r, foot, rng))
        }
        CourseConfig::Pool { size, seed, random } => {
            fits_the_world(random, foot, "gallery.random")?;
            Ok(pool_member(random, foot, *seed, rng.random_range(0..*size)))
        }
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

/// Refuses, naming `linkage` and the generator's knobs under `key`, a formation of footprint
/// `foot` too wide for the random galleries of `cfg` to stay in the world (±[`MAX_COORD_M`]).
/// The generator's centre line starts at the origin and is at most
/// [`RandomGalleryConfig::longest_m`] long; its walls lie within the hall's half-width of it,
/// the largest of the open and wide halls' and the footprint's half-width plus the margin (a
/// corridor always holds the folded formation). The sum must stay inside the world.
pub fn fits_the_world(cfg: &RandomGalleryConfig, foot: &Footprint, key: &str) -> Result<()> {
    let hall = cfg.open_half_width_m[1].max(if cfg.wide_hall_prob > 0.0 { cfg.wide_hall_half_width_m[1] } else { 0.0 });
    let narrowest = foot.half_width_m + cfg.margin_m;
    // A metre to spare for rounding and the walls' corners.
    let room = MAX_COORD_M - cfg.longest_m() - 1.0;
    if narrowest.max(hall) <= room {
        return Ok(());
    }
    Err(ConfigError::new(
        "linkage",
        format!(
            "the formation folded at limits.theta_min_deg has a half-span of {:.1} m (agent radius included), too \
             wide for the world: a random gallery's corridor holds it with {key}.margin_m to spare along a centre \
             line of up to {:.0} m ({key}.max_sections × {key}.length_m[1]), so its walls would leave the world's \
             ±{MAX_COORD_M} m; a half-span of at most {:.1} m fits (fewer agents, a shorter spacing_m or a larger \
             limits.theta_min_deg)",
            foot.half_width_m,
            cfg.longest_m(),
            (room - cfg.margin_m).max(0.0),
        ),
    ))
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
            CourseConfig::Random(rc) => {
                fits_the_world(rc, foot, "gallery")?;
                Ok(Self::Random(Box::new(rc.clone()), *foot))
            }
            CourseConfig::Pool { size, seed, random } => {
                fits_the_world(random, foot, "gallery.random")?;
                Ok(Self::Pool(Arc::new(Pool {
                    random: random.clone(),
                    size: *size,
                    seed: *seed,
                    foot: *foot,
                    members: OnceLock::new(),
                })))
            }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The widest formation `fits_the_world` lets through gets galleries inside the world, every
    /// family and knob; one a metre wider is refused by key before any is drawn.
    #[test]
    fn the_widest_formation_that_fits_gets_galleries_inside_the_world() {
        for cfg in [
            RandomGalleryConfig::default(),
            RandomGalleryConfig { max_sections: 20, length_m: [4.0, 50.0], ..RandomGalleryConfig::knobs_up(1.0) },
        ] {
            let widest = MAX_COORD_M - cfg.longest_m() - 1.0 - cfg.margin_m;
            let foot = Footprint { half_width_m: widest, length_m: 0.4 };
            assert!(fits_the_world(&cfg, &foot, "gallery").is_ok());
            for seed in 0..8 {
                // random_course panics on a vertex outside the world.
                let course = random_course(&cfg, &foot, &mut rand::rngs::StdRng::seed_from_u64(seed));
                assert!(course.exit_s > course.start_s);
            }
            let wider = Footprint { half_width_m: widest + 1.0, ..foot };
            let err = fits_the_world(&cfg, &wider, "gallery.random").unwrap_err();
            assert_eq!(err.key, "linkage");
            assert!(
                err.reason.contains("gallery.random.margin_m") && err.reason.contains(&format!("{widest:.1} m fits"))
            );
            let pool = CourseConfig::Pool { size: 2, seed: 0, random: cfg.clone() };
            assert_eq!(CourseSource::new(&pool, &wider).unwrap_err().key, "linkage");
            assert_eq!(CourseSource::new(&CourseConfig::Random(cfg), &wider).unwrap_err().key, "linkage");
        }
    }
}
