//! The random galleries of the default generator knobs, as envs draw them, pinned: with the
//! pillars family's weight 0, the same walls, centre line, start and exit, bit for bit, as the
//! generator drew before its coverage knobs (`gallery.random.short_ramp_prob` and the rest) and
//! its pillars existed (the hash was computed from that generator: the recorded planner actions
//! of `tests/fixtures/planners.npz` replay on these); with the default mixture, the galleries
//! `tests/fixtures/bit_identity.json` and `facades.json` were recorded on.

use rand::SeedableRng;
use std::sync::Arc;
use vl_gym::task::config::EnvConfig;
use vl_gym::task::env::Task;
use vl_gym::world::build::CourseSource;
use vl_gym::world::config::{CourseConfig, FamilyWeights, RandomGalleryConfig};
use vl_gym::world::course::Course;

/// FNV-1a over the bits of every wall vertex, centre-line vertex, start and exit.
fn fingerprint<'a>(courses: impl Iterator<Item = &'a Course>) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |v: f64| {
        for b in v.to_bits().to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for c in courses {
        for w in c.gallery.walls() {
            w.points().iter().flat_map(|p| [p.x, p.y]).for_each(&mut eat);
            eat(f64::NAN);
        }
        c.centerline().iter().flat_map(|p| [p.x, p.y]).for_each(&mut eat);
        [c.start_s, c.exit_s].into_iter().for_each(&mut eat);
    }
    h
}

#[test]
fn the_default_knobs_draw_the_galleries_of_before() {
    let before = FamilyWeights { pillars: 0.0, ..Default::default() };
    assert_eq!(fingerprint_of(&before), 0x8cca_37b0_71d0_72af, "without pillars, the galleries drawn before");
}

#[test]
fn the_default_mixture_draws_the_galleries_recorded() {
    let h = fingerprint_of(&FamilyWeights::default());
    assert_eq!(
        h, 0x2469_2617_27db_eeca,
        "the default mixture must draw the galleries the bit-identity fixtures were recorded on"
    );
}

/// The fingerprint of the first 20 seeds' galleries and an 8-gallery pool of each of a set of
/// configs: `mixture` at five difficulties and a spread, and each of the first four families alone.
fn fingerprint_of(mixture: &FamilyWeights) -> u64 {
    let only = |w: [f64; 4]| FamilyWeights { necks: w[0], funnel: w[1], bends: w[2], open: w[3], pillars: 0.0 };
    let of = |difficulty: f64| RandomGalleryConfig { difficulty, families: mixture.clone(), ..Default::default() };
    let mut cfgs: Vec<RandomGalleryConfig> = [0.0, 0.25, 0.5, 0.8, 1.0].iter().map(|&d| of(d)).collect();
    cfgs.push(RandomGalleryConfig { difficulty_max: Some(0.9), ..of(0.2) });
    for (f, d) in [
        ([1.0, 0.0, 0.0, 0.0], 1.0),
        ([0.0, 1.0, 0.0, 0.0], 0.7),
        ([0.0, 0.0, 1.0, 0.0], 1.0),
        ([0.0, 0.0, 0.0, 1.0], 0.6),
    ] {
        cfgs.push(RandomGalleryConfig { difficulty: d, families: only(f), ..Default::default() });
    }
    let mut courses = Vec::new();
    for cfg in &cfgs {
        // The first 20 seeds of an env's random galleries, and an 8-gallery pool.
        let task = Task::new(EnvConfig { gallery: CourseConfig::Random(cfg.clone()), ..Default::default() }).unwrap();
        let mut course = Arc::new(Course::paper());
        for seed in 0..20 {
            task.courses.draw_into(&mut rand::rngs::StdRng::seed_from_u64(seed), &mut course);
            courses.push(course.clone());
        }
        let pool = CourseConfig::Pool { size: 8, seed: 3, random: cfg.clone() };
        let task = Task::new(EnvConfig { gallery: pool, ..Default::default() }).unwrap();
        let CourseSource::Pool(pool) = &task.courses else { panic!("a pool") };
        courses.extend(pool.members().iter().cloned());
    }
    fingerprint(courses.iter().map(|c| &**c))
}
