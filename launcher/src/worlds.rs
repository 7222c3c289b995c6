//! The random worlds of `launcher campaign`: from a seed, a template's
//! settings and the `--set` ranges, one scenario whose world is valid by
//! construction — start and goal clear, the start formation fits, and a way
//! from start to goal exists for the formation at its smallest size.
//!
//! Everything is drawn with ChaCha8 seeded by the campaign seed, on
//! separate streams: the generator's parameters (one uniform number per
//! parameter of [`FOREST`] / [`URBAN`], drawn whether or not `--set` fixes
//! it), the `--set` ranges of scenario keys (in command-line order), and the
//! geometry (redrawn up to [`ATTEMPTS`] times until the world is valid). So
//! the same seed gives the same world, and fixing one parameter or adding a
//! range of a scenario key changes no other draw.
//!
//! The template's own obstacles are not used: it gives the settings, the
//! world's width and height and the flight altitude.

use config::{Obstacle, RandomForest, Scenario, WorldSpec};
use formation::guide::{CoarseMap, SearchSettings};
use formation::nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Geometry draws per seed before the seed is given up.
pub const ATTEMPTS: usize = 20;

/// Clearance (m) between the keep-clear disc around start and goal and the
/// start formation's bodies (at `s_pref`).
pub const KEEP_MARGIN: f64 = 1.0;

/// Start and goal distance from the world's ends in y (m).
pub const END_MARGIN: f64 = 5.0;

/// The kind of world drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Style {
    /// Vertical trunks (`[world.random_forest]`) and thickets (yawed boxes).
    Forest,
    /// Axis-aligned box buildings of the full world height.
    Urban,
}

impl Style {
    /// The generator's parameters of this style.
    pub fn params(self) -> &'static [Param] {
        match self {
            Style::Forest => FOREST,
            Style::Urban => URBAN,
        }
    }
}

/// One drawn parameter of the generator and its default range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Param {
    /// The `--set` key.
    pub key: &'static str,
    /// Default lower bound.
    pub lo: f64,
    /// Default upper bound.
    pub hi: f64,
    /// Drawn as a whole number in `lo..=hi`.
    pub int: bool,
    /// What it is.
    pub what: &'static str,
}

const fn p(key: &'static str, lo: f64, hi: f64, int: bool, what: &'static str) -> Param {
    Param {
        key,
        lo,
        hi,
        int,
        what,
    }
}

const UAVS: Param = p("mission.uavs", 3.0, 8.0, true, "team size");
const START_DX: Param = p(
    "campaign.start_dx",
    -7.5,
    7.5,
    false,
    "start x off the world's centre line (m)",
);
const GOAL_DX: Param = p(
    "campaign.goal_dx",
    -7.5,
    7.5,
    false,
    "goal x off the world's centre line (m)",
);

/// The forest's parameters.
pub const FOREST: &[Param] = &[
    UAVS,
    p(
        "campaign.length",
        30.0,
        60.0,
        false,
        "start → goal along y (m)",
    ),
    p("campaign.trunks", 20.0, 60.0, true, "trunk count"),
    p(
        "campaign.trunk_r_min",
        0.15,
        0.15,
        false,
        "smallest trunk radius (m)",
    ),
    p(
        "campaign.trunk_r_max",
        0.3,
        0.6,
        false,
        "largest trunk radius (m)",
    ),
    p(
        "campaign.clutter",
        0.0,
        6.0,
        true,
        "thickets: yawed boxes 0.5–2 m wide, full height",
    ),
    START_DX,
    GOAL_DX,
];

/// The city's parameters.
pub const URBAN: &[Param] = &[
    UAVS,
    p(
        "campaign.length",
        50.0,
        90.0,
        false,
        "start → goal along y (m)",
    ),
    p("campaign.buildings", 5.0, 12.0, true, "building count"),
    p(
        "campaign.building_min",
        3.0,
        3.0,
        false,
        "shortest building side (m)",
    ),
    p(
        "campaign.building_max",
        5.0,
        12.0,
        false,
        "longest building side (m)",
    ),
    p(
        "campaign.street",
        3.0,
        6.0,
        false,
        "smallest gap between two buildings (m)",
    ),
    START_DX,
    GOAL_DX,
];

