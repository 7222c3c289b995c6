//! Every validation rule of DESIGN §8, each with its error text checked.

use config::{ConfigError, parse};

/// A minimal valid scenario; extra sections are appended from line 9 on.
const BASE: &str = "\
[mission]
name = \"t\"
start = [5.0, 2.0, 1.5]
goal = [5.0, 18.0, 1.5]

[world]
min = [0.0, 0.0, 0.0]
max = [10.0, 20.0, 5.0]
";

fn with(extra: &str) -> String {
    format!("{BASE}{extra}")
}

fn err(text: &str) -> ConfigError {
    match parse(text, "t.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

/// Asserts an `Invalid` error about `key` whose message contains `what`.
fn invalid(text: &str, key: &str, what: &str) -> ConfigError {
    let e = err(text);
    assert!(matches!(e, ConfigError::Invalid(_)), "{e:?}");
    assert_eq!(e.key(), Some(key), "{e}");
    assert!(e.to_string().contains(what), "{e}");
    e
}

#[test]
fn base_is_valid_and_defaults_are_table_4_1() {
    let s = parse(BASE, "t.toml").unwrap();
    assert_eq!(s.mission.uavs, 6);
    assert_eq!(s.formation.s_pref, 1.4);
    assert_eq!(s.formation.s_lower, 1.0);
    assert_eq!(
        (
            s.weights.w_a,
            s.weights.w_d,
            s.weights.w_t,
            s.weights.w_s,
            s.weights.w_r
        ),
        (3.0, 4.0, 1.0, 0.5, 0.45)
    );
    assert_eq!(s.sensing.r_det, 4.0);
    assert_eq!(s.vehicle.v_pref, 1.6);
    assert_eq!(s.planner.step_length, 1.1);
    assert_eq!(s.mission.goal_tolerance, 0.5);
    assert_eq!(s.mission.max_steps, 400);
    assert!(s.world.ground);
}

#[test]
fn s_lower_above_s_pref_names_file_line_col_and_key() {
    let e = err(&with("[formation]\ns_pref = 1.4\ns_lower = 2.0\n"));
    assert_eq!(
        e.to_string(),
        "t.toml:11:1: formation.s_lower: must be ≤ formation.s_pref (1.4), got 2.0"
    );
    assert_eq!(e.line(), Some(11));
}

#[test]
fn s_lower_non_positive() {
    invalid(
        &with("[formation]\ns_lower = 0.0\n"),
        "formation.s_lower",
        "must be > 0, got 0.0",
    );
}

#[test]
fn step_length_at_least_r_det() {
    let e = invalid(
        &with("[sensing]\nr_det = 2.0\n[planner]\nstep_length = 2.0\n"),
        "planner.step_length",
        "must be < sensing.r_det (2.0), got 2.0",
    );
    assert_eq!(e.line(), Some(12));
}

#[test]
fn start_outside_bounds() {
    let e = invalid(
        &BASE.replace("start = [5.0, 2.0, 1.5]", "start = [5.0, -1.0, 1.5]"),
        "mission.start",
        "outside the world bounds",
    );
    assert_eq!(e.line(), Some(3));
}

#[test]
fn goal_inside_obstacle() {
    let text = with(
        "[[world.obstacles]]\ntype = \"cylinder\"\ncenter = [5.0, 18.0]\nradius = 0.5\nheight = 5.0\n",
    );
    let e = invalid(&text, "mission.goal", "inside world.obstacles[0]");
    assert_eq!(e.line(), Some(4));
}

#[test]
fn goal_inside_obstacle_inflated_by_vehicle_radius() {
    // Surface 0.15 m from the goal < radius 0.2: rejected.
    let near = "[[world.obstacles]]\ntype = \"sphere\"\ncenter = [5.5, 18.0, 1.5]\nradius = 0.35\n";
    invalid(
        &with(near),
        "mission.goal",
        "inflated by vehicle.radius 0.2",
    );
    // Surface 0.25 m away: accepted.
    let far = near.replace("5.5", "5.6");
    parse(&with(&far), "t.toml").unwrap();
}

#[test]
fn start_formation_must_fit() {
    // The centre is clear, but the hexagon's right UAV at (6.4, 2.0) is not.
    let text = with(
        "[[world.obstacles]]\ntype = \"cylinder\"\ncenter = [6.4, 2.0]\nradius = 0.1\nheight = 5.0\n",
    );
    invalid(
        &text,
        "mission.start",
        "start formation (6 UAVs, Polygon, s_pref 1.4) does not fit",
    );
    // A single UAV at the centre fits.
    parse(
        &text.replace("name = \"t\"", "name = \"t\"\nuavs = 1"),
        "t.toml",
    )
    .unwrap();
}

#[test]
fn non_positive_obstacle_dimensions() {
    let cyl = |r: &str, h: &str| {
        with(&format!(
            "[[world.obstacles]]\ntype = \"cylinder\"\ncenter = [1.0, 10.0]\nradius = {r}\nheight = {h}\n"
        ))
    };
    let e = invalid(
        &cyl("0.0", "1.0"),
        "world.obstacles[0].radius",
        "must be > 0, got 0.0",
    );
    assert_eq!(e.line(), Some(12));
    invalid(
        &cyl("0.5", "-1.0"),
        "world.obstacles[0].height",
        "must be > 0, got -1.0",
    );
    let b = with(
        "[[world.obstacles]]\ntype = \"box\"\ncenter = [1.0, 10.0, 1.0]\nsize = [1.0, 0.0, 1.0]\n",
    );
    invalid(&b, "world.obstacles[0].size[1]", "must be > 0, got 0.0");
    let s =
        with("[[world.obstacles]]\ntype = \"sphere\"\ncenter = [1.0, 10.0, 1.0]\nradius = -0.5\n");
    invalid(&s, "world.obstacles[0].radius", "must be > 0, got -0.5");
    invalid(
        &with("[vehicle]\nradius = 0.0\n"),
        "vehicle.radius",
        "must be > 0",
    );
}

#[test]
fn angles_below_4() {
    invalid(
        &with("[planner]\nangles = 3\n"),
        "planner.angles",
        "must be ≥ 4, got 3",
    );
    parse(&with("[planner]\nangles = 4\n"), "t.toml").unwrap();
}

#[test]
fn guide_ahead_must_be_finite_and_not_negative() {
    invalid(
        &with("[planner]\nguide_ahead_m = -1.0\n"),
        "planner.guide_ahead_m",
        "must be finite and ≥ 0, got -1.0",
    );
    let s = parse(&with("[planner]\nguide_ahead_m = 4.0\n"), "t.toml").unwrap();
    assert_eq!(s.planner.guide_ahead_m, 4.0);
    let s = parse(&with(""), "t.toml").unwrap();
    assert_eq!(s.planner.guide_ahead_m, 0.0, "off by default (the thesis)");
}

#[test]
fn negative_weights() {
    for w in ["w_a", "w_d", "w_t", "w_s", "w_r"] {
        invalid(
            &with(&format!("[weights]\n{w} = -0.1\n")),
            &format!("weights.{w}"),
            "must be ≥ 0, got -0.1",
        );
    }
    invalid(
        &with("[formation]\nswitch_cost = -1.0\n"),
        "formation.switch_cost",
        "must be ≥ 0",
    );
    parse(&with("[weights]\nw_t = 0.0\n"), "t.toml").unwrap();
}

#[test]
fn uavs_out_of_range() {
    let u = |n: &str| BASE.replace("name = \"t\"", &format!("name = \"t\"\nuavs = {n}"));
    let e = invalid(&u("0"), "mission.uavs", "must be in 1 ..= 128, got 0");
    assert_eq!(e.line(), Some(3));
    invalid(&u("129"), "mission.uavs", "must be in 1 ..= 128, got 129");
}

#[test]
fn bad_name() {
    for bad in ["Forest", "a b", "", "x_y"] {
        invalid(
            &BASE.replace("name = \"t\"", &format!("name = {bad:?}")),
            "mission.name",
            "must match [a-z0-9-]+",
        );
    }
}

#[test]
fn world_min_not_below_max() {
    let e = invalid(
        &BASE.replace("max = [10.0, 20.0, 5.0]", "max = [10.0, 20.0, 0.0]"),
        "world.max",
        "must be > world.min in every axis; z: 0.0 ≥ 0.0",
    );
    assert_eq!(e.line(), Some(8));
}

#[test]
fn goal_tolerance_and_max_steps() {
    let m = |k: &str| BASE.replace("name = \"t\"", &format!("name = \"t\"\n{k}"));
    invalid(
        &m("goal_tolerance = 0.0"),
        "mission.goal_tolerance",
        "must be > 0, got 0.0",
    );
    invalid(
        &m("max_steps = 0"),
        "mission.max_steps",
        "must be ≥ 1, got 0",
    );
}

#[test]
fn sensing_rules() {
    invalid(
        &with("[sensing]\nr_det = 0.0\n"),
        "sensing.r_det",
        "must be > 0, got 0.0",
    );
    invalid(
        &with("[sensing]\nlidar_channels = 0\n"),
        "sensing.lidar_channels",
        "must be ≥ 1, got 0",
    );
    invalid(
        &with("[sensing]\nlidar_points_per_channel = 0\n"),
        "sensing.lidar_points_per_channel",
        "must be ≥ 1, got 0",
    );
    invalid(
        &with("[sensing]\nlidar_vfov_deg = [10.0, -10.0]\n"),
        "sensing.lidar_vfov_deg",
        "lo < hi",
    );
    invalid(
        &with("[sensing]\nlidar_vfov_deg = [5.0, 5.0]\n"),
        "sensing.lidar_vfov_deg",
        "got [5.0, 5.0]",
    );
    invalid(
        &with("[sensing]\nlidar_hz = 0.0\n"),
        "sensing.lidar_hz",
        "must be > 0",
    );
}

#[test]
fn comms_vehicle_run_rules() {
    invalid(
        &with("[comms]\nr_com = -1.0\n"),
        "comms.r_com",
        "must be > 0, got -1.0",
    );
    invalid(
        &with("[comms]\nround_timeout_ms = 0\n"),
        "comms.round_timeout_ms",
        "must be ≥ 1, got 0",
    );
    invalid(
        &with("[comms]\npeer_timeout_ms = 0\n"),
        "comms.peer_timeout_ms",
        "must be ≥ 1, got 0",
    );
    for (bad, why) in [
        ("-1.0", "must be in 0 ..= 100"),
        ("101.0", "must be in 0 ..= 100"),
        ("nan", "must be finite"),
    ] {
        invalid(
            &with(&format!("[comms]\npace_factor = {bad}\n")),
            "comms.pace_factor",
            why,
        );
    }
    let s = parse(
        &with("[comms]\nlink_faults = \"loss=2%,delay=20ms,jitter=5ms,seed=9\"\n"),
        "t.toml",
    )
    .unwrap();
    let f = s.comms.link_faults.unwrap();
    assert_eq!(
        (f.delay.as_millis(), f.jitter.as_millis(), f.seed),
        (20, 5, 9)
    );
    assert!((f.loss - 0.02).abs() < 1e-12);
    // What the launcher writes for the agents reads back the same.
    let again = parse(&s.to_toml(), "scenario.toml").unwrap();
    assert_eq!(again.comms.link_faults, Some(f));
    assert_eq!(parse(BASE, "t.toml").unwrap().comms.link_faults, None);
    let e = err(&with("[comms]\nlink_faults = \"loss=80%\"\n"));
    assert_eq!(e.key(), Some("comms.link_faults"), "{e}");
    assert!(e.to_string().contains("0%..50%"), "{e}");
    invalid(
        &with("[vehicle]\nv_pref = 0.0\n"),
        "vehicle.v_pref",
        "must be > 0",
    );
    invalid(
        &with("[vehicle]\nphysics_hz = 99\n"),
        "vehicle.physics_hz",
        "must be ≥ 100, got 99",
    );
    parse(&with("[vehicle]\nphysics_hz = 100\n"), "t.toml").unwrap();
    invalid(
        &with("[run]\nrealtime_factor = 0.0\n"),
        "run.realtime_factor",
        "must be > 0",
    );
    invalid(
        &with("[run]\ntimeout_s = 0\n"),
        "run.timeout_s",
        "must be > 0, got 0.0",
    );
}

#[test]
fn theta_max_range() {
    invalid(
        &with("[formation]\ntheta_max = 0.0\n"),
        "formation.theta_max",
        "must be in (0, π/2] rad, got 0.0",
    );
    invalid(
        &with("[formation]\ntheta_max = 1.6\n"),
        "formation.theta_max",
        "got 1.6",
    );
    parse(
        &with("[formation]\ntheta_max = 1.5707963267948966\n"),
        "t.toml",
    )
    .unwrap();
    invalid(
        &with("[formation]\ntheta_pref = 1.3\n"),
        "formation.theta_pref",
        "must be ≤ formation.theta_max (1.2), got 1.3",
    );
}

fn forest(body: &str) -> String {
    with(&format!("[world.random_forest]\n{body}"))
}

#[test]
fn random_forest_rules() {
    let ok = "count = 5\nradius = [0.2, 0.3]\narea_min = [1.0, 6.0]\narea_max = [9.0, 14.0]\n";
    parse(&forest(ok), "t.toml").unwrap();
    let e = invalid(
        &forest(&ok.replace("area_max = [9.0, 14.0]", "area_max = [11.0, 14.0]")),
        "world.random_forest.area_max",
        "must lie inside the world (x: [0.0, 10.0]), got [11.0, 14.0]",
    );
    assert_eq!(e.line(), Some(13));
    invalid(
        &forest(&ok.replace("area_min = [1.0, 6.0]", "area_min = [1.0, 15.0]")),
        "world.random_forest.area_max",
        "must be > world.random_forest.area_min in every axis; y: 15.0 ≥ 14.0",
    );
    invalid(
        &forest(&ok.replace("[0.2, 0.3]", "[0.4, 0.3]")),
        "world.random_forest.radius",
        "lo ≤ hi, got [0.4, 0.3]",
    );
    invalid(
        &forest(&ok.replace("[0.2, 0.3]", "[0.0, 0.3]")),
        "world.random_forest.radius[0]",
        "must be > 0",
    );
    invalid(
        &forest(&ok.replace("count = 5", "count = 10001")),
        "world.random_forest.count",
        "must be ≤ 10000, got 10001",
    );
    invalid(
        &forest(&format!("{ok}min_gap = -1.0\n")),
        "world.random_forest.min_gap",
        "must be ≥ 0",
    );
    invalid(
        &forest(&format!("{ok}keep_clear = [[5.0, 5.0, -1.0]]\n")),
        "world.random_forest.keep_clear[0][2]",
        "must be ≥ 0",
    );
}

#[test]
fn random_forest_that_cannot_be_placed() {
    // 8 × 8 m area; trunks ≥ 0.4 + 0.4 + 1.0 = 1.8 m apart fit at most
    // ⌈8/1.8⌉² = 25 times, far fewer than 200.
    let text =
        forest("count = 200\nradius = [0.4, 0.4]\narea_min = [1.0, 6.0]\narea_max = [9.0, 14.0]\n");
    let e = invalid(&text, "world.random_forest.count", "of 200 trunks fit");
    assert_eq!(e.line(), Some(10));
}

#[test]
fn forest_trunk_on_the_goal_is_rejected() {
    // No keep-clear disc and an area of 0.2 × 0.2 m around the goal: the
    // one trunk (radius 0.3) covers the goal centre.
    let text =
        forest("count = 1\nradius = [0.3, 0.3]\narea_min = [4.9, 17.9]\narea_max = [5.1, 18.1]\n");
    invalid(&text, "mission.goal", "inside world.random_forest trunk 0");
}

#[test]
fn nan_and_infinity_are_rejected() {
    let e = invalid(
        &with("[weights]\nw_t = nan\n"),
        "weights.w_t",
        "must be finite, got NaN",
    );
    assert_eq!(e.line(), Some(10));
    let e = invalid(
        &BASE.replace("start = [5.0, 2.0, 1.5]", "start = [5.0, inf, 1.5]"),
        "mission.start[1]",
        "must be finite, got inf",
    );
    assert_eq!(e.to_string().split(':').nth(2), Some("15"));
    invalid(
        &with("[formation]\ns_pref = -inf\n"),
        "formation.s_pref",
        "got -inf",
    );
}

#[test]
fn unknown_keys_are_rejected_with_name_and_line() {
    let e = err(&with("[formation]\ns_prefx = 1.0\n"));
    assert!(matches!(e, ConfigError::Schema(_)), "{e:?}");
    assert_eq!(e.key(), Some("formation.s_prefx"));
    assert_eq!(e.line(), Some(10));
    assert!(
        e.to_string()
            .starts_with("t.toml:10:1: formation.s_prefx: unknown field `s_prefx`"),
        "{e}"
    );

    let e = err(&with("[foo]\nx = 1\n"));
    assert!(e.to_string().contains("unknown field `foo`"), "{e}");
    assert_eq!(e.line(), Some(9));

    let e = err(&with(
        "[[world.obstacles]]\ntype = \"sphere\"\ncenter = [1.0, 1.0, 1.0]\nradius = 0.5\ncolor = 1\n",
    ));
    assert!(e.to_string().contains("unknown field `color`"), "{e}");
    assert!(e.key().unwrap().starts_with("world.obstacles[0]"), "{e}");

    let e = err(&with(
        "[[world.obstacles]]\ntype = \"cone\"\ncenter = [1.0, 1.0, 1.0]\n",
    ));
    assert!(e.to_string().contains("cone"), "{e}");
}

#[test]
fn wrong_types_and_missing_sections() {
    let e = err(&with("[planner]\nangles = \"many\"\n"));
    assert!(matches!(e, ConfigError::Schema(_)), "{e:?}");
    assert_eq!(e.key(), Some("planner.angles"));
    assert_eq!(e.line(), Some(10));

    let e = err("[world]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n");
    assert!(e.to_string().contains("missing field `mission`"), "{e}");

    let e = err(&BASE.replace("goal = [5.0, 18.0, 1.5]\n", ""));
    assert!(e.to_string().contains("missing field `goal`"), "{e}");
}

#[test]
fn syntax_errors_carry_line_and_column() {
    let e = err(&with("[planner\nangles = 4\n"));
    assert!(matches!(e, ConfigError::Syntax(_)), "{e:?}");
    assert_eq!(e.line(), Some(9));
    assert!(e.to_string().starts_with("t.toml:9:"), "{e}");
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    let e = config::load(std::path::Path::new("/nonexistent/x.toml")).unwrap_err();
    assert!(matches!(e, ConfigError::Io { .. }));
    assert!(
        e.to_string()
            .starts_with("/nonexistent/x.toml: cannot read"),
        "{e}"
    );
}

/// Keys that only make sense together are judged together: 24 UAVs do not
/// fit the forest's world as a polygon (refused alone), but do as a
/// lattice, whichever key comes first; a refused whole leaves the scenario
/// unchanged.
#[test]
fn set_all_judges_the_keys_together() {
    let forest = || config::parse(config::FOREST_TOML, "forest.toml").unwrap();
    let mut s = forest();
    let e = s.set("mission.uavs", "24").unwrap_err();
    assert!(e.to_string().contains("does not fit"), "{e}");
    for order in [
        [("mission.uavs", "24"), ("formation.shape", "lattice")],
        [("formation.shape", "lattice"), ("mission.uavs", "24")],
    ] {
        let mut s = forest();
        s.set_all(&order).unwrap();
        assert_eq!(
            (s.mission.uavs, s.formation.shape),
            (24, config::Shape::Lattice)
        );
    }
    let mut s = forest();
    let before = s.clone();
    let e = s
        .set_all(&[("formation.shape", "lattice"), ("mission.uavs", "100")])
        .unwrap_err();
    assert!(e.to_string().contains("does not fit"), "{e}");
    assert_eq!(s, before, "a refused set_all leaves the scenario unchanged");
    assert!(s.set_all(&[("nope.key", "1")]).is_err());
    assert_eq!(s, before);
}

#[test]
fn set_overrides_and_revalidates() {
    let mut s = parse(BASE, "t.toml").unwrap();
    s.set("weights.w_t", "0.5").unwrap();
    assert_eq!(s.weights.w_t, 0.5);
    s.set("formation.s_pref", "1.2").unwrap();
    assert_eq!(s.formation.s_pref, 1.2);
    s.set("formation.shape", "lattice").unwrap();
    assert_eq!(s.formation.shape, config::Shape::Lattice);
    s.set("mission.start", "[5.0, 3.0, 1.5]").unwrap();
    assert_eq!(s.mission.start, [5.0, 3.0, 1.5]);

    let before = s.clone();
    let e = s.set("weights.w_t", "-1").unwrap_err();
    assert_eq!(
        e.to_string(),
        "t.toml (--set formation.s_pref=1.2, --set formation.shape=lattice, \
         --set mission.start=[5.0, 3.0, 1.5], --set weights.w_t=-1): \
         weights.w_t: must be ≥ 0, got -1.0"
    );
    assert_eq!(s, before, "a failed set leaves the scenario unchanged");

    let e = s.set("formation.s_lower", "1.3").unwrap_err();
    assert_eq!(e.key(), Some("formation.s_lower"));
    assert!(
        e.to_string()
            .contains("must be ≤ formation.s_pref (1.2), got 1.3"),
        "{e}"
    );

    let e = s.set("weights.w_q", "1").unwrap_err();
    assert!(matches!(e, ConfigError::Schema(_)));
    assert_eq!(e.key(), Some("weights.w_q"));
    assert!(e.to_string().contains("unknown field `w_q`"), "{e}");

    let e = s.set("planner.angles", "abc").unwrap_err();
    assert_eq!(e.key(), Some("planner.angles"));
}

#[test]
fn set_keeps_file_positions_of_other_keys() {
    let mut s = parse(&with("[formation]\ns_pref = 1.4\n"), "t.toml").unwrap();
    // Lowering s_pref below the (default) s_lower is blamed on s_lower...
    let e = s.set("formation.s_pref", "0.9").unwrap_err();
    assert_eq!(e.key(), Some("formation.s_lower"));
    assert!(
        e.to_string()
            .contains("must be ≤ formation.s_pref (0.9), got 1.0"),
        "{e}"
    );
}

#[test]
fn with_uavs_and_with_seed_revalidate() {
    let s = parse(BASE, "t.toml").unwrap();
    let s3 = s.clone().with_uavs(3).unwrap();
    assert_eq!(s3.mission.uavs, 3);
    let e = s.clone().with_uavs(0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "t.toml (--uavs 0): mission.uavs: must be in 1 ..= 128, got 0"
    );
    assert_eq!(s.clone().with_seed(9).unwrap().mission.seed, 9);
    let e = s.clone().with_seed(u64::MAX).unwrap_err();
    assert_eq!(e.key(), Some("mission.seed"));
    assert!(e.to_string().contains("a TOML integer"), "{e}");
    let e = s.with_uavs(usize::MAX).unwrap_err();
    assert_eq!(e.key(), Some("mission.uavs"));
}
