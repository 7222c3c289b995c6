//! The scenario schema of DESIGN §8: one struct per TOML section.
//!
//! Every section but `[mission]` and `[world]` may be omitted, and every key of
//! an optional section may be omitted on its own; the defaults are defined
//! once, in the `Default` impls below, and are the thesis's scenario 1
//! (Table 4.1). Unknown keys are errors (`deny_unknown_fields`).
//!
//! Units: metres, seconds, radians unless the key name says otherwise
//! (`_deg`, `_ms`, `_hz`, `_s`).

use serde::{Deserialize, Serialize};

/// A whole scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// `[mission]` (required).
    pub mission: Mission,
    /// `[formation]`.
    #[serde(default)]
    pub formation: Formation,
    /// `[weights]`.
    #[serde(default)]
    pub weights: Weights,
    /// `[planner]`.
    #[serde(default)]
    pub planner: Planner,
    /// `[sensing]`.
    #[serde(default)]
    pub sensing: Sensing,
    /// `[comms]`.
    #[serde(default)]
    pub comms: Comms,
    /// `[vehicle]`.
    #[serde(default)]
    pub vehicle: Vehicle,
    /// `[safety]`: the separation filter (issue 12).
    #[serde(default)]
    pub safety: Safety,
    /// `[world]` (required).
    pub world: World,
    /// `[run]`.
    #[serde(default)]
    pub run: Run,
    /// Where the scenario came from (file name and text), used to put line
    /// and column into validation errors. Not part of the schema.
    #[serde(skip)]
    pub(crate) source: crate::source::SourceInfo,
}

/// `[mission]`: what to fly. `start` and `goal` are formation centres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mission {
    /// Mission name, `[a-z0-9-]+` (used in run directory names).
    pub name: String,
    /// Number of UAVs, `1 ..= 128`. Default 6 (Table 4.1).
    #[serde(default = "Mission::default_uavs")]
    pub uavs: usize,
    /// Initial formation centre `[x, y, z]` in m (X₀, Y₀, Z₀).
    pub start: [f64; 3],
    /// Target formation centre `[x, y, z]` in m (X_target …).
    pub goal: [f64; 3],
    /// The mission succeeds when the centre is within this distance of
    /// `goal`, m. Default 0.5.
    #[serde(default = "Mission::default_goal_tolerance")]
    pub goal_tolerance: f64,
    /// Planning steps before the mission times out. Default 400.
    #[serde(default = "Mission::default_max_steps")]
    pub max_steps: u32,
    /// Seed of every random choice (procedural forest, noise). Default 1.
    #[serde(default = "Mission::default_seed")]
    pub seed: u64,
}

impl Mission {
    /// Default `uavs` (Table 4.1: teams of 6).
    pub const UAVS: usize = 6;
    /// Default `goal_tolerance`, m.
    pub const GOAL_TOLERANCE: f64 = 0.5;
    /// Default `max_steps`.
    pub const MAX_STEPS: u32 = 400;
    /// Default `seed`.
    pub const SEED: u64 = 1;

    fn default_uavs() -> usize {
        Self::UAVS
    }
    fn default_goal_tolerance() -> f64 {
        Self::GOAL_TOLERANCE
    }
    fn default_max_steps() -> u32 {
        Self::MAX_STEPS
    }
    fn default_seed() -> u64 {
        Self::SEED
    }
}

/// Formation shape family (§3.2, Fig. 3.10).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// Regular polygon (eq. 3-1 … 3-3).
    Polygon,
    /// Ladder of squares, two columns along the heading.
    Lattice,
}

/// `[formation]`: shape and its bounds (§3.2, §3.6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Formation {
    /// Preferred shape. Default polygon.
    pub shape: Shape,
    /// Whether the other shape is a candidate of the optimization (§3.6.4).
    /// Default false.
    pub switching: bool,
    /// Switching cost J_sw added to the other shape's objective (eq. 3-14).
    /// Default 2.0.
    pub switch_cost: f64,
    /// Preferred size s_pref, m (inter-robot distance). Default 1.4.
    pub s_pref: f64,
    /// Lower size bound s_lower, m (safe inter-robot distance). Default 1.0.
    pub s_lower: f64,
    /// Preferred rotation about the forward axis, rad. Default 0.
    pub theta_pref: f64,
    /// Bound of |rotation|, rad, in (0, π/2]. Default 1.2.
    pub theta_max: f64,
}