/// The long help of `launcher campaign --set`: the syntax and every
/// generator parameter with its default range.
pub fn set_help() -> String {
    let mut s = String::from(
        "`KEY=LO..HI`: drawn uniformly per seed (whole numbers when both bounds are written \
         as whole numbers); `KEY=VALUE`: the same in every world. Repeatable. KEY is a scenario \
         key (`weights.w_t`, `safety.enabled`, …; applied to every world) or one of the world \
         generator's:",
    );
    for (name, params) in [("forest", FOREST), ("urban", URBAN)] {
        s.push_str(&format!("\n{name}:"));
        for p in params {
            let range = if p.hi > p.lo {
                format!("{}..{}", p.lo, p.hi)
            } else {
                format!("{}", p.lo)
            };
            s.push_str(&format!("\n  {} = {range}: {}", p.key, p.what));
        }
    }
    s
}

/// What `--set KEY=…` asks for.
#[derive(Clone, Debug, PartialEq)]
pub enum Range {
    /// `KEY=VALUE`: this value in every world.
    Value(String),
    /// `KEY=LO..HI`: uniform in `[lo, hi]` per seed (whole numbers in
    /// `lo..=hi` when both are written as integers).
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound (≥ lo).
        hi: f64,
        /// Whole numbers.
        int: bool,
    },
}

impl Range {
    /// The value for the uniform number `u ∈ [0, 1)`, as written to the
    /// scenario: whole numbers as such, others rounded to 4 significant
    /// digits of the range's width.
    pub fn value(&self, u: f64) -> String {
        match *self {
            Range::Value(ref v) => v.clone(),
            Range::Uniform { lo, hi, int: true } => {
                let n = hi - lo + 1.0;
                format!("{}", (lo + (u * n).floor()).min(hi))
            }
            Range::Uniform { lo, hi, int: false } => {
                if hi <= lo {
                    return format!("{lo:?}");
                }
                let dec = (3.0 - (hi - lo).log10().floor()).clamp(0.0, 12.0) as usize;
                let v = (lo + u * (hi - lo)).clamp(lo, hi);
                let s = format!("{v:.dec$}");
                // A TOML float needs its point.
                if s.contains('.') { s } else { format!("{s}.0") }
            }
        }
    }

    /// Whether it draws (a range of positive width).
    pub fn draws(&self) -> bool {
        matches!(*self, Range::Uniform { lo, hi, .. } if hi > lo)
    }
}

impl Param {
    /// The parameter's default range.
    pub fn range(&self) -> Range {
        Range::Uniform {
            lo: self.lo,
            hi: self.hi,
            int: self.int,
        }
    }
}

/// What every world of a campaign is drawn from.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The kind of world.
    pub style: Style,
    /// The template (its world is replaced).
    pub template: Scenario,
    /// Mission name stem: worlds are `<stem>-<seed>`.
    pub stem: String,
    /// The `--set` keys and what they ask, in command-line order.
    pub sets: Vec<(String, Range)>,
}

/// One drawn world.
#[derive(Clone, Debug)]
pub struct World {
    /// The drawn parameters: the generator's, then the `--set` ranges.
    pub params: Vec<(String, String)>,
    /// The scenario to fly (validated).
    pub scenario: Scenario,
    /// Geometry draws it took (1 ..= [`ATTEMPTS`]).
    pub attempts: usize,
}

/// Whether `key` is one of the generator's parameters (of any style).
pub fn is_param(key: &str) -> bool {
    FOREST.iter().chain(URBAN).any(|p| p.key == key)
}

