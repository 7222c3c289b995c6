//! `agent bench …`: the agent's benchmark modes, started by `launcher bench`
//! (no worldsim). The normal command line (`agent --config …`) is untouched;
//! `main` hands over here only when the first argument is `bench`.
//!
//! * `agent bench consensus --id I --agents N --mission-id ID …`: one of N
//!   agent processes placed on a hexagonal lattice. It runs full consensus
//!   steps — Alg. 3.1 max-merge of the n × m cost matrix (m = 360 headings,
//!   `--bins` obstacle bins per row) then Alg. 3.4 hyperplane union
//!   (20 … 60 own rows per agent plus the six world-bound rows every agent
//!   adds) — for the diameter `d` of the r_com graph, over the iceoryx2
//!   swarm bus ([`bus::SwarmLink`], delta flooding) and over Unix datagram
//!   sockets ([`bus::socket::SocketLink`], delta and full flooding), one
//!   after the other in the same process. It prints one JSON line per
//!   process (round and step times, bytes, CPU time, peak RSS, a digest of
//!   every agreed matrix and region), then waits for stdin to close, so
//!   the launcher can measure the mission's shared memory while it is
//!   mapped.
//! * `agent bench pingpong --id 0|1 --mission-id ID …`: a two-process
//!   blocking ping-pong of one round-1 cost envelope over both transports;
//!   one hop = half a round trip (the floor under a consensus round).
//! * `agent bench plan --agents N …`: per-agent planning time per step on
//!   forest scans (see [`plan`]).

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use bus::port::ServiceSettings;
use bus::signals::stop_requested;
use bus::socket::SocketLink;
use bus::swarm::{HEADER_SLACK, SwarmLink};
use clap::{Args, Parser, Subcommand};
use consensus::wire::{BIN_BOUND, HEADER_BOUND, PLANE_BOUND, ROW_BOUND};
use consensus::{
    CostRow, Dissemination, Envelope, ExchangeReport, Fnv1a, Header, HyperplaneUnion, Inbox, Link,
    MaxMerge, Membership, PROTOCOL_VERSION, Payload, Phase, RoundCtx, RowCap, SystemClock,
    run_exchange,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};

/// Headings m of the cost matrix (the thesis's 360 bins).
pub const HEADINGS: usize = 360;
/// Rows every agent adds to its region: the world bounds (exact duplicates
/// across agents, removed by the union).
const WORLD_ROWS: usize = 6;
/// Steps of each run that are not measured (caches, page faults, the
/// stragglers of the start barrier).
const WARMUP: u64 = 2;

#[derive(Parser, Debug)]
#[command(
    name = "agent bench",
    about = "Benchmark modes of the agent (started by `launcher bench`)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// N agents, full consensus steps over iceoryx2 and Unix sockets.
    Consensus(ConsensusArgs),
    /// Two-process ping-pong (one-hop latency).
    Pingpong(PingArgs),
    /// Per-agent planning time per step on forest scans.
    Plan(plan::PlanArgs),
}

/// `agent bench consensus`.
#[derive(Args, Debug, Clone)]
pub struct ConsensusArgs {
    /// This agent's id (0 ..= agents − 1).
    #[arg(long)]
    pub id: u32,
    /// Agents in the bench mission.
    #[arg(long)]
    pub agents: u32,
    /// Mission id (unique per run; names shared memory and sockets).
    #[arg(long)]
    pub mission_id: String,
    /// Measured consensus steps per run (after 2 warm-up steps).
    #[arg(long, default_value_t = 50)]
    pub steps: u64,
    /// Communication radius r_com (m); the lattice spacing is 1 m.
    #[arg(long, default_value_t = 100.0)]
    pub r_com: f64,
    /// Obstacle bins (non-zero costs of eq. 3-4) per cost row, of 360.
    #[arg(long, default_value_t = 60)]
    pub bins: usize,
    /// Fewest own hyperplanes per agent and step.
    #[arg(long, default_value_t = 20)]
    pub planes_min: usize,
    /// Most own hyperplanes per agent and step.
    #[arg(long, default_value_t = 60)]
    pub planes_max: usize,
    /// Round timeout (ms).
    #[arg(long, default_value_t = 2000)]
    pub round_timeout_ms: u64,
    /// Also run the steps over Zenoh, listening on this endpoint (runs 5
    /// and 6 of the JSON line: full steps and Alg. 3.1 only). Needs the
    /// zenoh feature.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_listen: Option<String>,
    /// With `--zenoh-listen`: endpoints to connect to (the lower ids').
    /// Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_connect: Vec<String>,
}

/// `agent bench pingpong`.
#[derive(Args, Debug, Clone)]
pub struct PingArgs {
    /// 0 pings, 1 echoes.
    #[arg(long)]
    pub id: u32,
    /// Mission id.
    #[arg(long)]
    pub mission_id: String,
    /// Round trips measured per transport.
    #[arg(long, default_value_t = 2000)]
    pub iters: usize,
    /// Obstacle bins of the cost row carried (payload size).
    #[arg(long, default_value_t = 60)]
    pub bins: usize,
}

