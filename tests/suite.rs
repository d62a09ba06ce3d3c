//! The hand-designed suite: every file is listed, builds, and is passable at θ_min.

use rand::SeedableRng;
use vl_gym::task::config::EnvConfig;
use vl_gym::task::env::Task;
use vl_gym::world::build::build_course;
use vl_gym::world::config::CourseConfig;
use vl_gym::world::course::Course;
use vl_gym::world::generator::Footprint;
use vl_gym::world::suite::{SUITE, suite_gallery};

/// Room kept beyond the formation's half-span at θ_min plus the agent radius, each side (m).
const MARGIN: f64 = 0.01;

fn course(name: &str, half_width: f64) -> Course {
    let cfg = CourseConfig::Suite { name: name.into() };
    let foot = Footprint { half_width_m: half_width, length_m: 0.41 };
    build_course(&cfg, &foot, &mut rand::rngs::StdRng::seed_from_u64(0)).unwrap()
}

/// The widest free run across the centre line's normal at arc length `s` (m), to 5 mm.
fn free_width(c: &Course, s: f64) -> f64 {
    c.free_interval(s, 3.0, 0.005).map_or(0.0, |(lo, hi)| hi - lo + 0.005)
}

#[test]
fn every_file_is_listed_and_builds() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/galleries");
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.unwrap().file_name().into_string().ok())
        .filter_map(|f| f.strip_suffix(".toml").map(str::to_string))
        .collect();
    files.sort();
    let listed: Vec<&str> = SUITE.iter().map(|(n, _)| *n).collect();
    assert_eq!(files, listed);
    assert!(listed.len() >= 24);
    for (name, _) in SUITE {
        let g = suite_gallery(name).unwrap();
        assert_eq!(g.name, name);
        assert!(!g.description.is_empty());
        course(name, 0.23);
    }
    assert_eq!(suite_gallery("nope").unwrap_err().key, "gallery.name");
}

#[test]
fn every_gallery_is_passable_at_theta_min() {
    let task = Task::new(EnvConfig::default()).unwrap();
    let need = 2.0 * (task.passable_half_width + MARGIN);
    // The start holds the formation as a line across the corridor (theta = 180 deg).
    let line = 2.0 * (task.half_span(std::f64::consts::PI) + task.cfg.agents.radius_m);
    for (name, _) in SUITE {
        let c = course(name, task.passable_half_width);
        assert!(c.exit_s < c.length(), "{name}: exit beyond the centre line");
        let (mut narrowest, mut s) = (f64::INFINITY, c.start_s - 0.4);
        while s <= c.exit_s + 0.4 {
            narrowest = narrowest.min(free_width(&c, s));
            s += 0.02;
        }
        assert!(narrowest >= need, "{name}: {narrowest:.3} m free somewhere, needs {need:.3} m");
        assert!(free_width(&c, c.start_s) >= line, "{name}: the start has no room for the line");
    }
}