/// The radius (m) of the smallest disc around the formation centre that
/// holds every UAV centre of the scenario's preferred shape at size `s`.
pub fn formation_radius(s: &Scenario, size: f64) -> f64 {
    let mut at = s.clone();
    at.formation.s_pref = size;
    let c = at.mission.start;
    at.start_positions()
        .iter()
        .map(|p| (p[0] - c[0]).hypot(p[1] - c[1]))
        .fold(0.0, f64::max)
}

/// The radius of the discs around start and goal that no obstacle enters:
/// the formation at `s_pref`, the bodies and [`KEEP_MARGIN`].
/// Rounded up to the millimetre.
pub fn keep_radius(s: &Scenario) -> f64 {
    ((formation_radius(s, s.formation.s_pref) + s.vehicle.radius + KEEP_MARGIN) * 1000.0).ceil()
        / 1000.0
}

/// How far the formation centre must stay from obstacles for the
/// formation at its smallest size (`s_lower`, any heading, not rotated) to
/// keep its bodies `safety.margin` off them.
pub fn inflation(s: &Scenario) -> f64 {
    formation_radius(s, s.formation.s_lower) + s.vehicle.radius + s.safety.margin
}

/// The world of `seed`, or why none was found.
pub fn draw(plan: &Plan, seed: u64) -> Result<World, String> {
    let stream = |k: u64| {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        r.set_stream(k);
        r
    };
    let set_of = |key: &str| plan.sets.iter().find(|(k, _)| k == key).map(|(_, r)| r);
    // The generator's parameters.
    let mut rng = stream(1);
    let mut params = Vec::new();
    for p in plan.style.params() {
        let u: f64 = rng.random();
        let v = set_of(p.key).cloned().unwrap_or_else(|| p.range()).value(u);
        params.push((p.key.to_string(), v));
    }
    // The scenario keys of --set.
    let mut rng = stream(2);
    let mut scenario_sets = Vec::new();
    for (key, range) in plan.sets.iter().filter(|(k, _)| !is_param(k)) {
        let u: f64 = rng.random();
        let v = range.value(u);
        if range.draws() {
            params.push((key.clone(), v.clone()));
        }
        scenario_sets.push((key.clone(), v));
    }
    let num = |key: &str| -> Result<f64, String> {
        let v = &params.iter().find(|(k, _)| k == key).ok_or(key)?.1;
        v.parse::<f64>()
            .map_err(|_| format!("{key}={v}: not a number"))
    };
    let length = num("campaign.length")?;
    if length.is_nan() || length <= 0.0 {
        return Err(format!("campaign.length={length}: must be > 0"));
    }
    let uavs = num("mission.uavs")? as usize;
    let mut base = empty_world(plan, seed, length, uavs, &scenario_sets)?;
    // Start and goal, kept the keep-clear radius inside the world.
    let keep = keep_radius(&base);
    let (x0, x1) = (base.world.min[0], base.world.max[0]);
    let centre = (x0 + x1) / 2.0;
    if x1 - x0 < 2.0 * keep {
        return Err(format!(
            "the world is {:.1} m wide: too narrow for a keep-clear disc of {keep:.2} m",
            x1 - x0
        ));
    }
    let x_at = |dx: f64| (centre + dx).clamp(x0 + keep, x1 - keep);
    base.mission.start[0] = x_at(num("campaign.start_dx")?);
    base.mission.goal[0] = x_at(num("campaign.goal_dx")?);
    base.validate().map_err(|e| e.to_string())?;
    // At least 4 × the ideal time in steps, unless --set fixes max_steps.
    if set_of("mission.max_steps").is_none() {
        let ideal = dist(base.mission.start, base.mission.goal) / base.vehicle.v_pref;
        let steps = (4.0 * ideal / base.planning_period()).ceil() as u32;
        base.mission.max_steps = base.mission.max_steps.max(steps);
    }
    let mut rng = stream(3);
    let mut last = String::new();
    for attempt in 1..=ATTEMPTS {
        let mut s = base.clone();
        let made = match plan.style {
            Style::Forest => forest(&mut s, &num, keep, &mut rng),
            Style::Urban => urban(&mut s, &num, keep, &mut rng),
        };
        let checked = made.and_then(|()| {
            s.validate().map_err(|e| e.to_string())?;
            let world = s.world().map_err(|e| e.to_string())?;
            if passage_exists(&world, s.mission.start, s.mission.goal, inflation(&s)) {
                Ok(())
            } else {
                Err(format!(
                    "no way from start to goal {:.2} m clear of obstacles",
                    inflation(&s)
                ))
            }
        });
        match checked {
            Ok(()) => {
                return Ok(World {
                    params,
                    scenario: s,
                    attempts: attempt,
                });
            }
            Err(e) => last = e,
        }
    }
    Err(format!("no valid world in {ATTEMPTS} draws (last: {last})"))
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
}