/// Runs `agent bench …` (`args[0]` is `bench`).
pub fn main(args: impl IntoIterator<Item = std::ffi::OsString>) -> Result<()> {
    let cli = Cli::parse_from(args);
    match cli.cmd {
        Cmd::Consensus(a) => consensus_bench(&a),
        Cmd::Pingpong(a) => pingpong(&a),
        Cmd::Plan(a) => plan::run(&a),
    }
}

/// Position of agent `i` of `n` on a hexagonal (triangular) lattice of
/// spacing `s`: `⌈√n⌉` agents per row, odd rows shifted by s/2, rows
/// `s·√3/2` apart, so every interior agent has six neighbours at distance
/// `s`.
pub fn hex_position(i: u32, n: u32, s: f64) -> [f64; 3] {
    let cols = (f64::from(n)).sqrt().ceil().max(1.0) as u32;
    let (r, c) = (i / cols, i % cols);
    let x = f64::from(c) * s + if r % 2 == 1 { s / 2.0 } else { 0.0 };
    let y = f64::from(r) * s * 3f64.sqrt() / 2.0;
    [x, y, 2.0]
}

/// ChaCha8 seeded from `(agent, step, salt)`: the synthetic inputs are
/// the same in every run and on every transport.
fn rng(agent: u32, step: u64, salt: u64) -> ChaCha8Rng {
    let seed = Fnv1a::new()
        .u64(u64::from(agent))
        .u64(step)
        .u64(salt)
        .finish();
    ChaCha8Rng::seed_from_u64(seed)
}

/// Agent `i`'s cost row at `step`: `bins` distinct obstacle bins with
/// costs `(R_det − d)·w_d ∈ (0, 16]` (R_det = 4, w_d = 4), one in ten `+∞`
/// (a heading blocked within one step).
pub fn cost_row(i: u32, step: u64, pos: [f64; 3], bins: usize) -> CostRow {
    let mut rng = rng(i, step, 1);
    let start = rng.random_range(0..HEADINGS);
    let mut b: Vec<(u16, f64)> = (0..bins.min(HEADINGS))
        .map(|k| {
            let bin = ((start + k * 6 + k / 60) % HEADINGS) as u16;
            let c = if rng.random_ratio(1, 10) {
                f64::INFINITY
            } else {
                16.0 * (1.0 - rng.random::<f64>()).max(1e-3)
            };
            (bin, c)
        })
        .collect();
    b.sort_by_key(|x| x.0);
    b.dedup_by_key(|x| x.0);
    CostRow {
        robot: i,
        position: pos,
        bins: b,
    }
}

/// Agent `i`'s region rows at `step`: `planes_min ..= planes_max` random
/// unit-normal planes 1–3 m around its position, plus the six world-bound
/// rows (the same on every agent).
pub fn region_rows(i: u32, step: u64, pos: [f64; 3], lo: usize, hi: usize) -> Vec<[f64; 4]> {
    let mut rng = rng(i, step, 2);
    let k = rng.random_range(lo..=hi.max(lo));
    let mut rows: Vec<[f64; 4]> = (0..k)
        .map(|_| {
            let z = 2.0 * rng.random::<f64>() - 1.0;
            let phi = std::f64::consts::TAU * rng.random::<f64>();
            let r = (1.0 - z * z).sqrt();
            let a = [r * phi.cos(), r * phi.sin(), z];
            let b = a[0] * pos[0] + a[1] * pos[1] + a[2] * pos[2] + 1.0 + 2.0 * rng.random::<f64>();
            [a[0], a[1], a[2], b]
        })
        .collect();
    for (axis, sign, b) in [
        (0, 1.0, 200.0),
        (0, -1.0, 10.0),
        (1, 1.0, 200.0),
        (1, -1.0, 10.0),
        (2, 1.0, 8.0),
        (2, -1.0, 0.0),
    ] {
        let mut r = [0.0; 4];
        r[axis] = sign;
        r[3] = b;
        rows.push(r);
    }
    rows
}

/// Swarm-bus samples queued per connection so that delta flooding loses
/// nothing on this lattice: a neighbour is at most one round ahead, so a
/// connection holds at most the parts of two consecutive rounds. Under
/// delta flooding agent `j`'s round-`k` message carries the items of the
/// agents at hop distance `k − 1` from `j`; its parts follow from the
/// payload bounds of `consensus::wire` and the slice length. Every agent
/// computes the same value (all processes must open the bus alike).
pub fn swarm_buffer(a: &ConsensusArgs, base: &ServiceSettings) -> usize {
    let n = a.agents;
    let members = Membership::new((0..n).map(|i| (i, hex_position(i, n, 1.0))));
    let g = members.graph(a.r_com);
    let budget = base.swarm_slice_len - HEADER_SLACK - HEADER_BOUND;
    let row = ROW_BOUND + BIN_BOUND * a.bins.min(HEADINGS);
    let rows_per_part = (budget / row).max(1);
    let planes = (a.planes_max + WORLD_ROWS) * PLANE_BOUND;
    let d = g.diameter().unwrap_or(0);
    let mut most = 1usize;
    for j in 0..n {
        let mut ring: BTreeMap<u32, usize> = BTreeMap::new();
        for i in 0..n {
            if let Some(h) = g.hops(j, i) {
                *ring.entry(h).or_default() += 1;
            }
        }
        // Ring h travels in round h + 1 ≤ d.
        for (_, &count) in ring.range(..d.max(1)) {
            let cost_parts = count.div_ceil(rows_per_part);
            let region_parts = (count * planes).div_ceil(budget) + 1;
            most = most.max(cost_parts).max(region_parts);
        }
    }
    (2 * most + 2).max(base.swarm_buffer)
}

