//! End to end: the real launcher spawns worldsim and one agent process per
//! UAV over iceoryx2 and flies a scenario; the assertions read what it wrote.

use swarm_tests::{Run, launch};

fn f(run: &Run, key: &str) -> f64 {
    run.summary[key]
        .as_f64()
        .unwrap_or_else(|| panic!("summary.{key} missing: {}\n{}", run.summary, run.stderr))
}

fn straight(config: &str) -> f64 {
    let text = std::fs::read_to_string(swarm_tests::root().join(config)).unwrap();
    let v: toml_like::Doc = toml_like::parse(&text);
    let (s, g) = (v.vec("start"), v.vec("goal"));
    ((g[0] - s[0]).powi(2) + (g[1] - s[1]).powi(2) + (g[2] - s[2]).powi(2)).sqrt()
}

/// Minimal reader of the `[mission]` start/goal lines (the config crate is
/// not a dependency of the tests: they check the binaries, not the library).
mod toml_like {
    pub struct Doc(Vec<(String, String)>);
    pub fn parse(text: &str) -> Doc {
        Doc(text
            .lines()
            .filter_map(|l| l.split_once('='))
            .map(|(k, v)| {
                (
                    k.trim().to_string(),
                    v.split('#').next().unwrap().trim().to_string(),
                )
            })
            .collect())
    }
    impl Doc {
        pub fn vec(&self, key: &str) -> Vec<f64> {
            let (_, v) = self.0.iter().find(|(k, _)| k == key).expect(key);
            v.trim_matches(|c| c == '[' || c == ']')
                .split(',')
                .map(|x| x.trim().parse().unwrap())
                .collect()
        }
    }
}

/// The mission criteria of the issue: goal reached, no collision, mission
/// time ≤ 1.25 × straight / v_pref, every path ≤ 1.10 × straight, no
/// disagreement.
fn assert_clean_flight(run: &Run, config: &str, v_pref: f64) {
    assert_eq!(
        run.code, 0,
        "launcher failed: {}\n{}",
        run.summary, run.stderr
    );
    assert_eq!(run.summary["outcome"], "reached_goal", "{}", run.summary);
    assert_eq!(f(run, "collisions"), 0.0);
    assert_eq!(f(run, "disagreements"), 0.0);
    let d = straight(config);
    assert!(
        f(run, "mission_time_s") <= 1.25 * d / v_pref,
        "mission time {} for {d} m",
        f(run, "mission_time_s")
    );
    for p in run.summary["path_length_m"].as_array().unwrap() {
        let p = p.as_f64().unwrap();
        assert!(p <= 1.10 * d && p >= d * 0.9, "path {p} for straight {d}");
    }
}

#[test]
fn open_field_6() {
    let run = launch("open_field_6", "configs/open-field.toml", &[]);
    assert_clean_flight(&run, "configs/open-field.toml", 1.6);
    assert_eq!(f(&run, "splits"), 0.0);
}

#[test]
fn forest() {
    let run = launch("forest", "configs/forest.toml", &[]);
    assert_clean_flight(&run, "configs/forest.toml", 1.6);
    assert!(f(&run, "splits") >= 1.0, "{}", run.summary);
    assert!(f(&run, "merges") >= 1.0, "{}", run.summary);
}