/// The template with the empty world of the smallest default length and
/// its own team size: what `--set` values are checked against before
/// anything is drawn.
pub fn empty_template(plan: &Plan) -> Result<Scenario, String> {
    let length = plan
        .style
        .params()
        .iter()
        .find(|p| p.key == "campaign.length")
        .map_or(30.0, |p| p.lo);
    empty_world(plan, 0, length, plan.template.mission.uavs, &[])
}

/// The template with an empty world `length + 2 · END_MARGIN` long,
/// start and goal on its centre line, `uavs` UAVs, named `<stem>-<seed>`,
/// the scenario keys `sets` applied (validated together with the rest).
fn empty_world(
    plan: &Plan,
    seed: u64,
    length: f64,
    uavs: usize,
    sets: &[(String, String)],
) -> Result<Scenario, String> {
    let mut s = plan.template.clone();
    let w = &mut s.world;
    w.obstacles.clear();
    w.random_forest = None;
    w.min[1] = 0.0;
    w.max[1] = length + 2.0 * END_MARGIN;
    let (cx, z) = ((w.min[0] + w.max[0]) / 2.0, s.mission.start[2]);
    s.mission.start = [cx, END_MARGIN, z];
    s.mission.goal = [cx, END_MARGIN + length, z];
    s.mission.uavs = uavs;
    s.mission.seed = seed;
    s.mission.name = format!("{}-{seed}", plan.stem);
    s.set_all(sets).map_err(|e| e.to_string())?;
    Ok(s)
}

/// A uniform number in `[lo, hi)`, rounded to the millimetre.
fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    (((lo + (hi - lo) * rng.random::<f64>()) * 1000.0).round() / 1000.0).clamp(lo, hi)
}

/// Candidates drawn per obstacle before an attempt is given up.
const TRIES: usize = 200;

fn clear_of_ends(s: &Scenario, o: &Obstacle, keep: f64) -> bool {
    [s.mission.start, s.mission.goal]
        .iter()
        .all(|p| o.footprint_distance(p[0], p[1]) >= keep)
}

/// `count` obstacles by rejection: for each, up to [`TRIES`] candidates
/// from `draw` (the obstacle and its footprint `F`, or `None` for a
/// candidate that cannot be placed at all); one is kept when `apart` holds
/// between its footprint and every kept one and it keeps `keep` from the
/// start and the goal. Errors with how many of the `what` fitted.
fn place<F>(
    s: &Scenario,
    keep: f64,
    rng: &mut ChaCha8Rng,
    (count, what): (usize, &str),
    mut draw: impl FnMut(&mut ChaCha8Rng) -> Option<(Obstacle, F)>,
    apart: impl Fn(&F, &F) -> bool,
) -> Result<Vec<Obstacle>, String> {
    let mut placed: Vec<F> = Vec::new();
    let mut obstacles = Vec::new();
    for _ in 0..count {
        let fits = (0..TRIES).find_map(|_| {
            let (o, f) = draw(rng)?;
            (placed.iter().all(|q| apart(&f, q)) && clear_of_ends(s, &o, keep)).then_some((o, f))
        });
        let Some((o, f)) = fits else {
            return Err(format!("only {} of {count} {what} fit", placed.len()));
        };
        placed.push(f);
        obstacles.push(o);
    }
    Ok(obstacles)
}