/// Start barrier on any link (as the mission's): announce `Hello` with the
/// set heard so far until everyone has been heard and has heard everyone.
/// Envelopes of later steps go to `inbox`.
fn barrier<L: Link>(
    link: &mut L,
    me: u32,
    n: u32,
    mission: u64,
    step: u64,
    inbox: &mut Inbox,
) -> Result<()> {
    let mut heard: BTreeMap<u32, bool> = BTreeMap::from([(me, false)]);
    let started = Instant::now();
    let mut last: Option<Instant> = None;
    loop {
        let all_heard = heard.len() as u32 == n;
        let done = all_heard && heard.iter().all(|(&i, full)| i == me || *full);
        if done || last.is_none_or(|t| t.elapsed() >= Duration::from_millis(20)) {
            let env = Envelope {
                version: PROTOCOL_VERSION,
                mission,
                step,
                phase: Phase::Hello,
                round: 0,
                sender: me,
                group: 0,
                position: [0.0; 3],
                sent_us: 0,
                payload: Payload::Hello {
                    heard: heard.keys().copied().collect(),
                },
            };
            link.send(&env).map_err(|e| anyhow!("barrier: {e}"))?;
            last = Some(Instant::now());
        }
        if done {
            return Ok(());
        }
        if stop_requested() {
            bail!("stopped during the start barrier");
        }
        if started.elapsed() > Duration::from_secs(120) {
            bail!("start barrier: heard {} of {n} agents", heard.len());
        }
        if let Some(env) = link
            .recv(Duration::from_millis(20))
            .map_err(|e| anyhow!("barrier: {e}"))?
        {
            match &env.payload {
                Payload::Hello { heard: h } if env.step == step && env.sender < n => {
                    heard.insert(env.sender, h.len() as u32 == n);
                }
                _ if env.step > step => {
                    inbox.push(env);
                }
                _ => {}
            }
        }
    }
}

/// CPU time of the calling thread so far (user + system, µs;
/// `CLOCK_THREAD_CPUTIME_ID`, the scheduler's exact accounting).
pub fn cpu_us() -> u64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we pass.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as u64 * 1_000_000 + t.tv_nsec as u64 / 1000
}

/// Peak resident set of this process (KiB, `VmHWM` of /proc/self/status).
pub fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
}

/// The agreement check of a run: a hash of every step's agreed cost
/// matrix and union, compared across agents. FNV-1a's step applied to
/// 64-bit words rather than bytes (`h ← (h ⊕ w) · prime`): an agent hashes
/// ~7,000 words a step at n = 24 between two exchanges, on cores the other
/// agents' rounds share, and the bytewise [`Fnv1a`] took about as much CPU
/// as the exchanges measured (so it slowed everyone's next round). Not
/// the decision digest of the protocol (`consensus::digest`).
#[derive(Clone, Copy)]
struct Check(u64);

impl Check {
    fn word(self, w: u64) -> Self {
        Self((self.0 ^ w).wrapping_mul(0x0000_0100_0000_01b3))
    }

    fn f64s(self, xs: &[f64]) -> Self {
        xs.iter().fold(self, |h, x| h.word(x.to_bits()))
    }

    /// An agreed cost matrix (robot, position, bins).
    fn cost_rows(self, rows: &BTreeMap<u32, CostRow>) -> Self {
        rows.values().fold(self, |h, r| {
            let h = h.word(u64::from(r.robot)).f64s(&r.position);
            r.bins
                .iter()
                .fold(h, |h, &(b, c)| h.word(u64::from(b)).word(c.to_bits()))
        })
    }
}

/// What one run (transport × dissemination) measured on this agent.
struct RunStats {
    round_us: Vec<u64>,
    latency_us: Vec<u64>,
    costs_round_us: Vec<u64>,
    region_round_us: Vec<u64>,
    step_us: Vec<u64>,
    bytes: Vec<u64>,
    lost_steps: u64,
    rejected: u64,
    cpu_us: u64,
    digest: u64,
    rounds_per_step: u32,
}