impl Default for Formation {
    fn default() -> Self {
        Self {
            shape: Shape::Polygon,
            switching: false,
            switch_cost: 2.0,
            s_pref: 1.4,
            s_lower: 1.0,
            theta_pref: 0.0,
            theta_max: 1.2,
        }
    }
}

/// `[weights]`: cost weights (eq. 3-4 and 3-14 … 3-17), all ≥ 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Weights {
    /// w_a: deviation from the goal heading (eq. 3-4). Default 3.
    pub w_a: f64,
    /// w_d: obstacle distance term (eq. 3-4). Default 4.
    pub w_d: f64,
    /// w_t: translation cost (eq. 3-15). Default 1.
    pub w_t: f64,
    /// w_s: size cost (eq. 3-16). Default 0.5.
    pub w_s: f64,
    /// w_r: rotation cost (eq. 3-17). Default 0.45.
    pub w_r: f64,
    /// w_h: heading continuity, the cost per radian of turning away from
    /// the group's previous heading, added to eq. 3-4 (a departure from
    /// the thesis, docs/design-notes.md). 0 is the thesis. Default 0.5:
    /// corridor-rotate stops dithering 0° ↔ 180° in front of its gap
    /// (22.70 s instead of 47.82 s); 1 slows urban.toml past its
    /// efficiency bound (docs/campaign.md).
    pub w_h: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            w_a: 3.0,
            w_d: 4.0,
            w_t: 1.0,
            w_s: 0.5,
            w_r: 0.45,
            w_h: 0.5,
        }
    }
}

/// `[planner]`: direction decision and split/merge (§3.3, §3.4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Planner {
    /// Planning horizon (waypoint distance), m; must be < `sensing.r_det`.
    /// Default 1.1.
    pub step_length: f64,
    /// Number of candidate headings in Θ (evenly spaced over 360°), ≥ 4.
    /// Default 360.
    pub angles: u32,
    /// Whether the team may split and merge (Alg. 3.2 / 3.3). Default true.
    pub split_merge: bool,
    /// Dead-end escape: a group whose distance to the goal has not shrunk
    /// by `progress_m` (m) in `progress_steps` steps follows a guide path
    /// over its coarse map (docs/design-notes.md). Default 0.5 m.
    pub progress_m: f64,
    /// See `progress_m`; 0 turns the escape off (the thesis). Default 10.
    pub progress_steps: u32,
    /// Cell size of the coarse map of the escape, m. Default 0.5.
    pub map_cell: f64,
    /// Look-ahead of the guide before a stall, m: when the straight way to
    /// the goal is blocked on the coarse map, at the formation's clearance,
    /// within this distance, the heading already aims along the guide
    /// path (docs/design-notes.md); 0 waits for the stall (the thesis's
    /// direct mode). Default 0: a look-ahead of 4 m (R_det) brings more
    /// random forests within 1.5 × the ideal time but takes the splits out
    /// of forest.toml and urban.toml (docs/design-notes.md).
    pub guide_ahead_m: f64,
}

impl Default for Planner {
    fn default() -> Self {
        Self {
            step_length: 1.1,
            angles: 360,
            split_merge: true,
            progress_m: 0.5,
            progress_steps: 10,
            map_cell: 0.5,
            guide_ahead_m: 0.0,
        }
    }
}

/// `[sensing]`: detection radius and lidar.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Sensing {
    /// Detection radius R_det (lidar range), m. Default 4.
    pub r_det: f64,
    /// Lidar rings. Default 16.
    pub lidar_channels: u32,
    /// Vertical field of view `[lo, hi]`, degrees, lo < hi. Default ±30°.
    pub lidar_vfov_deg: [f64; 2],
    /// Azimuths per ring. Default 360.
    pub lidar_points_per_channel: u32,
    /// Scan rate, Hz. Default 10.
    pub lidar_hz: f64,
}

impl Default for Sensing {
    fn default() -> Self {
        Self {
            r_det: 4.0,
            lidar_channels: 16,
            lidar_vfov_deg: [-30.0, 30.0],
            lidar_points_per_channel: 360,
            lidar_hz: 10.0,
        }
    }
}

