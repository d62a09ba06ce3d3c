//! The learned planner in the simulator, without Python: the shipped graph read and flown by
//! the core alone.

use vl_gym::plan::policy::OnnxPolicy;
use vl_gym::scenario::{Scenario, ScenarioConfig, builtin};
use vl_gym::sim::schedules::ScheduleConfig;

const SHIPPED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/vl_gym/pretrained/dagger_gallery/policy.onnx");

#[test]
fn the_shipped_policy_flies_the_papers_gallery_without_a_collision() {
    let policy = OnnxPolicy::load(SHIPPED, "schedule.model").unwrap();
    let mut cfg: ScenarioConfig = builtin("gallery_learned").unwrap();
    let ScheduleConfig::Policy { model } = &mut cfg.schedule else { panic!("gallery_learned flies a policy") };
    *model = SHIPPED.to_string();
    let (tr, env) = policy.fly_scenario(&Scenario::new(cfg).unwrap()).unwrap();
    assert!(matches!(env.gallery, vl_gym::world::config::CourseConfig::Paper {}));
    let m = tr.metrics.as_ref().unwrap();
    assert_eq!((m.wall_collisions, m.agent_collisions), (0, 0));
    assert_eq!(*tr.past_exit.last().unwrap() as usize, tr.n, "every agent past the exit");
}

#[test]
fn a_file_that_is_not_a_graph_is_refused_with_its_key() {
    let err = OnnxPolicy::load(file!(), "schedule.model").unwrap_err();
    assert!(err.key == "schedule.model" && err.reason.contains("cannot read the ONNX graph"), "{err}");
    let err = OnnxPolicy::load("no/such.onnx", "model").unwrap_err();
    assert!(err.key == "model" && err.reason.contains("cannot read"), "{err}");
}