/// Runs `WARMUP + steps` consensus steps (costs, then region unless
/// `costs_only`) on `link`.
fn run_steps<L: Link>(
    link: &mut L,
    a: &ConsensusArgs,
    mode: Dissemination,
    base_step: u64,
    mission: u64,
    costs_only: bool,
) -> Result<RunStats> {
    let n = a.agents;
    let me = a.id;
    let pos = hex_position(me, n, 1.0);
    let membership = Membership::new((0..n).map(|i| (i, hex_position(i, n, 1.0))));
    let clock = SystemClock::new();
    let mut inbox = Inbox::new(64 * (n as usize).max(8));
    barrier(link, me, n, mission, base_step, &mut inbox)?;
    let mut st = RunStats {
        round_us: Vec::new(),
        latency_us: Vec::new(),
        costs_round_us: Vec::new(),
        region_round_us: Vec::new(),
        step_us: Vec::new(),
        bytes: Vec::new(),
        lost_steps: 0,
        rejected: 0,
        cpu_us: 0,
        digest: 0,
        rounds_per_step: 0,
    };
    let mut digest = Check(Fnv1a::new().finish());
    let timeout = Duration::from_millis(a.round_timeout_ms);
    let max_rows = (a.planes_max + WORLD_ROWS) * n as usize;
    for s in 1..=WARMUP + a.steps {
        if stop_requested() {
            bail!("stopped");
        }
        let step = base_step + s;
        let header = |phase| Header {
            mission,
            step,
            phase,
            me,
            group: 0,
            position: pos,
        };
        let (row, own) = (
            cost_row(me, s, pos, a.bins),
            region_rows(me, s, pos, a.planes_min, a.planes_max),
        );
        // CPU and wall time of the two exchanges only (not of making the
        // synthetic inputs or digesting the results).
        let (t0, cpu0) = (Instant::now(), cpu_us());
        let ctx = RoundCtx::new(header(Phase::Costs), &membership, a.r_com, timeout, &clock)?;
        let mut mm = MaxMerge::new(row, HEADINGS, 0..n, mode)?;
        let rc = run_exchange(link, &ctx, &mut mm, &mut inbox)?;
        let own = if costs_only {
            &own[own.len() - 1..]
        } else {
            &own[..]
        };
        // max_rows holds every agent's rows: the cap is never reached, and
        // the reference point does not matter.
        let cap = RowCap {
            max_rows,
            reference: [0.0; 3],
        };
        let mut hu = HyperplaneUnion::new(own, mode, consensus::union::DEFAULT_TOL, cap)?;
        let rr = if costs_only {
            ExchangeReport::default()
        } else {
            let ctx = RoundCtx::new(header(Phase::Region), &membership, a.r_com, timeout, &clock)?;
            run_exchange(link, &ctx, &mut hu, &mut inbox)?
        };
        let (elapsed, cpu) = (t0.elapsed(), cpu_us() - cpu0);
        let lost = !mm.missing().is_empty() || !rc.missing.is_empty() || !rr.missing.is_empty();
        digest = digest.word(s).cost_rows(mm.rows());
        for r in hu.rows() {
            digest = digest.f64s(r);
        }
        if s > WARMUP {
            let both = |f: fn(&ExchangeReport) -> u64| f(&rc) + f(&rr);
            st.round_us.extend(rc.round_us.iter().chain(&rr.round_us));
            st.latency_us
                .extend(rc.latency_us.iter().chain(&rr.latency_us));
            st.costs_round_us.extend(&rc.round_us);
            st.region_round_us.extend(&rr.round_us);
            st.step_us.push(elapsed.as_micros() as u64);
            st.bytes.push(both(|r| r.bytes_sent));
            st.rejected += rc.rejected_total() + rr.rejected_total();
            st.lost_steps += u64::from(lost);
            st.cpu_us += cpu;
            st.rounds_per_step = rc.rounds + rr.rounds;
        }
    }
    st.digest = digest.0;
    Ok(st)
}

fn stats_json(transport: &str, mode: Dissemination, st: &RunStats, costs_only: bool) -> Value {
    json!({
        "transport": transport,
        "exchanges": if costs_only { "alg_3_1" } else { "alg_3_1+alg_3_4" },
        "mode": format!("{mode:?}").to_lowercase(),
        "rounds_per_step": st.rounds_per_step,
        "round_us": st.round_us,
        "latency_us": st.latency_us,
        "costs_round_us": st.costs_round_us,
        "region_round_us": st.region_round_us,
        "step_us": st.step_us,
        "bytes": st.bytes,
        "lost_steps": st.lost_steps,
        "rejected": st.rejected,
        "cpu_us": st.cpu_us,
        "digest": format!("{:016x}", st.digest),
    })
}

/// Blocks until stdin is closed (the launcher has measured) or SIGTERM,
/// draining `links` meanwhile (slower peers may still be sending).
fn wait_for_stdin_eof(links: &mut [&mut dyn Link]) {
    let mut buf = [0u8; 64];
    loop {
        if stop_requested() {
            return;
        }
        for l in links.iter_mut() {
            while let Ok(Some(_)) = l.recv(Duration::ZERO) {}
        }
        let mut fds = [libc::pollfd {
            fd: 0,
            events: libc::POLLIN,
            revents: 0,
        }];
        // SAFETY: poll/read on fd 0 with valid buffers.
        let r = unsafe { libc::poll(fds.as_mut_ptr(), 1, 20) };
        if r > 0 {
            let k = unsafe { libc::read(0, buf.as_mut_ptr().cast(), buf.len()) };
            if k <= 0 {
                return;
            }
        } else if r < 0 && std::io::Error::last_os_error().kind() != std::io::ErrorKind::Interrupted
        {
            return;
        }
    }
}