/// `[comms]`: swarm bus.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Comms {
    /// Communication radius r_com (graph edge when distance ≤ r_com), m.
    /// Default 100.
    pub r_com: f64,
    /// Time to wait for one consensus round, ms. Default 200.
    pub round_timeout_ms: u64,
    /// Heartbeat deadline after which a peer counts as lost, ms. Default 1000.
    /// The floor of the deadline actually used: see `pace_factor`.
    pub peer_timeout_ms: u64,
    /// Which transport every process of the mission uses: `"iceoryx2"`
    /// (shared memory, one host; the default) or `"zenoh"` (TCP/UDP, one
    /// host or many; needs a build with the `zenoh` cargo feature).
    pub transport: Transport,
    /// Zenoh only: a Zenoh JSON5 configuration file (routers, TLS, access
    /// control), relative to the working directory of the processes.
    /// `--zenoh-listen` / `--zenoh-connect` override its endpoints. Default
    /// none: peer mode, endpoints from the command line.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zenoh_config: Option<std::path::PathBuf>,
    /// Zenoh only: multicast scouting (peers on the LAN find each other).
    /// Default false, so that concurrent missions never find each other.
    pub zenoh_scouting: bool,
    /// The peer deadline (and the rounds' patience for live peers, and
    /// worldsim's wait for a late agent) is at least this many times the
    /// slowest of the last 20 complete steps' wall time (issue 16: a
    /// swarm slow everywhere is waited for; a hung peer is still dropped).
    /// Default 4; 0 keeps `peer_timeout_ms` fixed.
    pub pace_factor: f64,
    /// Link faults on every agent's receipts of swarm traffic (rounds and
    /// beacons), in user space over either transport:
    /// `"delay=20ms,jitter=5ms,loss=2%,seed=7"` (issue 15; all parts
    /// optional). Default none: the transport as it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link_faults: Option<consensus::LinkFaults>,
}

impl Default for Comms {
    fn default() -> Self {
        Self {
            r_com: 100.0,
            round_timeout_ms: 200,
            peer_timeout_ms: 1000,
            transport: Transport::Iceoryx2,
            zenoh_config: None,
            zenoh_scouting: false,
            pace_factor: 4.0,
            link_faults: None,
        }
    }
}

/// `comms.transport`: what carries the swarm bus, the world services
/// (sense, command, beacons) and liveness.
pub use consensus::Transport;

/// `[vehicle]`: the quadrotor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Vehicle {
    /// Preferred speed v_pref of the low-level controller, m/s. Default 1.6.
    pub v_pref: f64,
    /// Body sphere radius (collisions, region shrink), m. Default 0.2.
    pub radius: f64,
    /// Physics integration rate, Hz, ≥ 100. Default 1000.
    pub physics_hz: u32,
    /// Rate at which agents stream setpoints (position + velocity
    /// feed-forward) to the vehicle, as PX4 offboard and ArduPilot guided
    /// mode take them, Hz, 10 ..= 100. Default 20. The planning period is
    /// cut into `ceil(T · setpoint_hz)` equal setpoint periods.
    pub setpoint_hz: f64,
}

impl Default for Vehicle {
    fn default() -> Self {
        Self {
            v_pref: 1.6,
            radius: 0.2,
            physics_hz: 1000,
            setpoint_hz: 20.0,
        }
    }
}

/// `[safety]`: the separation filter every agent runs at every setpoint
/// (`formation::safety`). `enabled = false` flies the thesis's pipeline
/// alone (waypoints tracked as commanded).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Safety {
    /// Run the filter. Default true.
    pub enabled: bool,
    /// Smallest centre distance between two UAVs, m, ≥ 2 · vehicle.radius.
    /// Default (omitted): 2 · vehicle.radius + 0.2.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub d_sep: Option<f64>,
    /// Distance kept between a body and an obstacle point (or a dropped
    /// UAV's body), m, ≥ 0. Default 0.1.
    pub margin: f64,
    /// Reassignment (§3.7): assignments whose longest path is within this
    /// of the bottleneck optimum may be chosen to keep the transitions
    /// ≥ d_sep apart, m, ≥ 0. Default 0.6.
    pub assign_slack: f64,
}