/// Thickets, then the trunks of `[world.random_forest]` (drawn by the
/// config crate from `mission.seed`, which is drawn here).
fn forest(
    s: &mut Scenario,
    num: &impl Fn(&str) -> Result<f64, String>,
    keep: f64,
    rng: &mut ChaCha8Rng,
) -> Result<(), String> {
    let (min, max) = (s.world.min, s.world.max);
    let height = max[2] - min[2];
    let gap = RandomForest::MIN_GAP;
    let clutter = num("campaign.clutter")? as usize;
    let obstacles = place(
        s,
        keep,
        rng,
        (clutter, "thickets"),
        |rng| {
            let size = [uniform(rng, 0.5, 2.0), uniform(rng, 0.5, 2.0), height];
            let half_diag = size[0].hypot(size[1]) / 2.0;
            let c = [
                uniform(rng, min[0] + half_diag, max[0] - half_diag),
                uniform(rng, min[1] + half_diag, max[1] - half_diag),
                min[2] + height / 2.0,
            ];
            let o = Obstacle::Box {
                center: c,
                size,
                yaw_deg: uniform(rng, 0.0, 180.0),
            };
            Some((o, (c, half_diag)))
        },
        |(c, half_diag), (q, r)| (c[0] - q[0]).hypot(c[1] - q[1]) >= half_diag + r + gap,
    )?;
    s.world.obstacles = obstacles;
    let (start, goal) = (s.mission.start, s.mission.goal);
    s.world.random_forest = Some(RandomForest {
        count: num("campaign.trunks")? as usize,
        radius: [num("campaign.trunk_r_min")?, num("campaign.trunk_r_max")?],
        area_min: [min[0], min[1]],
        area_max: [max[0], max[1]],
        keep_clear: vec![[start[0], start[1], keep], [goal[0], goal[1], keep]],
        min_gap: gap,
    });
    s.mission.seed = u64::from(rng.random::<u32>());
    Ok(())
}

/// Buildings: axis-aligned boxes of the full world height, at least
/// `campaign.street` apart.
fn urban(
    s: &mut Scenario,
    num: &impl Fn(&str) -> Result<f64, String>,
    keep: f64,
    rng: &mut ChaCha8Rng,
) -> Result<(), String> {
    let (min, max) = (s.world.min, s.world.max);
    let height = max[2] - min[2];
    let count = num("campaign.buildings")? as usize;
    let (lo, hi) = (num("campaign.building_min")?, num("campaign.building_max")?);
    let street = num("campaign.street")?;
    if lo.is_nan() || hi.is_nan() || lo <= 0.0 || hi < lo {
        return Err(format!(
            "campaign.building_min {lo} and campaign.building_max {hi}: need 0 < min ≤ max"
        ));
    }
    let obstacles = place(
        s,
        keep,
        rng,
        (count, "buildings"),
        |rng| {
            let size = [uniform(rng, lo, hi), uniform(rng, lo, hi)];
            if size[0] >= max[0] - min[0] || size[1] >= max[1] - min[1] {
                return None;
            }
            let c = [
                uniform(rng, min[0] + size[0] / 2.0, max[0] - size[0] / 2.0),
                uniform(rng, min[1] + size[1] / 2.0, max[1] - size[1] / 2.0),
            ];
            let o = Obstacle::Box {
                center: [c[0], c[1], min[2] + height / 2.0],
                size: [size[0], size[1], height],
                yaw_deg: 0.0,
            };
            Some((o, (c, size)))
        },
        |(c, size), (q, qs)| {
            let gx = ((c[0] - q[0]).abs() - (size[0] + qs[0]) / 2.0).max(0.0);
            let gy = ((c[1] - q[1]).abs() - (size[1] + qs[1]) / 2.0).max(0.0);
            gx.hypot(gy) >= street
        },
    )?;
    s.world.obstacles = obstacles;
    Ok(())
}