fn consensus_bench(a: &ConsensusArgs) -> Result<()> {
    if a.agents == 0 || a.id >= a.agents {
        bail!("--id {} but --agents {}", a.id, a.agents);
    }
    if a.planes_min > a.planes_max || a.bins > HEADINGS {
        bail!("need planes_min ≤ planes_max and bins ≤ {HEADINGS}");
    }
    let n = a.agents as usize;
    let base = ServiceSettings::for_agents(n);
    let settings = ServiceSettings {
        swarm_buffer: swarm_buffer(a, &base),
        ..base
    };
    let mission = bus::mission::mission_hash(&a.mission_id);
    let diameter = Membership::new((0..a.agents).map(|i| (i, hex_position(i, a.agents, 1.0))))
        .graph(a.r_com)
        .component_diameter(a.id)
        .unwrap_or(0);
    // Both links live for the whole process, so the shared memory the
    // launcher measures at the end is the bus's.
    let mut iox = SwarmLink::open(&a.mission_id, a.id, settings.clone())
        .map_err(|e| anyhow!("opening the swarm bus: {e}"))?;
    let mut sock = SocketLink::open(&a.mission_id, a.id, a.agents, settings.swarm_slice_len)
        .context("opening the socket link")?;
    // JSON runs 0-2: full steps (Alg. 3.1 + 3.4); 3-4: Alg. 3.1 only,
    // which isolates the transport from the union's CPU cost. Executed
    // transport by transport: once an agent uses the sockets it reads them
    // until it exits, so a slower peer's datagrams always drain (a socket
    // send waits while the receiver's queue is full).
    let iox_full = run_steps(&mut iox, a, Dissemination::Delta, 1_000_000, mission, false)?;
    let iox_costs = run_steps(&mut iox, a, Dissemination::Delta, 4_000_000, mission, true)?;
    let rss_iox = peak_rss_kib();
    let sock_delta = run_steps(
        &mut sock,
        a,
        Dissemination::Delta,
        2_000_000,
        mission,
        false,
    )?;
    let sock_full = run_steps(&mut sock, a, Dissemination::Full, 3_000_000, mission, false)?;
    let sock_costs = run_steps(&mut sock, a, Dissemination::Delta, 5_000_000, mission, true)?;
    // Runs 5-6 over Zenoh (after the sockets, which keep draining).
    let mut zenoh = None;
    let mut zenoh_runs = Vec::new();
    if let Some(listen) = &a.zenoh_listen {
        let opts = bus::BusOptions {
            transport: bus::Transport::Zenoh,
            settings: settings.clone(),
            zenoh: bus::ZenohOptions {
                listen: vec![listen.clone()],
                connect: a.zenoh_connect.clone(),
                ..bus::ZenohOptions::default()
            },
        };
        let node = bus::Bus::open(&a.mission_id, bus::Role::Agent(a.id), &opts)
            .map_err(|e| anyhow!("opening the mission on Zenoh: {e}"))?;
        let mut link = node
            .swarm(a.id)
            .map_err(|e| anyhow!("opening the Zenoh swarm bus: {e}"))?;
        let full = run_steps(
            &mut link,
            a,
            Dissemination::Delta,
            6_000_000,
            mission,
            false,
        )?;
        let costs = run_steps(&mut link, a, Dissemination::Delta, 7_000_000, mission, true)?;
        zenoh_runs.push(stats_json("zenoh", Dissemination::Delta, &full, false));
        zenoh_runs.push(stats_json("zenoh", Dissemination::Delta, &costs, true));
        zenoh = Some((node, link));
    }
    let mut runs = vec![
        stats_json("iceoryx2", Dissemination::Delta, &iox_full, false),
        stats_json("socket", Dissemination::Delta, &sock_delta, false),
        stats_json("socket", Dissemination::Full, &sock_full, false),
        stats_json("iceoryx2", Dissemination::Delta, &iox_costs, true),
        stats_json("socket", Dissemination::Delta, &sock_costs, true),
    ];
    runs.extend(zenoh_runs);
    let line = json!({
        "id": a.id,
        "agents": a.agents,
        "diameter": diameter,
        "swarm_buffer": settings.swarm_buffer,
        "rss_kib_after_iceoryx2": rss_iox,
        "rss_kib": peak_rss_kib(),
        "iceoryx2_rejected": iox.rejected().total(),
        "runs": runs,
    });
    println!("{line}");
    match &mut zenoh {
        Some((_node, link)) => wait_for_stdin_eof(&mut [&mut iox, &mut sock, link]),
        None => wait_for_stdin_eof(&mut [&mut iox, &mut sock]),
    }
    Ok(())
}

fn ping_env(mission: u64, me: u32, step: u64, row: &CostRow) -> Envelope {
    Envelope {
        version: PROTOCOL_VERSION,
        mission,
        step,
        phase: Phase::Costs,
        round: 1,
        sender: me,
        group: 0,
        position: row.position,
        sent_us: 0,
        payload: Payload::Costs(vec![row.clone()]),
    }
}