impl Default for Safety {
    fn default() -> Self {
        Self {
            enabled: true,
            d_sep: None,
            margin: 0.1,
            assign_slack: 0.6,
        }
    }
}

impl Safety {
    /// The separation distance for a vehicle of `radius` (m).
    pub fn d_sep(&self, radius: f64) -> f64 {
        self.d_sep.unwrap_or(2.0 * radius + 0.2)
    }
}

/// `[world]`: bounds and obstacles. The ground plane is `z = min[2]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    /// Lower corner `[x, y, z]`, m.
    pub min: [f64; 3],
    /// Upper corner `[x, y, z]`, m; greater than `min` in every axis.
    pub max: [f64; 3],
    /// Whether the ground plane `z = min[2]` is solid. Default true.
    #[serde(default = "World::default_ground")]
    pub ground: bool,
    /// Explicit obstacles (`[[world.obstacles]]`).
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// Optional procedural forest, reproducible from `mission.seed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random_forest: Option<RandomForest>,
}

impl World {
    fn default_ground() -> bool {
        true
    }
}

/// One obstacle. The same type is written to `world.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum Obstacle {
    /// Vertical cylinder standing on the ground plane `z = world.min[2]`.
    Cylinder {
        /// Axis position `[x, y]`, m.
        center: [f64; 2],
        /// Radius, m.
        radius: f64,
        /// Height above the ground plane, m.
        height: f64,
    },
    /// Box, rotated by `yaw_deg` about the vertical axis through its centre.
    Box {
        /// Centre `[x, y, z]`, m.
        center: [f64; 3],
        /// Full edge lengths `[sx, sy, sz]`, m (before the yaw).
        size: [f64; 3],
        /// Yaw, degrees, counter-clockwise from +x. Default 0.
        #[serde(default)]
        yaw_deg: f64,
    },
    /// Sphere.
    Sphere {
        /// Centre `[x, y, z]`, m.
        center: [f64; 3],
        /// Radius, m.
        radius: f64,
    },
}

/// `[world.random_forest]`: `count` vertical trunks of the full world height,
/// centres uniform in the area, radii uniform in `radius`, drawn with ChaCha8
/// seeded by `mission.seed` (see [`crate::world`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomForest {
    /// Number of trunks, ≤ 10 000.
    pub count: usize,
    /// Trunk radius range `[lo, hi]`, m, 0 < lo ≤ hi.
    pub radius: [f64; 2],
    /// Lower corner `[x, y]` of the area of trunk centres, m.
    pub area_min: [f64; 2],
    /// Upper corner `[x, y]` of the area of trunk centres, m.
    pub area_max: [f64; 2],
    /// Discs `[x, y, r]` (m) that no trunk surface may enter.
    #[serde(default)]
    pub keep_clear: Vec<[f64; 3]>,
    /// Extension of DESIGN §8 (optional): minimum gap between the surfaces of
    /// two trunks, and between a trunk and an explicit obstacle's footprint,
    /// m. Default 1.0 (wide enough for one UAV of radius 0.2 with margin).
    #[serde(default = "RandomForest::default_min_gap")]
    pub min_gap: f64,
}

impl RandomForest {
    /// Default `min_gap`, m.
    pub const MIN_GAP: f64 = 1.0;
    /// Largest accepted `count`.
    pub const MAX_COUNT: usize = 10_000;

    fn default_min_gap() -> f64 {
        Self::MIN_GAP
    }
}

/// Clock mode of worldsim (DESIGN §7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// worldsim waits for every live agent's command each step.
    Lockstep,
    /// The clock runs at `realtime_factor`; late agents keep their target.
    Realtime,
}

/// `[run]`: how the mission is executed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Run {
    /// Clock mode. Default lockstep.
    pub mode: Mode,
    /// Simulated seconds per wall second in realtime mode, > 0. Default 1.
    pub realtime_factor: f64,
    /// Wall-clock limit of the whole mission, s, > 0. Default 600.
    pub timeout_s: f64,
}

impl Default for Run {
    fn default() -> Self {
        Self {
            mode: Mode::Lockstep,
            realtime_factor: 1.0,
            timeout_s: 600.0,
        }
    }
}
