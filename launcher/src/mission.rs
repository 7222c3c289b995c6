//! `launcher run`: one mission from start to results.

use crate::children::{ChildMsg, Children, Role};
use crate::cli::RunArgs;
use crate::faults::{Action, Flood, Target};
use crate::output::{self, Flight};
use crate::plan::{Only, Plan};
use anyhow::{Context, Result, bail};
use report::events::{AgentEvent, ExitKind, WorldEvent};
use report::files::{FaultRecord, Outcome};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// Wall time the simulator may stay silent before the mission is stopped
/// (at least; it follows the pace of the last steps, `comms.pace_factor`
/// times the slowest recent gap between steps: 48 agents on 2 cores take
/// seconds per step, issue 16).
const SILENCE: Duration = Duration::from_secs(30);
/// The silence allowed before the first step: the processes start, pass
/// the start barrier and plan their first step (every agent waits up to a
/// minute for its peers in each).
const FIRST_SILENCE: Duration = Duration::from_secs(150);
/// Grace period between SIGTERM and SIGKILL.
const GRACE: Duration = Duration::from_secs(5);

/// Loads, validates and prepares; bad input is exit 2 before anything starts.
pub fn run(args: RunArgs) -> Result<ExitCode> {
    let plan = match prepare(&args) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("launcher: {e:#}");
            return Ok(ExitCode::from(2));
        }
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let (outcome, flight) = match rt.block_on(fly(&plan))? {
        Some(r) => r,
        None => return Ok(ExitCode::from(2)),
    };
    if let Some(Only::Agents(ids)) = &plan.only {
        return agents_only_end(&plan, ids, &flight);
    }
    let summary = output::write_all(&plan, outcome, &flight)?;
    eprintln!(
        "{}: {:?} after {:.2} s ({} steps), {} collisions, paths {:.2}–{:.2} m, results in {}",
        plan.mission_id,
        summary.outcome,
        summary.mission_time_s,
        summary.steps,
        summary.collisions,
        summary
            .path_length_m
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min),
        summary.path_length_m.iter().copied().fold(0.0, f64::max),
        plan.out.display()
    );
    Ok(if summary.reached_goal {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The end of `--only A..B`: the agents' records written, one line, and
/// exit 0 when every agent here flew and left with its simulator (or was
/// stopped), 1 otherwise.
fn agents_only_end(plan: &Plan, ids: &[u32], flight: &Flight) -> Result<ExitCode> {
    output::write_agent_records(plan, flight)?;
    let steps = flight.agent_step_count();
    let bad: Vec<String> = ids
        .iter()
        .filter(|i| {
            !matches!(
                flight.exits.get(i),
                Some(ExitKind::SimulatorGone | ExitKind::Stopped)
            )
        })
        .map(|i| match flight.exits.get(i) {
            Some(k) => format!("agent {i}: {k:?}"),
            None => format!("agent {i}: no exit reported"),
        })
        .collect();
    eprintln!(
        "{}: agents {:?} flew {steps} agent-steps{}, results in {}",
        plan.mission_id,
        ids,
        if bad.is_empty() {
            " and ended with their simulator".to_string()
        } else {
            format!("; {}", bad.join(", "))
        },
        plan.out.display()
    );
    Ok(if bad.is_empty() && steps > 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn prepare(args: &RunArgs) -> Result<Plan> {
    let (text, origin) = match &args.config {
        Some(p) => (
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
            p.display().to_string(),
        ),
        None => (
            config::FOREST_TOML.to_string(),
            "<built-in forest.toml>".to_string(),
        ),
    };
    let mut scenario = config::parse(&text, &origin).map_err(|e| anyhow::anyhow!("{e}"))?;
    // Every override is applied, then the whole is validated once, so
    // that `--uavs 24 --set formation.shape=lattice` is judged as a whole.
    let mut sets: Vec<(String, String)> = Vec::new();
    if let Some(n) = args.uavs {
        sets.push(("mission.uavs".into(), n.to_string()));
    }
    if let Some(s) = args.seed {
        sets.push(("mission.seed".into(), s.to_string()));
    }
    if let Some(t) = &args.transport {
        sets.push(("comms.transport".into(), format!("\"{t}\"")));
    }
    if let Some(f) = &args.link_faults {
        // Parsed here for a message naming the flag, not the key.
        let f: consensus::LinkFaults = f
            .parse()
            .map_err(|e| anyhow::anyhow!("--link-faults {f}: {e}"))?;
        sets.push(("comms.link_faults".into(), format!("\"{f}\"")));
    }
    for kv in &args.set {
        let (key, value) = kv
            .split_once('=')
            .ok_or_else(|| anyhow::anyhow!("--set {kv}: expected KEY=VALUE"))?;
        sets.push((key.trim().into(), value.trim().into()));
    }
    scenario
        .set_all(&sets)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let mission_id = args
        .mission_id
        .clone()
        .unwrap_or_else(|| scenario.mission.name.clone());
    bus::mission::MissionId::new(&mission_id).map_err(|e| anyhow::anyhow!("--mission-id: {e}"))?;
    let faults = crate::faults::parse_all(
        &args.kill,
        &args.stop,
        &args.throttle,
        scenario.mission.uavs,
    )?;
    let diverge = crate::faults::parse_diverge(&args.diverge, scenario.mission.uavs)?;
    let cpu_controller = if args.throttle.is_empty() {
        None
    } else {
        Some(crate::throttle::CpuController::find()?)
    };
    let out = match &args.out {
        Some(o) => o.clone(),
        None => PathBuf::from("runs").join(format!("{mission_id}-{}", timestamp())),
    };
    std::fs::create_dir_all(out.join("logs"))
        .with_context(|| format!("creating {}", out.display()))?;
    let config_path = out.join("scenario.toml");
    std::fs::write(&config_path, scenario.to_toml())
        .with_context(|| format!("writing {}", config_path.display()))?;
    let world = scenario.world().map_err(|e| anyhow::anyhow!("{e}"))?;
    std::fs::write(out.join("world.json"), world.to_json()).context("writing world.json")?;
    let bin_dir = match &args.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()?
            .parent()
            .context("launcher has no directory")?
            .to_path_buf(),
    };
    for b in ["agent", "worldsim"] {
        if !bin_dir.join(b).is_file() {
            bail!(
                "{} not found in {} (build the workspace: cargo build --release)",
                b,
                bin_dir.display()
            );
        }
    }
    let only = match &args.only {
        Some(o) => Some(Only::parse(o, scenario.mission.uavs).map_err(anyhow::Error::msg)?),
        None => None,
    };
    if let Some(o) = &only {
        if scenario.comms.transport != config::Transport::Zenoh {
            bail!("--only needs --transport zenoh (the other parts run on other hosts)");
        }
        if args.netns || args.flood.is_some() {
            bail!("--only runs one part of a mission: not with --netns or --flood");
        }
        if args.zenoh_listen.is_empty() {
            bail!("--only needs --zenoh-listen ENDPOINT: where the other hosts reach this part");
        }
        let local = Only::agents(Some(o), scenario.mission.uavs);
        if let Some(f) = faults.iter().find(|f| match f.target {
            crate::faults::Target::Agent(i) => !local.contains(&i),
            crate::faults::Target::Worldsim => !Only::runs_world(Some(o)),
        }) {
            bail!(
                "{}: not started by this launcher (--only {})",
                f.spec,
                o.describe()
            );
        }
        if local.len() > 1 && args.zenoh_listen.iter().any(|e| !e.ends_with(":0")) {
            bail!(
                "--only with several agents: give --zenoh-listen with port 0 (one free port each)"
            );
        }
        if matches!(o, Only::Agents(_)) && args.zenoh_connect.is_empty() {
            bail!("--only A..B needs --zenoh-connect ENDPOINT: the simulator's host");
        }
    } else if !args.zenoh_listen.is_empty() {
        bail!("--zenoh-listen is for --only (the launcher picks the endpoints of a whole mission)");
    }
    if !args.zenoh_connect.is_empty() {
        if scenario.comms.transport != config::Transport::Zenoh {
            bail!("--zenoh-connect needs --transport zenoh");
        }
        if args.netns {
            bail!(
                "--zenoh-connect and --netns: the namespaces cannot reach an endpoint of this host"
            );
        }
    }
    if args.netns {
        if scenario.comms.transport != config::Transport::Zenoh {
            bail!("--netns needs --transport zenoh (iceoryx2 is shared memory on one host)");
        }
        if args.flood.is_some() {
            bail!(
                "--netns and --flood: the flood runs in the launcher's namespace and cannot reach the mission's"
            );
        }
        crate::privilege::require_root("--netns", crate::privilege::NETNS)?;
    }
    let progress = args.progress || std::io::stderr().is_terminal();
    Ok(Plan {
        scenario,
        mission_id,
        out,
        config_path,
        bin_dir,
        progress,
        faults,
        cpu_controller,
        flood: args.flood,
        mcap: !args.no_mcap,
        netns: args.netns,
        zenoh_connect: args.zenoh_connect.clone(),
        only,
        zenoh_listen: args.zenoh_listen.clone(),
        diverge,
    })
}

/// The live nodes of `mission` not of process `except` (role and pid).
fn alive_nodes(mission: &str, except: Option<i32>) -> Vec<String> {
    bus::liveness::list_nodes(mission)
        .map(|nodes| {
            nodes
                .into_iter()
                .filter(|n| n.state == bus::NodeLiveness::Alive)
                .filter(|n| except.is_none() || n.pid != except)
                .map(|n| {
                    let role = n.role.map(|r| r.node_name()).unwrap_or_else(|| "?".into());
                    match n.pid {
                        Some(p) => format!("{role} (pid {p})"),
                        None => role,
                    }
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The Zenoh endpoints of a mission's processes: worldsim and every agent
/// listen on an endpoint of their own — a loopback port on this host, or
/// their address in their network namespace with `--netns` — and each
/// agent connects to worldsim and to every agent of a lower id, so the
/// peers form a full mesh without multicast scouting and no other mission
/// can reach them. Empty on iceoryx2.
struct Links {
    /// worldsim's endpoint, then agent 0's, 1's, …
    endpoints: Vec<String>,
    /// `--zenoh-connect`: outside endpoints every process connects to.
    outside: Vec<String>,
    /// `--only` with `--zenoh-listen`: every process started here listens
    /// there (the mission's other hosts connect to it).
    listen: Vec<String>,
    /// `--netns`: the namespaces, deleted when the links go.
    netns: Option<crate::netns::Netns>,
}

impl Links {
    fn new(plan: &Plan) -> Result<Self> {
        if plan.transport() != config::Transport::Zenoh {
            return Ok(Self {
                endpoints: Vec::new(),
                outside: Vec::new(),
                listen: Vec::new(),
                netns: None,
            });
        }
        let n = plan.scenario.mission.uavs;
        if plan.only.is_some() {
            return Ok(Self {
                endpoints: Vec::new(),
                outside: plan.zenoh_connect.clone(),
                listen: plan.zenoh_listen.clone(),
                netns: None,
            });
        }
        if plan.netns {
            let ns = crate::netns::Netns::create(&plan.mission_id, n)?;
            let endpoints = std::iter::once(None)
                .chain((0..n as u32).map(Some))
                .map(|id| ns.endpoint(id))
                .collect();
            return Ok(Self {
                endpoints,
                outside: Vec::new(),
                listen: Vec::new(),
                netns: Some(ns),
            });
        }
        Ok(Self {
            endpoints: free_loopback_ports(n + 1)?
                .into_iter()
                .map(|p| format!("tcp/127.0.0.1:{p}"))
                .collect(),
            outside: plan.zenoh_connect.clone(),
            listen: Vec::new(),
            netns: None,
        })
    }

    /// The program and arguments that start worldsim (`None`) or agent
    /// `id`: as given, or under `ip netns exec <namespace>` (which execs
    /// the program, so the child's pid is the program's).
    fn command(
        &self,
        id: Option<u32>,
        program: PathBuf,
        args: Vec<String>,
    ) -> (PathBuf, Vec<String>) {
        match &self.netns {
            None => (program, args),
            Some(ns) => {
                let mut a = vec![
                    "netns".to_string(),
                    "exec".to_string(),
                    ns.namespace(id),
                    program.display().to_string(),
                ];
                a.extend(args);
                (PathBuf::from("ip"), a)
            }
        }
    }

    /// The endpoint of worldsim (`None`) or of agent `id`.
    fn of(&self, id: Option<u32>) -> Option<&String> {
        self.endpoints.get(id.map_or(0, |i| i as usize + 1))
    }

    /// What worldsim (`None`: nothing) or agent `id` connects to:
    /// worldsim's endpoint and those of the agents below `id`.
    fn connects(&self, id: Option<u32>) -> Vec<String> {
        match id {
            Some(i) => self
                .endpoints
                .iter()
                .take(i as usize + 1)
                .cloned()
                .collect(),
            None => Vec::new(),
        }
    }

    /// `--zenoh-listen …` and `--zenoh-connect …` of one process.
    fn args(&self, id: Option<u32>) -> Vec<String> {
        let mut a = Vec::new();
        for e in self.of(id).into_iter().chain(&self.listen) {
            a.extend(["--zenoh-listen".to_string(), e.clone()]);
        }
        for e in self.connects(id).into_iter().chain(self.outside.clone()) {
            a.extend(["--zenoh-connect".to_string(), e]);
        }
        a
    }

    /// Bus options of the flood: it connects to every process.
    fn flood_options(&self, plan: &Plan) -> bus::BusOptions {
        let c = &plan.scenario.comms;
        bus::BusOptions {
            transport: c.transport,
            settings: bus::ServiceSettings::for_agents(plan.scenario.mission.uavs),
            zenoh: bus::ZenohOptions {
                config_file: c.zenoh_config.clone(),
                listen: Vec::new(),
                connect: self.endpoints.clone(),
                scouting: c.zenoh_scouting,
            },
        }
    }
}

/// `n` TCP ports free on 127.0.0.1 right now (all bound at once, so they
/// differ, then released for the children to listen on).
pub(crate) fn free_loopback_ports(n: usize) -> Result<Vec<u16>> {
    let listeners = (0..n)
        .map(|_| std::net::TcpListener::bind("127.0.0.1:0"))
        .collect::<std::io::Result<Vec<_>>>()
        .context("reserving loopback ports for Zenoh")?;
    listeners
        .iter()
        .map(|l| Ok(l.local_addr()?.port()))
        .collect::<std::io::Result<Vec<_>>>()
        .context("reading the reserved ports")
}

fn timestamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    format!("{secs}")
}

fn common_args(plan: &Plan) -> Vec<String> {
    vec![
        "--config".to_string(),
        plan.config_path.display().to_string(),
        "--mission-id".to_string(),
        plan.mission_id.clone(),
    ]
}

/// Spawns and supervises; returns the outcome and what was recorded, or
/// `None` when the mission id is in use by a live mission (exit 2).
async fn fly(plan: &Plan) -> Result<Option<(Outcome, Flight)>> {
    let n = plan.scenario.mission.uavs;
    let (tx, mut rx) = mpsc::unbounded_channel();
    let mut children = Children::new(tx);
    let (world_tx, mut world_rx) = mpsc::unbounded_channel();
    children.world_channel(world_tx);
    let mut flight = Flight::new(n);
    // Missions are isolated by id: refuse while another one of this id is
    // alive, clean its files when it is dead. A part of a mission spread
    // over hosts (`--only`) shares its id with the launchers of the other
    // parts, which may run on this host too (network namespaces).
    let own = if plan.only.is_some() {
        None
    } else {
        match own_node(plan)? {
            Some(node) => Some(node),
            None => return Ok(None),
        }
    };
    let world_step = Arc::new(AtomicU64::new(0));
    let links = Links::new(plan)?;
    let mut world_args = common_args(plan);
    world_args.extend(["--out".to_string(), plan.out.display().to_string()]);
    world_args.extend(links.args(None));
    let (program, world_args) = links.command(None, plan.bin_dir.join("worldsim"), world_args);
    if Only::runs_world(plan.only.as_ref()) {
        children.spawn(
            Role::World,
            &program,
            &world_args,
            &plan.out.join("logs/worldsim.log"),
        )?;
    }
    for id in Only::agents(plan.only.as_ref(), n) {
        let id = id as usize;
        let mut a = common_args(plan);
        a.extend(["--id".to_string(), id.to_string()]);
        if plan.diverge.contains(&(id as u32)) {
            a.push("--diverge-at-merge".to_string());
        }
        a.extend(links.args(Some(id as u32)));
        let (program, a) = links.command(Some(id as u32), plan.bin_dir.join("agent"), a);
        children.spawn(
            Role::Agent(id as u32),
            &program,
            &a,
            &plan.out.join(format!("logs/agent-{id}.log")),
        )?;
    }
    // After the children: over Zenoh the flood connects to their endpoints.
    let flood = plan.flood.map(|rate| {
        Flood::start(
            &plan.mission_id,
            rate,
            world_step.clone(),
            links.flood_options(plan),
        )
    });
    let outcome = if Only::runs_world(plan.only.as_ref()) {
        supervise(
            plan,
            &mut children,
            (&mut world_rx, &mut rx),
            &mut flight,
            &world_step,
        )
        .await
    } else {
        supervise_agents(&mut children, &mut rx, &mut flight).await
    };
    flight.end();
    if matches!(outcome, Ok(Outcome::SimulatorLost)) {
        // Every agent must notice on its own (within peer_timeout_ms).
        let limit =
            Duration::from_millis(3 * plan.scenario.comms.peer_timeout_ms) + Duration::from_secs(2);
        if !children
            .wait_exit(|r| matches!(r, Role::Agent(_)), limit)
            .await
        {
            eprintln!(
                "launcher: agents still running {} s after the simulator was lost",
                limit.as_secs()
            );
        }
    }
    children.stop_all(GRACE).await;
    if let Some(f) = flood {
        flight.injected = f.stop();
    }
    drop(own);
    // Drain what the children printed while stopping (worldsim's `done`).
    while let Ok(msg) = world_rx.try_recv().or_else(|_| rx.try_recv()) {
        if let ChildMsg::Line(role, line) = msg {
            absorb(role, &line, &mut flight);
        }
    }
    if let Err(e) = bus::liveness::remove_mission_files(&plan.mission_id) {
        eprintln!(
            "launcher: removing the shared memory of {}: {e}",
            plan.mission_id
        );
    }
    if plan.progress {
        eprintln!();
    }
    Ok(Some((outcome?, flight)))
}

/// The launcher's own iceoryx2 node of the mission, which marks the id as
/// taken on this host; `None` (exit 2) when a live mission has the id.
fn own_node(plan: &Plan) -> Result<Option<bus::port::MissionNode>> {
    let n = plan.scenario.mission.uavs;
    let in_use = |nodes: Vec<String>| {
        if !nodes.is_empty() {
            eprintln!(
                "launcher: mission id '{}' is in use by a running mission: {}",
                plan.mission_id,
                nodes.join(", ")
            );
        }
        !nodes.is_empty()
    };
    if in_use(alive_nodes(&plan.mission_id, None)) {
        return Ok(None);
    }
    if let Err(e) = bus::liveness::cleanup_stale(&plan.mission_id) {
        eprintln!(
            "launcher: cleaning stale resources of {}: {e}",
            plan.mission_id
        );
    }
    // The launcher's own node marks the id as taken from now on.
    let own = bus::port::MissionNode::open(
        &plan.mission_id,
        bus::Role::Launcher,
        bus::port::ServiceSettings::for_agents(n),
    )?;
    // Two launchers started at once: both see the other's node now.
    if in_use(alive_nodes(
        &plan.mission_id,
        Some(std::process::id() as i32),
    )) {
        return Ok(None);
    }
    Ok(Some(own))
}

/// What the applied faults leave to undo: stopped children to continue
/// and CPU limits to lift, each at its wall deadline (or never); the
/// limits left are lifted when this is dropped, on every exit path.
#[derive(Default)]
struct Undo {
    resume: Vec<(Role, Instant)>,
    limits: Vec<(crate::throttle::CpuLimit, Role, Option<Instant>)>,
}

impl Undo {
    /// Continues and lifts what is due.
    fn due(&mut self, children: &Children) {
        let now = Instant::now();
        self.resume.retain(|(role, at)| {
            if now < *at {
                return true;
            }
            if children.signal(*role, libc::SIGCONT) {
                eprintln!("\nlauncher: fault: continue {role}");
            }
            false
        });
        let (due, keep): (Vec<_>, Vec<_>) = std::mem::take(&mut self.limits)
            .into_iter()
            .partition(|(_, _, at)| at.is_some_and(|at| now >= at));
        self.limits = keep;
        for (limit, role, _) in due {
            match limit.lift() {
                Ok(()) => eprintln!("\nlauncher: fault: full speed for {role}"),
                Err(e) => eprintln!("\nlauncher: fault: lifting the limit of {role}: {e:#}"),
            }
        }
    }
}

/// Applies the faults due after world step `step` (simulated time `t`);
/// what is to be undone later goes to `undo`.
#[allow(clippy::too_many_arguments)]
fn inject(
    plan: &Plan,
    applied: &mut [bool],
    step: u64,
    t: f64,
    children: &Children,
    flight: &mut Flight,
    undo: &mut Undo,
) {
    for (fault, done) in plan.faults.iter().zip(applied.iter_mut()) {
        if *done || !fault.due(step, t) {
            continue;
        }
        *done = true;
        let role = match fault.target {
            Target::Agent(i) => Role::Agent(i),
            Target::Worldsim => Role::World,
        };
        let action = match fault.action {
            Action::Kill | Action::Stop(_) => {
                let (sig, action) = match fault.action {
                    Action::Kill => (libc::SIGKILL, "kill"),
                    _ => (libc::SIGSTOP, "stop"),
                };
                if !children.signal(role, sig) {
                    eprintln!("\nlauncher: fault {}: {role} is not running", fault.spec);
                    continue;
                }
                if let Action::Stop(Some(d)) = fault.action {
                    undo.resume.push((role, Instant::now() + d));
                }
                action
            }
            Action::Throttle(share, lift) => {
                let (Some(pid), Some(ctl)) = (children.pid(role), plan.cpu_controller.as_ref())
                else {
                    eprintln!("\nlauncher: fault {}: {role} is not running", fault.spec);
                    continue;
                };
                let name = format!("fc-{}-{}", plan.mission_id, role);
                match crate::throttle::CpuLimit::apply(ctl, &name, pid, share) {
                    Ok(limit) => undo
                        .limits
                        .push((limit, role, lift.map(|d| Instant::now() + d))),
                    Err(e) => {
                        eprintln!("\nlauncher: fault {}: {e:#}", fault.spec);
                        continue;
                    }
                }
                "throttle"
            }
        };
        eprintln!(
            "\nlauncher: fault {}: {action} {role} after step {step} (t = {t:.2} s)",
            fault.spec
        );
        let agent = match fault.target {
            Target::Agent(i) => Some(i),
            Target::Worldsim => None,
        };
        flight.fault(
            FaultRecord {
                spec: fault.spec.clone(),
                action: action.into(),
                step,
                t,
            },
            agent,
        );
    }
}

fn absorb(role: Role, line: &str, flight: &mut Flight) {
    match role {
        Role::World => match serde_json::from_str::<WorldEvent>(line) {
            Ok(e) => flight.world(e),
            Err(_) => eprintln!("worldsim: {line}"),
        },
        Role::Agent(_) => match serde_json::from_str::<AgentEvent>(line) {
            Ok(e) => flight.agent(e),
            Err(_) => eprintln!("{role}: {line}"),
        },
    }
}

/// Resolves at the first SIGINT (Ctrl-C), SIGTERM or SIGHUP: each ends
/// the mission the same way ("Interrupted"), children terminated and
/// reaped, namespaces deleted. (With Ctrl-C alone, a `kill` of the
/// launcher or a closed terminal left worldsim and every agent flying.)
/// A handler that cannot be installed never resolves.
async fn interrupted() {
    use tokio::signal::unix::{SignalKind, signal};
    let wait = |kind: SignalKind| async move {
        match signal(kind) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    tokio::select! {
        _ = wait(SignalKind::interrupt()) => {}
        _ = wait(SignalKind::terminate()) => {}
        _ = wait(SignalKind::hangup()) => {}
    }
}

/// `--only A..B`: the agents started here fly until they all exited
/// (their simulator, on another host, ends the mission; the goal test is
/// its launcher's). How each left is in `flight.exits`.
async fn supervise_agents(
    children: &mut Children,
    rx: &mut mpsc::UnboundedReceiver<ChildMsg>,
    flight: &mut Flight,
) -> Result<Outcome> {
    let mut tick = tokio::time::interval(Duration::from_millis(50));
    let ctrl_c = interrupted();
    tokio::pin!(ctrl_c);
    loop {
        let event = tokio::select! {
            biased;
            _ = &mut ctrl_c => return Ok(Outcome::Interrupted),
            _ = tick.tick() => None,
            m = rx.recv() => Some(m),
        };
        match event {
            None => {
                for (role, status) in children.reap_exited() {
                    eprintln!("launcher: {role} exited ({status})");
                }
                if children.running() == 0 {
                    // (`fly` reads their last lines.)
                    return Ok(Outcome::AllAgentsLost);
                }
            }
            Some(None) => return Ok(Outcome::AllAgentsLost),
            Some(Some(ChildMsg::Closed(_))) => {}
            Some(Some(ChildMsg::Line(role, line))) => absorb(role, &line, flight),
        }
    }
}

async fn supervise(
    plan: &Plan,
    children: &mut Children,
    (world_rx, rx): (
        &mut mpsc::UnboundedReceiver<ChildMsg>,
        &mut mpsc::UnboundedReceiver<ChildMsg>,
    ),
    flight: &mut Flight,
    world_step: &AtomicU64,
) -> Result<Outcome> {
    let s = &plan.scenario;
    let mut applied = vec![false; plan.faults.len()];
    let mut undo = Undo::default();
    let goal = s.mission.goal;
    let started = Instant::now();
    let timeout = Duration::from_secs_f64(s.run.timeout_s);
    let mut progress = crate::progress::Progress::default();
    let mut last_heard = Instant::now();
    let mut silence = FIRST_SILENCE;
    let mut pace = consensus::Pace::new(s.comms.pace_factor);
    let mut tick = tokio::time::interval(Duration::from_millis(50));
    let ctrl_c = interrupted();
    tokio::pin!(ctrl_c);
    loop {
        // Simulator lines first (step-timed faults must not wait behind a
        // backlog of agent lines), then the tick (reaping), then agents.
        let event = tokio::select! {
            biased;
            _ = &mut ctrl_c => return Ok(Outcome::Interrupted),
            m = world_rx.recv() => Some(m),
            _ = tick.tick() => None,
            m = rx.recv() => Some(m),
        };
        match event {
            None => {
                undo.due(children);
                for (role, status) in children.reap_exited() {
                    match role {
                        Role::World => {
                            eprintln!("launcher: worldsim exited ({status})");
                            return Ok(Outcome::SimulatorLost);
                        }
                        Role::Agent(id) => {
                            eprintln!("launcher: agent {id} exited ({status})");
                            flight.lost(id);
                            if flight.lost_count() == s.mission.uavs
                                || flight.gone_count() == s.mission.uavs
                            {
                                return Ok(Outcome::AllAgentsLost);
                            }
                        }
                    }
                }
                if started.elapsed() > timeout {
                    return Ok(Outcome::Timeout);
                }
                if last_heard.elapsed() > silence {
                    eprintln!("launcher: no simulator step for {} s", silence.as_secs());
                    return Ok(Outcome::Deadlock);
                }
            }
            Some(msg) => {
                let (role, line) = match msg {
                    None | Some(ChildMsg::Closed(Role::World)) => {
                        return Ok(Outcome::SimulatorLost);
                    }
                    Some(ChildMsg::Closed(_)) => continue,
                    Some(ChildMsg::Line(role, line)) => (role, line),
                };
                absorb(role, &line, flight);
                if role != Role::World {
                    continue;
                }
                let Some((step, t, _)) = flight.last_world_step() else {
                    continue;
                };
                world_step.store(step, Ordering::Relaxed);
                inject(plan, &mut applied, step, t, children, flight, &mut undo);
                let Some((step, _t, positions)) = flight.last_world_step() else {
                    continue;
                };
                if step > 0 {
                    pace.record(last_heard.elapsed());
                    silence = pace.scale(SILENCE);
                }
                last_heard = Instant::now();
                if flight.collisions() > 0 {
                    return Ok(Outcome::Collision);
                }
                let centre = flight.live_centre(positions);
                let dist = ((centre[0] - goal[0]).powi(2)
                    + (centre[1] - goal[1]).powi(2)
                    + (centre[2] - goal[2]).powi(2))
                .sqrt();
                if plan.progress {
                    eprint!(
                        "\rstep {step:4} | distance to goal {dist:6.2} m | groups {} | lost {}   ",
                        flight.groups_now(),
                        flight.lost_count()
                    );
                }
                if dist <= s.mission.goal_tolerance {
                    return Ok(Outcome::ReachedGoal);
                }
                if progress.observe(step, dist, flight.guide_remaining()) {
                    return Ok(Outcome::Deadlock);
                }
                if step + 1 >= s.mission.max_steps as u64 {
                    return Ok(Outcome::Timeout);
                }
            }
        }
    }
}