/// One transport's ping-pong: agent 0 measures `iters` round trips, agent
/// 1 echoes each ping until the stop ping (`step = u64::MAX`).
fn ping_on<L: Link>(link: &mut L, a: &PingArgs, mission: u64, base: u64) -> Result<Vec<u64>> {
    let row = cost_row(a.id, 0, [0.0; 3], a.bins);
    let mut inbox = Inbox::default();
    barrier(link, a.id, 2, mission, base, &mut inbox)?;
    let wait = Duration::from_secs(5);
    let mut rtt = Vec::with_capacity(a.iters);
    if a.id == 1 {
        loop {
            if stop_requested() {
                bail!("stopped");
            }
            let Some(e) = link.recv(wait).map_err(|e| anyhow!("{e}"))? else {
                continue;
            };
            if e.step == u64::MAX {
                return Ok(rtt);
            }
            if e.step > base && e.phase == Phase::Costs {
                link.send(&ping_env(mission, 1, e.step, &row))
                    .map_err(|e| anyhow!("{e}"))?;
            }
        }
    }
    for k in 1..=a.iters as u64 + 100 {
        let step = base + k;
        let t0 = Instant::now();
        link.send(&ping_env(mission, 0, step, &row))
            .map_err(|e| anyhow!("{e}"))?;
        loop {
            match link.recv(wait).map_err(|e| anyhow!("{e}"))? {
                Some(e) if e.step == step => break,
                Some(_) => {}
                None => bail!("no echo for ping {k}"),
            }
        }
        if k > 100 {
            rtt.push(t0.elapsed().as_nanos() as u64);
        }
    }
    let mut stop = ping_env(mission, 0, u64::MAX, &row);
    stop.payload = Payload::Heartbeat;
    link.send(&stop).map_err(|e| anyhow!("{e}"))?;
    Ok(rtt)
}

fn pingpong(a: &PingArgs) -> Result<()> {
    if a.id > 1 {
        bail!("pingpong needs --id 0 or 1");
    }
    let settings = ServiceSettings::for_agents(2);
    let mission = bus::mission::mission_hash(&a.mission_id);
    let mut iox = SwarmLink::open(&a.mission_id, a.id, settings.clone())
        .map_err(|e| anyhow!("opening the swarm bus: {e}"))?;
    let mut sock = SocketLink::open(&a.mission_id, a.id, 2, settings.swarm_slice_len)
        .context("opening the socket link")?;
    let iox_rtt = ping_on(&mut iox, a, mission, 1_000_000)?;
    let sock_rtt = ping_on(&mut sock, a, mission, 2_000_000)?;
    if a.id == 0 {
        let payload =
            bus::wire::encode(&ping_env(mission, 0, 1, &cost_row(0, 0, [0.0; 3], a.bins)))
                .map(|b| b.len())
                .unwrap_or(0);
        println!(
            "{}",
            json!({"payload_bytes": payload, "iceoryx2_rtt_ns": iox_rtt, "socket_rtt_ns": sock_rtt})
        );
    }
    Ok(())
}

/// `agent bench plan`: per-agent planning time per step on forest scans.
///
/// The built-in forest scenario (`configs/forest.toml`) with N UAVs. Each
/// step every UAV takes its own lidar scan with `crates/sim`'s lidar (the
/// same ray caster worldsim uses) and runs the agent's stages on it:
/// *costs* (own-body filter, eq. 3-4 ranges and costs, direction decision
/// eq. 3-5 on the agreed matrix), *IRIS* (own region, Alg. 3.4 line 2),
/// *SQP* (redundant-row removal of the merged region and the formation
/// optimization, eq. 3-13 … 3-18) and *LBAP* (§3.7 bottleneck assignment).
/// The consensus exchanges are done in process (their cost is
/// `bench consensus`'s). SQP and LBAP have identical inputs on every agent
/// of the group, so they run once per step and count for every agent.
/// After each step every UAV is moved to its target (a kinematic flight
/// along the planner's own forest trajectory); the group stays one group
/// (no split), so the formation's size grows with N.
mod plan {
    use super::*;
    use crate::params;
    use crate::scan::obstacle_points;
    use formation::assign;
    use formation::direction;
    use formation::nalgebra::Vector3;
    use formation::region::{self, Row3};
    use formation::step::{self, FormationState, Member};

    /// `agent bench plan`.
    #[derive(Args, Debug, Clone)]
    pub struct PlanArgs {
        /// UAVs.
        #[arg(long)]
        pub agents: usize,
        /// Planning steps.
        #[arg(long, default_value_t = 30)]
        pub steps: usize,
    }

    fn world(s: &config::Scenario) -> Result<sim::World> {
        let spec = s.world().map_err(|e| anyhow!("{e}"))?;
        Ok(sim::World::from_spec(&spec))
    }

    fn ms(d: Duration) -> f64 {
        d.as_secs_f64() * 1e3
    }

