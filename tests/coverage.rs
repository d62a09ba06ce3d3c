//! The generator's coverage knobs turned up: every gallery drawn is one the passability
//! certificate certifies for the default env's formation.

use rand::SeedableRng;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use vl_gym::plan::certificate::{CheckConfig, Formation, certify};
use vl_gym::task::config::EnvConfig;
use vl_gym::task::env::Task;
use vl_gym::world::config::{CourseConfig, FamilyWeights, RandomGalleryConfig};
use vl_gym::world::course::Course;

/// The configs drawn from: difficulties 0, 0.5 and 1, for the default mixture and each of
/// the necks, bends, open and pillars families alone, and the pillars family at the default knobs.
fn configs() -> Vec<RandomGalleryConfig> {
    let pillars = FamilyWeights::only("pillars").unwrap();
    let defaults =
        [0.0, 0.5, 1.0].map(|d| RandomGalleryConfig { difficulty: d, families: pillars.clone(), ..Default::default() });
    let mut families = vec![FamilyWeights::default()];
    families.extend(["necks", "bends", "open", "pillars"].map(|f| FamilyWeights::only(f).unwrap()));
    [0.0, 0.5, 1.0]
        .iter()
        .flat_map(|&d| {
            families
                .iter()
                .map(move |f| RandomGalleryConfig { families: f.clone(), ..RandomGalleryConfig::knobs_up(d) })
        })
        .chain(defaults)
        .collect()
}

/// Certifies `draws` galleries, draw `i` from config `i mod configs` and seed `i`, on all
/// cores; panics naming every one not certified passable.
fn certify_draws(draws: usize, check: &CheckConfig) {
    let tasks: Vec<Task> = configs()
        .into_iter()
        .map(|r| Task::new(EnvConfig { gallery: CourseConfig::Random(r), ..Default::default() }).unwrap())
        .collect();
    let (next, failed) = (AtomicUsize::new(0), Mutex::new(Vec::new()));
    let started = std::time::Instant::now();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                let mut course = Arc::new(Course::paper());
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= draws {
                        break;
                    }
                    let task = &tasks[i % tasks.len()];
                    task.courses.draw_into(&mut rand::rngs::StdRng::seed_from_u64(i as u64), &mut course);
                    let cert = certify(&course, &Formation::of(task), check).unwrap();
                    if !cert.passable {
                        let CourseConfig::Random(r) = &task.cfg.gallery else { unreachable!() };
                        let line = format!(
                            "draw {i} (difficulty {}, families {:?}): margin {:.4} m at {:?}",
                            r.difficulty, r.families, cert.margin_m, cert.bottleneck
                        );
                        failed.lock().unwrap().push(line);
                    }
                }
            });
        }
    });
    let failed = failed.into_inner().unwrap();
    println!(
        "{} of {draws} draws certified passable in {:.1} s",
        draws - failed.len(),
        started.elapsed().as_secs_f64()
    );
    assert!(failed.is_empty(), "not certified:\n{}", failed.join("\n"));
}

/// The coarse lattice: a quarter of the default's steps in each of four dimensions.
fn coarse() -> CheckConfig {
    CheckConfig {
        step_s_m: 0.1,
        step_lateral_m: 0.04,
        step_heading_deg: 10.0,
        step_theta_deg: 10.0,
        ..Default::default()
    }
}

/// One draw from each config.
#[test]
fn turned_up_draws_are_certified_on_the_coarse_lattice() {
    certify_draws(configs().len(), &coarse());
}

/// `VL_COVERAGE_DRAWS` draws (default 240: some 15 minutes on two cores) on the coarse
/// lattice; with `VL_COVERAGE_FINE=1` on the default one (about a minute of CPU a draw).
#[test]
#[ignore = "minutes: run with --ignored in release mode"]
fn many_turned_up_draws_are_certified() {
    let draws = std::env::var("VL_COVERAGE_DRAWS").ok().and_then(|v| v.parse().ok()).unwrap_or(240);
    let check = if std::env::var("VL_COVERAGE_FINE").is_ok() { CheckConfig::default() } else { coarse() };
    certify_draws(draws, &check);
}

/// No drawn course ends a wall in the open between its start and exit (where the wall's solid
/// side would run on across the way; explicit courses are refused for it).
#[test]
fn no_draw_ends_a_wall_in_the_open_inside_the_course() {
    let mut all = configs();
    all.extend([0.0, 0.5, 1.0].map(|d| RandomGalleryConfig { difficulty: d, ..Default::default() }));
    let mut course = Arc::new(Course::paper());
    for (i, r) in all.into_iter().cycle().take(600).enumerate() {
        let task = Task::new(EnvConfig { gallery: CourseConfig::Random(r), ..Default::default() }).unwrap();
        task.courses.draw_into(&mut rand::rngs::StdRng::seed_from_u64(i as u64), &mut course);
        assert_eq!(course.open_end_inside(), None, "draw {i}");
    }
}
