//! Prints the metrics of every built-in scenario: `cargo run --release --example metrics`.
fn main() {
    for (name, _) in vl_gym::scenario::BUILTIN_SCENARIOS {
        let cfg = vl_gym::scenario::builtin(name).expect("built-in config parses");
        let sc = vl_gym::scenario::Scenario::new(cfg).expect("built-in config is valid");
        let m = sc.run().metrics.expect("metrics");
        println!("{name}: {}", serde_json::to_string_pretty(&m).unwrap());
    }
}