    pub fn run(a: &PlanArgs) -> Result<()> {
        let base = config::Scenario::forest().map_err(|e| anyhow!("{e}"))?;
        // Large swarms do not fit the forest's start area as a polygon:
        // then they start as a hexagonal lattice of spacing s_pref around
        // the start, inside the world.
        let (s, starts) = match base.clone().with_uavs(a.agents) {
            Ok(s) => {
                let st = s.start_positions();
                (s, st)
            }
            Err(_) => {
                let sp = base.formation.s_pref;
                let n = a.agents as u32;
                let raw: Vec<[f64; 3]> = (0..n).map(|i| hex_position(i, n, sp)).collect();
                let cx = raw.iter().map(|p| p[0]).sum::<f64>() / f64::from(n);
                let cy = raw.iter().map(|p| p[1]).sum::<f64>() / f64::from(n);
                let (lo, hi) = (base.world.min, base.world.max);
                let st = raw
                    .iter()
                    .map(|p| {
                        [
                            (p[0] - cx + base.mission.start[0]).clamp(lo[0] + 0.5, hi[0] - 0.5),
                            (p[1] - cy + base.mission.start[1]).clamp(lo[1] + 0.5, hi[1] - 0.5),
                            base.mission.start[2],
                        ]
                    })
                    .collect();
                (base, st)
            }
        };
        let p = params::planner(&s);
        let w = world(&s)?;
        let lidar = sim::Lidar::new(params::lidar(&s)).map_err(|e| anyhow!("{e}"))?;
        let radius = s.vehicle.radius;
        let clearance = radius + 0.25;
        let n = starts.len();
        let mut pos: Vec<Vector3<f64>> = starts.iter().map(|q| Vector3::from(*q)).collect();
        let ids: Vec<u32> = (0..n as u32).collect();
        let mut prev: Option<FormationState> = None;
        let (mut costs, mut iris, mut sqp, mut lbap, mut total) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut scan_points, mut region_rows_n, mut holds) = (0usize, 0usize, 0usize);
        for _ in 0..a.steps {
            if stop_requested() {
                bail!("stopped");
            }
            // Sensing (not timed: the simulator's work).
            let scans: Vec<Vec<[f32; 3]>> = (0..n)
                .map(|i| {
                    let others: Vec<Vector3<f64>> =
                        (0..n).filter(|&j| j != i).map(|j| pos[j]).collect();
                    lidar
                        .scan_world(&w, &pos[i], &others, radius)
                        .iter()
                        .map(|q| [q.x as f32, q.y as f32, q.z as f32])
                        .collect()
                })
                .collect();
            scan_points += scans.iter().map(Vec::len).sum::<usize>();
            let bodies: Vec<(Vector3<f64>, Vector3<f64>)> = pos.iter().map(|q| (*q, *q)).collect();
            // Costs: every agent its own row.
            let mut t_costs = vec![Duration::ZERO; n];
            let mut members = Vec::with_capacity(n);
            for i in 0..n {
                let t = Instant::now();
                let pts = obstacle_points(&scans[i], &bodies, clearance);
                let ranges = direction::ranges(&pts, &pos[i], &p.headings, &p.direction);
                let obstacle = direction::obstacle_costs(&ranges, &p.direction);
                t_costs[i] = t.elapsed();
                members.push(Member {
                    id: ids[i],
                    position: pos[i],
                    obstacle,
                    passage: None,
                    velocity: Vector3::zeros(),
                });
            }
            // Direction decision on the agreed matrix: every agent.
            let mut dir = None;
            for tc in t_costs.iter_mut() {
                let t = Instant::now();
                dir = Some(step::direction_step(&members, false, None, false, &p));
                *tc += t.elapsed();
            }
            let dir = dir.context("no agents")?;
            // IRIS: every agent its own region.
            let mut t_iris = vec![Duration::ZERO; n];
            let mut union: Vec<Row3> = Vec::new();
            // The bounds every member of the mission uses (agent::mission).
            let bounds = step::group_bounds(&pos, &p);
            for i in 0..n {
                let t = Instant::now();
                let pts = obstacle_points(&scans[i], &bodies, clearance);
                let own = step::own_region_within(
                    &pts,
                    &[],
                    radius,
                    &bounds,
                    &step::IrisSeed::at(dir.waypoint),
                    &p,
                );
                t_iris[i] = t.elapsed();
                if let Ok(poly) = own {
                    region::union_rows(&mut union, &region::to_rows(&poly), 1e-9);
                }
            }
            // SQP (with the redundancy pass of the merged region), once:
            // with the previous state and no reassignment it runs no LBAP.
            let t = Instant::now();
            let merged = region::remove_redundant(&region::from_rows(&union), 1e-9);
            let held = prev.clone().unwrap_or(FormationState {
                kind: p.preferred,
                members: ids.clone(),
                vertex_of: (0..n).collect(),
                frame: formation::shape::Frame::from_heading(dir.alpha),
                assigned: formation::shape::Frame::from_heading(dir.alpha),
                warm: None,
                rotation: 0.0,
            });
            let fd = step::formation_step(&members, &dir, &merged, Some(&held), false, &p);
            let t_sqp = t.elapsed();
            region_rows_n += merged.len();
            // LBAP on the optimized vertices.
            let t = Instant::now();
            let targets: Vec<Vector3<f64>> = fd.targets.iter().map(|(_, q)| *q).collect();
            let cost = assign::distance_matrix(&pos, &targets);
            let assignment = assign::bottleneck_assignment(&cost);
            let t_lbap = t.elapsed();
            if fd.infeasible {
                holds += 1;
            }
            for i in 0..n {
                costs.push(ms(t_costs[i]));
                iris.push(ms(t_iris[i]));
                sqp.push(ms(t_sqp));
                lbap.push(ms(t_lbap));
                total.push(ms(t_costs[i] + t_iris[i] + t_sqp + t_lbap));
            }
            // Fly: everyone to its assigned target.
            if let Ok(asg) = assignment {
                for (i, &v) in asg.target_of.iter().enumerate() {
                    pos[i] = targets[v];
                }
            }
            prev = Some(fd.state);
        }
        let st = |v: &[f64]| {
            let mut s = v.to_vec();
            s.sort_by(f64::total_cmp);
            let q = |f: f64| s[((s.len() - 1) as f64 * f).round() as usize];
            json!({
                "median": q(0.5), "p99": q(0.99), "max": q(1.0),
                "mean": s.iter().sum::<f64>() / s.len() as f64
            })
        };
        if total.is_empty() {
            bail!("no steps");
        }
        let centre = pos.iter().fold(Vector3::zeros(), |c, q| c + q) / n as f64;
        println!(
            "{}",
            json!({
                "agents": n,
                "steps": a.steps,
                "costs_ms": st(&costs),
                "iris_ms": st(&iris),
                "sqp_ms": st(&sqp),
                "lbap_ms": st(&lbap),
                "total_ms": st(&total),
                "mean_scan_points": scan_points as f64 / (n * a.steps) as f64,
                "mean_region_rows": region_rows_n as f64 / a.steps as f64,
                "hold_steps": holds,
                "final_centre": [centre.x, centre.y, centre.z],
            })
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_lattice_has_six_neighbours_inside() {
        // 25 agents, 5 per row: agent 12 (row 2, col 2) is interior.
        let m = Membership::new((0..25).map(|i| (i, hex_position(i, 25, 1.0))));
        let g = m.graph(1.05);
        assert_eq!(g.neighbours(12).len(), 6);
        // Corner 0 (row 0, col 0): right neighbour 1 and row-1 agent 5
        // (shifted by +0.5): distance 1 each.
        assert_eq!(g.neighbours(0), vec![1, 5]);
        assert_eq!(m.graph(100.0).diameter(), Some(1));
    }

    #[test]
    fn six_agents_on_the_lattice_have_diameter_three() {
        // 3 per row: (0,0),(1,0),(2,0) and (0.5,h),(1.5,h),(2.5,h); 0 → 5
        // needs 0-1-2-5 or 0-3-4-5: three hops.
        let m = Membership::new((0..6).map(|i| (i, hex_position(i, 6, 1.0))));
        assert_eq!(m.graph(1.05).diameter(), Some(3));
    }

    #[test]
    fn synthetic_inputs_are_valid_and_sized() {
        let r = cost_row(3, 7, [1.0, 2.0, 2.0], 60);
        assert_eq!(r.bins.len(), 60);
        assert!(r.bins.windows(2).all(|w| w[0].0 < w[1].0));
        assert!(
            r.bins
                .iter()
                .all(|&(b, c)| usize::from(b) < HEADINGS && c > 0.0)
        );
        let rows = region_rows(3, 7, [1.0, 2.0, 2.0], 20, 60);
        assert!((20 + WORLD_ROWS..=60 + WORLD_ROWS).contains(&rows.len()));
        for r in &rows {
            let n = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            assert!((n - 1.0).abs() < 1e-12);
        }
        // Same seed, same rows; another step, other rows.
        assert_eq!(rows, region_rows(3, 7, [1.0, 2.0, 2.0], 20, 60));
        assert_ne!(rows, region_rows(3, 8, [1.0, 2.0, 2.0], 20, 60));
    }

    #[test]
    fn swarm_buffer_covers_two_rounds_of_parts() {
        let base = ServiceSettings::for_agents(6);
        let mut a = ConsensusArgs {
            id: 0,
            agents: 6,
            mission_id: "x".into(),
            steps: 1,
            r_com: 100.0,
            bins: 60,
            planes_min: 20,
            planes_max: 60,
            round_timeout_ms: 100,
            zenoh_listen: None,
            zenoh_connect: Vec::new(),
        };
        // d = 1: one own row (1024 B) and ≤ 66 planes (2640 B) per round,
        // one part each (+1 for packing): 2·2 + 2 = 6.
        assert_eq!(swarm_buffer(&a, &base), 6);
        // 96 agents, 6 neighbours per agent: the largest ring decides.
        a.agents = 96;
        a.r_com = 1.05;
        assert!(swarm_buffer(&a, &ServiceSettings::for_agents(96)) > 6);
    }
}