/// Cell side of the passage check's map (m).
pub const PASSAGE_CELL: f64 = 0.25;

/// The passage check: whether a formation centre kept `inflation` away
/// from every obstacle's footprint and from the world's sides can go from
/// `start` to `goal`. The same map search the agents' dead-end escape uses
/// (`formation::guide`): the footprints and the world's edges are occupied
/// on a [`PASSAGE_CELL`] grid, and A* with every cell within `inflation`
/// of an occupied one forbidden looks for a path. The grid errs on the
/// closed side (a cell is occupied when an obstacle touches it), so a
/// passage it finds is there, with up to about one cell to spare.
pub fn passage_exists(world: &WorldSpec, start: [f64; 3], goal: [f64; 3], inflation: f64) -> bool {
    let v = |x: f64, y: f64| Vector2::new(x, y);
    let (min, max) = (v(world.min[0], world.min[1]), v(world.max[0], world.max[1]));
    let Ok(mut map) = CoarseMap::new(min, max, PASSAGE_CELL) else {
        return false;
    };
    for o in &world.obstacles {
        match *o {
            Obstacle::Cylinder { center, radius, .. } => {
                map.occupy_disk(&v(center[0], center[1]), radius)
            }
            Obstacle::Sphere { center, radius } => {
                map.occupy_disk(&v(center[0], center[1]), radius)
            }
            Obstacle::Box {
                center,
                size,
                yaw_deg,
            } => map.occupy_rect(
                &v(center[0], center[1]),
                &v(size[0], size[1]),
                yaw_deg.to_radians(),
            ),
        }
    }
    // The world's sides: thin walls just outside, which occupy the edge cells.
    let (span, mid) = (max - min, (min + max) / 2.0);
    let t = PASSAGE_CELL;
    for (c, size) in [
        (v(min.x - t / 2.0, mid.y), v(t, span.y)),
        (v(max.x + t / 2.0, mid.y), v(t, span.y)),
        (v(mid.x, min.y - t / 2.0), v(span.x, t)),
        (v(mid.x, max.y + t / 2.0), v(span.x, t)),
    ] {
        map.occupy_rect(&c, &size, 0.0);
    }
    let settings = SearchSettings {
        clearance: inflation,
        grown_cost: f64::INFINITY,
        trap_cost: 0.0,
        commit: 0.0,
    };
    map.search(&v(start[0], start[1]), &v(goal[0], goal[1]), &settings)
        .is_some()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uni(lo: f64, hi: f64, int: bool) -> Range {
        Range::Uniform { lo, hi, int }
    }

    fn plan(style: Style) -> Plan {
        let (text, stem) = match style {
            Style::Forest => (config::FOREST_TOML, "forest"),
            Style::Urban => (config::URBAN_TOML, "urban"),
        };
        Plan {
            style,
            template: config::parse(text, stem).unwrap(),
            stem: stem.into(),
            sets: Vec::new(),
        }
    }

    #[test]
    fn range_values() {
        let r = uni(3.0, 8.0, true);
        assert_eq!(r.value(0.0), "3");
        assert_eq!(r.value(0.999_999), "8");
        assert_eq!(r.value(0.5), "6");
        let r = uni(0.5, 1.5, false);
        assert_eq!(r.value(0.25), "0.750");
        assert_eq!(r.value(0.0), "0.500");
        let r = uni(30.0, 60.0, false);
        assert_eq!(r.value(0.5), "45.00");
        let fixed = uni(0.15, 0.15, false);
        assert_eq!(fixed.value(0.7), "0.15");
        assert!(!fixed.draws());
        assert_eq!(Range::Value("lattice".into()).value(0.3), "lattice");
        // Whole-number ranges of a float key still read as TOML floats.
        let r = uni(1000.0, 3000.0, false);
        assert_eq!(r.value(0.5), "2000.0");
    }

    /// Every world of many seeds: start and goal centres and the keep-clear
    /// discs free of obstacles, the start formation inside the world and
    /// clear of every obstacle, the team size and length in their ranges.
    fn check_worlds(style: Style, seeds: std::ops::Range<u64>) {
        let plan = plan(style);
        for seed in seeds {
            let w = draw(&plan, seed).unwrap_or_else(|e| panic!("{style:?} seed {seed}: {e}"));
            let s = &w.scenario;
            let world = s.world().unwrap();
            let keep = keep_radius(s);
            let ground = world.min[2];
            for p in [s.mission.start, s.mission.goal] {
                for o in &world.obstacles {
                    let d = o.footprint_distance(p[0], p[1]);
                    assert!(
                        d >= keep - 1e-9,
                        "{style:?} seed {seed}: {o:?} {d} m from {p:?}"
                    );
                }
            }
            for p in s.start_positions() {
                for k in 0..3 {
                    assert!(
                        p[k] > world.min[k] && p[k] < world.max[k],
                        "seed {seed}: {p:?}"
                    );
                }
                for o in &world.obstacles {
                    assert!(
                        o.distance(ground, p) > s.vehicle.radius,
                        "seed {seed}: {p:?} in {o:?}"
                    );
                }
            }
            assert!((3..=8).contains(&s.mission.uavs), "seed {seed}");
            let dy = s.mission.goal[1] - s.mission.start[1];
            let (lo, hi) = match style {
                Style::Forest => (30.0, 60.0),
                Style::Urban => (50.0, 90.0),
            };
            assert!(dy >= lo && dy <= hi, "seed {seed}: length {dy}");
            assert!(passage_exists(
                &world,
                s.mission.start,
                s.mission.goal,
                inflation(s)
            ));
            // The file flies what was drawn: it parses back to the same world.
            let back = config::parse(&s.to_toml(), "back").unwrap();
            assert_eq!(back.world().unwrap(), world, "seed {seed}");
        }
    }

    #[test]
    fn forest_worlds_are_valid_for_many_seeds() {
        check_worlds(Style::Forest, 1..61);
    }

    #[test]
    fn urban_worlds_are_valid_for_many_seeds() {
        check_worlds(Style::Urban, 1..41);
    }

    #[test]
    fn the_same_seed_gives_the_same_world() {
        for style in [Style::Forest, Style::Urban] {
            let plan = plan(style);
            let a = draw(&plan, 7).unwrap();
            let b = draw(&plan, 7).unwrap();
            assert_eq!(a.params, b.params);
            assert_eq!(a.scenario.to_toml(), b.scenario.to_toml());
            let c = draw(&plan, 8).unwrap();
            assert_ne!(a.scenario.world().unwrap(), c.scenario.world().unwrap());
        }
    }

    #[test]
    fn sets_fix_or_draw_without_changing_the_other_draws() {
        let base = plan(Style::Forest);
        let a = draw(&base, 3).unwrap();
        let mut p = base.clone();
        p.sets = vec![
            ("mission.uavs".into(), Range::Value("5".into())),
            ("weights.w_t".into(), uni(0.5, 1.5, false)),
            ("safety.margin".into(), Range::Value("0.15".into())),
        ];
        let b = draw(&p, 3).unwrap();
        assert_eq!(b.scenario.mission.uavs, 5);
        assert_eq!(b.scenario.safety.margin, 0.15);
        let w_t = b.scenario.weights.w_t;
        assert!((0.5..=1.5).contains(&w_t), "{w_t}");
        // The drawn w_t is a column; the fixed margin is not.
        assert_eq!(
            b.params.last(),
            Some(&("weights.w_t".to_string(), format!("{w_t:.3}")))
        );
        assert!(b.params.iter().all(|(k, _)| k != "safety.margin"));
        // The other parameters are those of the plain draw.
        for ((ka, va), (kb, vb)) in a.params.iter().zip(&b.params) {
            assert_eq!(ka, kb);
            if ka != "mission.uavs" {
                assert_eq!(va, vb, "{ka}");
            }
        }
        // An impossible fixed value: no world, and the reason.
        let mut p = base.clone();
        p.sets = vec![("campaign.trunks".into(), Range::Value("20000".into()))];
        let e = draw(&p, 3).unwrap_err();
        assert!(e.contains("no valid world"), "{e}");
    }

    /// A team of 24 fits a drawn world as a lattice (4 columns), the
    /// scenario key that makes it fit applied with the team size; as a
    /// polygon it does not.
    #[test]
    fn a_big_lattice_team_is_drawn_with_its_shape() {
        let mut p = plan(Style::Forest);
        p.sets = vec![
            ("mission.uavs".into(), Range::Value("24".into())),
            ("formation.shape".into(), Range::Value("lattice".into())),
        ];
        let w = draw(&p, 5).unwrap();
        assert_eq!(w.scenario.mission.uavs, 24);
        assert_eq!(w.scenario.formation.shape, config::Shape::Lattice);
        p.sets.pop();
        let e = draw(&p, 5).unwrap_err();
        assert!(e.contains("does not fit"), "{e}");
    }

    #[test]
    fn a_wall_across_the_world_leaves_no_passage() {
        let s = config::parse(
            "[mission]\nname='t'\nstart=[10.0,5.0,1.5]\ngoal=[10.0,35.0,1.5]\n\
             [world]\nmin=[0.0,0.0,0.0]\nmax=[20.0,40.0,8.0]\n\
             [[world.obstacles]]\ntype='box'\ncenter=[8.0,20.0,4.0]\nsize=[16.0,1.0,8.0]\n",
            "t",
        )
        .unwrap();
        let world = s.world().unwrap();
        let pass = |r: f64| passage_exists(&world, s.mission.start, s.mission.goal, r);
        // A 4 m gap between the wall's end (x = 16) and the world's side:
        // open for a disc of 1.5 m, shut for 2.1 m (the side is a wall too).
        assert!(pass(1.5));
        assert!(!pass(2.1));
        // The same wall with a trunk in the gap: shut even for 0.9 m.
        let mut blocked = world.clone();
        blocked.obstacles.push(Obstacle::Cylinder {
            center: [18.0, 20.0],
            radius: 0.5,
            height: 8.0,
        });
        assert!(!passage_exists(
            &blocked,
            s.mission.start,
            s.mission.goal,
            0.9
        ));
        // A U open towards the goal, the start inside it: out over the top.
        let u = config::parse(
            "[mission]\nname='u'\nstart=[10.0,8.0,1.5]\ngoal=[10.0,35.0,1.5]\n\
             [world]\nmin=[0.0,0.0,0.0]\nmax=[20.0,40.0,8.0]\n\
             [[world.obstacles]]\ntype='box'\ncenter=[10.0,4.0,4.0]\nsize=[10.0,1.0,8.0]\n\
             [[world.obstacles]]\ntype='box'\ncenter=[5.0,10.0,4.0]\nsize=[1.0,12.0,8.0]\n\
             [[world.obstacles]]\ntype='box'\ncenter=[15.0,10.0,4.0]\nsize=[1.0,12.0,8.0]\n",
            "u",
        )
        .unwrap();
        let uw = u.world().unwrap();
        assert!(passage_exists(&uw, u.mission.start, u.mission.goal, 1.0));
        // Closed on top too: no way out.
        let mut closed = uw.clone();
        closed.obstacles.push(Obstacle::Box {
            center: [10.0, 16.0, 4.0],
            size: [11.0, 1.0, 8.0],
            yaw_deg: 0.0,
        });
        assert!(!passage_exists(
            &closed,
            u.mission.start,
            u.mission.goal,
            0.5
        ));
    }
}
