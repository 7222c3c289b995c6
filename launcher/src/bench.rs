//! `launcher bench consensus` and `launcher bench plan` (BENCHMARKS.md).
//!
//! `bench consensus` starts N real `agent bench consensus` processes per N
//! (no worldsim) on a hexagonal lattice of spacing 1 m; each runs full
//! consensus steps (Alg. 3.1 max-merge of the n × 360 cost matrix, then
//! Alg. 3.4 hyperplane union with 20–60 rows per agent) over the iceoryx2
//! swarm bus (delta flooding, the default), over Unix datagram sockets
//! (delta) and over sockets with full-matrix flooding (the thesis's). A
//! two-process ping-pong of the same envelope gives the one-hop floor.
//! Every run has its own mission id; every child is terminated and reaped,
//! and the mission's iceoryx2 files and socket directory are removed, on
//! every exit path (Ctrl-C included).
//!
//! `bench plan` runs `agent bench plan` once per N and prints the per-agent
//! planning time per step by stage beside the thesis's figures.

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use serde_json::{Value, json};
use std::io::{BufRead, BufReader};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitCode, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The thesis's planning time per step (6 UAVs, MATLAB, centralized):
/// mean and max (ms), §4 / DESIGN §9.
pub const THESIS_MEAN_MS: f64 = 268.4;
/// See [`THESIS_MEAN_MS`].
pub const THESIS_MAX_MS: f64 = 476.5;

/// `launcher bench …`.
#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchCommand,
}

#[derive(Subcommand, Debug, Clone)]
pub enum BenchCommand {
    /// Consensus rounds over iceoryx2 vs Unix sockets vs the one-hop floor.
    Consensus(ConsensusArgs),
    /// Per-agent planning time per step on forest scans, by stage.
    Plan(PlanArgs),
}

#[derive(Args, Debug, Clone)]
pub struct ConsensusArgs {
    /// Swarm sizes N.
    #[arg(long, value_delimiter = ',', default_value = "6,12,24,48,96")]
    pub agents: Vec<u32>,
    /// Measured consensus steps per N and transport (each step: one
    /// Alg. 3.1 and one Alg. 3.4 exchange of d rounds).
    #[arg(long, default_value_t = 50)]
    pub rounds: u64,
    /// Communication radius (m) on the 1 m hexagonal lattice: ≥ the
    /// lattice's extent gives d = 1; 1.05 gives six neighbours, d ≥ 3.
    #[arg(long, default_value_t = 100.0)]
    pub r_com: f64,
    /// Write the results as JSON (one object per N) to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Obstacle bins per cost row (of 360).
    #[arg(long, default_value_t = 60)]
    pub bins: usize,
    /// Round trips of the ping-pong.
    #[arg(long, default_value_t = 2000)]
    pub pings: usize,
    /// Round timeout of the agents (ms): a round waits for the slowest
    /// neighbour, which at large N may still be merging the previous
    /// exchange.
    #[arg(long, default_value_t = 10_000)]
    pub round_timeout_ms: u64,
    /// Directory holding the `agent` binary (default: the launcher's).
    #[arg(long, env = "FORMATION_BIN_DIR")]
    pub bin_dir: Option<PathBuf>,
    /// `zenoh`: also run the steps over Zenoh (one loopback endpoint per
    /// agent, a full mesh), beside iceoryx2 and the sockets in the same
    /// processes; needs a build with the zenoh feature. `iceoryx2` (the
    /// default): iceoryx2 and sockets only.
    #[arg(long, value_name = "iceoryx2|zenoh", default_value = "iceoryx2")]
    pub transport: String,
}

#[derive(Args, Debug, Clone)]
pub struct PlanArgs {
    /// Swarm sizes N.
    #[arg(long, value_delimiter = ',', default_value = "6,24,96")]
    pub agents: Vec<u32>,
    /// Planning steps per N.
    #[arg(long, default_value_t = 30)]
    pub steps: u64,
    /// Write the results as JSON (one object per N) to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Directory holding the `agent` binary (default: the launcher's).
    #[arg(long, env = "FORMATION_BIN_DIR")]
    pub bin_dir: Option<PathBuf>,
}

/// Runs `launcher bench …`.
pub fn run(args: BenchArgs) -> Result<ExitCode> {
    bus::signals::install().context("installing the signal handlers")?;
    match args.what {
        BenchCommand::Consensus(a) => consensus(&a),
        BenchCommand::Plan(a) => plan(&a),
    }
}

fn agent_binary(bin_dir: &Option<PathBuf>) -> Result<PathBuf> {
    let dir = match bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()?
            .parent()
            .context("launcher has no directory")?
            .to_path_buf(),
    };
    let agent = dir.join("agent");
    if !agent.is_file() {
        bail!(
            "{} not found (build it: cargo build --release -p agent)",
            agent.display()
        );
    }
    Ok(agent)
}

/// A unique mission id for one bench run.
fn mission_id(what: &str, n: u32) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!("bench-{what}-{n}-{}-{nanos:x}", std::process::id())
}

/// Child processes of one bench mission. Dropping the group terminates
/// (SIGTERM, then SIGKILL after 5 s) and reaps every child, then removes
/// the mission's iceoryx2 files and socket directory.
struct Group {
    mission: String,
    children: Vec<(u32, Child)>,
    stdins: Vec<ChildStdin>,
    rx: mpsc::Receiver<(u32, String)>,
    tx: mpsc::Sender<(u32, String)>,
    logs: PathBuf,
}

impl Group {
    fn new(mission: &str) -> Result<Self> {
        let logs = std::env::temp_dir().join(format!("formation-{mission}"));
        std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
        let (tx, rx) = mpsc::channel();
        Ok(Self {
            mission: mission.to_string(),
            children: Vec::new(),
            stdins: Vec::new(),
            rx,
            tx,
            logs,
        })
    }

    fn spawn(&mut self, id: u32, program: &Path, args: &[String]) -> Result<()> {
        let log = self.logs.join(format!("agent-{id}.log"));
        let mut child = Command::new(program)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&log)?)
            .spawn()
            .with_context(|| format!("starting {}", program.display()))?;
        let stdout = child.stdout.take().context("child stdout")?;
        if let Some(stdin) = child.stdin.take() {
            self.stdins.push(stdin);
        }
        let tx = self.tx.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { return };
                if tx.send((id, line)).is_err() {
                    return;
                }
            }
        });
        self.children.push((id, child));
        Ok(())
    }

    /// One JSON line from each of `count` children, or an error when one
    /// exits early, Ctrl-C arrives, or `limit` passes.
    fn collect(&mut self, count: usize, limit: Duration) -> Result<Vec<Value>> {
        let mut out: Vec<Option<Value>> = vec![None; self.children.len()];
        let mut exited: Vec<Option<Instant>> = vec![None; self.children.len()];
        let deadline = Instant::now() + limit;
        while out.iter().filter(|v| v.is_some()).count() < count {
            if bus::signals::stop_requested() {
                bail!("interrupted");
            }
            if Instant::now() > deadline {
                bail!(
                    "no result within {limit:?} (logs in {})",
                    self.logs.display()
                );
            }
            match self.rx.recv_timeout(Duration::from_millis(100)) {
                Ok((id, line)) => {
                    let v: Value = serde_json::from_str(&line)
                        .with_context(|| format!("agent {id} printed {line:?}"))?;
                    if let Some(slot) = self.children.iter().position(|(i, _)| *i == id) {
                        out[slot] = Some(v);
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => bail!("children gone"),
            }
            for (k, (id, child)) in self.children.iter_mut().enumerate() {
                if out[k].is_some() {
                    continue;
                }
                if exited[k].is_none() && matches!(child.try_wait(), Ok(Some(_))) {
                    exited[k] = Some(Instant::now());
                }
                // Its last line may still be in the pipe: give it a second.
                if exited[k].is_some_and(|t| t.elapsed() > Duration::from_secs(1)) {
                    let log = self.logs.join(format!("agent-{id}.log"));
                    let tail = std::fs::read_to_string(&log).unwrap_or_default();
                    bail!("agent {id} exited without a result: {}", tail.trim());
                }
            }
        }
        Ok(out.into_iter().flatten().collect())
    }

    /// Closes the children's stdin (they exit) and waits for them.
    fn finish(&mut self, grace: Duration) {
        self.stdins.clear();
        let deadline = Instant::now() + grace;
        for (_, child) in &mut self.children {
            while Instant::now() < deadline {
                if let Ok(Some(_)) = child.try_wait() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    }
}

impl Drop for Group {
    fn drop(&mut self) {
        self.stdins.clear();
        for (_, child) in &mut self.children {
            terminate(child);
        }
        let deadline = Instant::now() + Duration::from_secs(5);
        for (_, child) in &mut self.children {
            loop {
                match child.try_wait() {
                    Ok(Some(_)) => break,
                    Ok(None) if Instant::now() < deadline => {
                        std::thread::sleep(Duration::from_millis(10))
                    }
                    _ => {
                        let _ = child.kill();
                        let _ = child.wait();
                        break;
                    }
                }
            }
        }
        if let Err(e) = bus::remove_mission_files(&self.mission) {
            eprintln!("launcher bench: cleaning {}: {e}", self.mission);
        }
        let _ = bus::socket::remove_socket_dir(&self.mission);
        let _ = std::fs::remove_dir_all(&self.logs);
    }
}

/// Sends SIGTERM to `child` unless it has been reaped; true when sent.
/// `collect` and `finish` reap a child that exits (`try_wait`), and a
/// reaped child's pid is free for the system to give to another process,
/// so it must not be signalled. `try_wait` tells: it returns the status
/// std kept from the reaping, or `Ok(None)` for a child that has not been
/// reaped (running, or a zombie whose pid is still ours).
fn terminate(child: &mut Child) -> bool {
    match child.try_wait() {
        // SAFETY: kill(2) has no memory effects; the pid is this child's,
        // not reaped (just checked, and only this `Child` reaps it).
        Ok(None) => unsafe { libc::kill(child.id() as i32, libc::SIGTERM) == 0 },
        _ => false,
    }
}

/// Nearest-rank quantiles of `v` (µs or ms): median, p99, max.
fn quantiles(v: &[f64]) -> Value {
    if v.is_empty() {
        return json!({"median": null, "p99": null, "max": null});
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let q = |f: f64| s[(((s.len() as f64) * f).ceil() as usize).clamp(1, s.len()) - 1];
    json!({"median": q(0.5), "p99": q(0.99), "max": s[s.len() - 1]})
}

fn num(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or(f64::NAN)
}

/// Values of array field `key` of run `run` over every agent.
fn gather(agents: &[Value], run: usize, key: &str) -> Vec<f64> {
    agents
        .iter()
        .flat_map(|a| {
            a["runs"][run][key]
                .as_array()
                .cloned()
                .unwrap_or_default()
                .into_iter()
                .filter_map(|x| x.as_f64())
        })
        .collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Apparent and allocated bytes of the mission's iceoryx2 files.
fn shm_size(mission: &str) -> (u64, u64) {
    let files = bus::mission_files(mission).unwrap_or_default();
    let mut apparent = 0;
    let mut allocated = 0;
    let mut stack = files;
    while let Some(p) = stack.pop() {
        let Ok(m) = std::fs::symlink_metadata(&p) else {
            continue;
        };
        if m.is_dir() {
            if let Ok(rd) = std::fs::read_dir(&p) {
                stack.extend(rd.flatten().map(|e| e.path()));
            }
        } else {
            apparent += m.len();
            allocated += m.blocks() * 512;
        }
    }
    (apparent, allocated)
}

fn ping(agent: &Path, a: &ConsensusArgs) -> Result<Value> {
    let mission = mission_id("ping", 2);
    let mut g = Group::new(&mission)?;
    for id in 0..2u32 {
        let args: Vec<String> = [
            "bench",
            "pingpong",
            "--id",
            &id.to_string(),
            "--mission-id",
            &mission,
            "--iters",
            &a.pings.to_string(),
            "--bins",
            &a.bins.to_string(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        g.spawn(id, agent, &args)?;
    }
    let v = g.collect(1, Duration::from_secs(300))?;
    g.finish(Duration::from_secs(5));
    v.into_iter().next().context("no ping result")
}

fn consensus(a: &ConsensusArgs) -> Result<ExitCode> {
    let agent = agent_binary(&a.bin_dir)?;
    for &n in &a.agents {
        if !(1..=bus::port::MAX_AGENTS as u32).contains(&n) {
            bail!("--agents {n}: 1 ..= {}", bus::port::MAX_AGENTS);
        }
    }
    eprintln!("ping-pong ({} round trips per transport)…", a.pings);
    let p = ping(&agent, a)?;
    let half = |k: &str| -> Vec<f64> {
        p[k].as_array()
            .map(|v| {
                v.iter()
                    .filter_map(|x| x.as_f64())
                    .map(|x| x / 2000.0)
                    .collect()
            })
            .unwrap_or_default()
    };
    let (hop_iox, hop_sock) = (half("iceoryx2_rtt_ns"), half("socket_rtt_ns"));
    let hop_iox_q = quantiles(&hop_iox);
    let hop_sock_q = quantiles(&hop_sock);
    let hop = hop_iox_q["median"].as_f64().unwrap_or(f64::NAN);
    let payload = p["payload_bytes"].as_u64().unwrap_or(0);
    eprintln!(
        "one hop ({payload} B envelope): iceoryx2 {hop:.1} µs, socket {:.1} µs (median)",
        hop_sock_q["median"].as_f64().unwrap_or(f64::NAN)
    );
    let mut results = Vec::new();
    let mut failed = None;
    for &n in &a.agents {
        match consensus_n(&agent, a, n, hop, &hop_sock_q) {
            Ok(r) => {
                print_row(&r);
                results.push(r);
                if let Some(path) = &a.json {
                    std::fs::write(path, serde_json::to_string_pretty(&results)?)
                        .with_context(|| format!("writing {}", path.display()))?;
                }
            }
            Err(e) => {
                failed = Some(e.context(format!("N = {n}")));
                break;
            }
        }
    }
    print_table(&results, payload, hop, &hop_sock_q);
    if let Some(path) = &a.json {
        eprintln!("wrote {}", path.display());
    }
    if let Some(e) = failed {
        return Err(e);
    }
    let ok = results
        .iter()
        .all(|r| r["agree"].as_bool() == Some(true) && r["lost_steps"].as_u64() == Some(0));
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        eprintln!("some runs lost rounds or disagreed (see lost_steps / agree)");
        ExitCode::from(1)
    })
}

/// One N: spawns the agents, collects their lines, measures the shared
/// memory while they are alive, lets them exit and cleans up.
fn consensus_n(
    agent: &Path,
    a: &ConsensusArgs,
    n: u32,
    hop: f64,
    hop_sock: &Value,
) -> Result<Value> {
    let mission = mission_id("cons", n);
    eprintln!("N = {n}: {n} agents, mission {mission}…");
    let mut g = Group::new(&mission)?;
    let zenoh: Vec<String> = match a.transport.as_str() {
        "iceoryx2" => Vec::new(),
        "zenoh" => crate::mission::free_loopback_ports(n as usize)?
            .into_iter()
            .map(|p| format!("tcp/127.0.0.1:{p}"))
            .collect(),
        t => bail!("--transport {t}: iceoryx2 or zenoh"),
    };
    for id in 0..n {
        let mut args: Vec<String> = vec![
            "bench".into(),
            "consensus".into(),
            "--id".into(),
            id.to_string(),
            "--agents".into(),
            n.to_string(),
            "--mission-id".into(),
            mission.clone(),
            "--steps".into(),
            a.rounds.to_string(),
            "--r-com".into(),
            a.r_com.to_string(),
            "--bins".into(),
            a.bins.to_string(),
            "--round-timeout-ms".into(),
            a.round_timeout_ms.to_string(),
        ];
        if let Some(listen) = zenoh.get(id as usize) {
            args.extend(["--zenoh-listen".into(), listen.clone()]);
            for lower in &zenoh[..id as usize] {
                args.extend(["--zenoh-connect".into(), lower.clone()]);
            }
        }
        g.spawn(id, agent, &args)?;
    }
    let agents = g.collect(n as usize, Duration::from_secs(7200))?;
    let (shm, shm_alloc) = shm_size(&mission);
    g.finish(Duration::from_secs(10));
    drop(g);
    Ok(summarize(
        n, &agents, hop, hop_sock, shm, shm_alloc, a.rounds,
    ))
}

/// One JSON object per N (the fields the issue names first).
fn summarize(
    n: u32,
    agents: &[Value],
    hop: f64,
    hop_sock: &Value,
    shm: u64,
    shm_alloc: u64,
    steps: u64,
) -> Value {
    let (iox, sock, full) = (0, 1, 2);
    let round = quantiles(&gather(agents, iox, "round_us"));
    let sround = quantiles(&gather(agents, sock, "round_us"));
    let fround = quantiles(&gather(agents, full, "round_us"));
    let step = quantiles(&gather(agents, iox, "step_us"));
    let sstep = quantiles(&gather(agents, sock, "step_us"));
    let fstep = quantiles(&gather(agents, full, "step_us"));
    let bytes = mean(&gather(agents, iox, "bytes"));
    let bytes_full = mean(&gather(agents, full, "bytes"));
    let run_num = |run: usize, k: &str| -> Vec<f64> {
        agents
            .iter()
            .map(|a| a["runs"][run][k].as_f64().unwrap_or(f64::NAN))
            .collect()
    };
    let cpu = |run: usize| mean(&run_num(run, "cpu_us")) / steps.max(1) as f64;
    // Runs 5-6: over Zenoh (`--transport zenoh`).
    let zenoh = agents
        .first()
        .and_then(|a| a["runs"].as_array())
        .is_some_and(|r| r.len() > 5);
    let runs = if zenoh { 7 } else { 5 };
    let lost: f64 = (0..runs)
        .map(|r| run_num(r, "lost_steps").iter().sum::<f64>())
        .sum();
    let full_runs: &[usize] = if zenoh { &[0, 1, 2, 5] } else { &[0, 1, 2] };
    let digests: std::collections::BTreeSet<String> = agents
        .iter()
        .flat_map(|a| {
            full_runs
                .iter()
                .map(|&r| a["runs"][r]["digest"].as_str().unwrap_or("?").to_string())
        })
        .collect();
    let rss: Vec<f64> = agents.iter().map(|a| num(a, "rss_kib")).collect();
    let d = agents
        .iter()
        .map(|a| a["diameter"].as_u64().unwrap_or(0))
        .max()
        .unwrap_or(0);
    let rounds_per_step = agents
        .first()
        .and_then(|a| a["runs"][0]["rounds_per_step"].as_u64())
        .unwrap_or(0);
    let med = |q: &Value| q["median"].as_f64().unwrap_or(f64::NAN);
    let zround = quantiles(&gather(agents, 5, "round_us"));
    let zenoh_fields = zenoh.then(|| {
        json!({
            "round_us": zround,
            "latency_us": quantiles(&gather(agents, 5, "latency_us")),
            "step_us": quantiles(&gather(agents, 5, "step_us")),
            "alg31_only_round_us": quantiles(&gather(agents, 6, "round_us")),
            "cpu_us_per_agent_step": cpu(5),
            "over_iceoryx2_round": med(&zround) / med(&round),
        })
    });
    json!({
        "agents": n,
        "diameter": d,
        "rounds_per_step": rounds_per_step,
        "round_us": round,
        "step_us": step,
        "bytes_per_agent_step": bytes,
        "socket_round_us": sround,
        "hop_us": {"median": hop},
        // Beyond the fields:
        "socket_step_us": sstep,
        "socket_hop_us": {"median": hop_sock["median"]},
        "socket_over_iceoryx2_round": med(&sround) / med(&round),
        "round_over_hop": med(&round) / hop,
        "full_round_us": fround,
        // From each round's last send to its completion (one host, one
        // clock): the round without waiting for a late neighbour.
        "latency_us": quantiles(&gather(agents, iox, "latency_us")),
        "socket_latency_us": quantiles(&gather(agents, sock, "latency_us")),
        "alg31_only_latency_us": quantiles(&gather(agents, 3, "latency_us")),
        "costs_round_us": quantiles(&gather(agents, iox, "costs_round_us")),
        "region_round_us": quantiles(&gather(agents, iox, "region_round_us")),
        "socket_costs_round_us": quantiles(&gather(agents, sock, "costs_round_us")),
        "alg31_only_round_us": quantiles(&gather(agents, 3, "round_us")),
        "alg31_only_socket_round_us": quantiles(&gather(agents, 4, "round_us")),
        "alg31_only_step_us": quantiles(&gather(agents, 3, "step_us")),
        "alg31_only_socket_step_us": quantiles(&gather(agents, 4, "step_us")),
        "alg31_only_cpu_us_per_agent_step": cpu(3),
        "full_step_us": fstep,
        "bytes_per_agent_step_full": bytes_full,
        "cpu_us_per_agent_step": cpu(iox),
        "socket_cpu_us_per_agent_step": cpu(sock),
        "lost_steps": lost as u64,
        "agree": digests.len() == 1,
        "shm_bytes": shm,
        "shm_allocated_bytes": shm_alloc,
        "rss_kib_max": rss.iter().copied().fold(0.0, f64::max),
        "rss_kib_median": quantiles(&rss)["median"],
        "swarm_buffer": agents.first().map(|a| a["swarm_buffer"].clone()),
        "zenoh": zenoh_fields,
    })
}

fn print_row(r: &Value) {
    let q = |k: &str, f: &str| r[k][f].as_f64().unwrap_or(f64::NAN);
    eprintln!(
        "  N = {}: d = {}, round {:.0}/{:.0}/{:.0} µs (iceoryx2; latency {:.0} µs median) vs {:.0} µs median (socket), step {:.0} µs, {:.0} B/agent/step (full {:.0}), lost {}, agree {}",
        r["agents"],
        r["diameter"],
        q("round_us", "median"),
        q("round_us", "p99"),
        q("round_us", "max"),
        q("latency_us", "median"),
        q("socket_round_us", "median"),
        q("step_us", "median"),
        num(r, "bytes_per_agent_step"),
        num(r, "bytes_per_agent_step_full"),
        r["lost_steps"],
        r["agree"],
    );
    let z = &r["zenoh"];
    if !z.is_null() {
        let zq = |k: &str, f: &str| z[k][f].as_f64().unwrap_or(f64::NAN);
        eprintln!(
            "  N = {}: Zenoh round {:.0}/{:.0}/{:.0} µs (latency {:.0} µs median), {:.1} × iceoryx2, step {:.0} µs, Alg. 3.1 only {:.0} µs",
            r["agents"],
            zq("round_us", "median"),
            zq("round_us", "p99"),
            zq("round_us", "max"),
            zq("latency_us", "median"),
            z["over_iceoryx2_round"].as_f64().unwrap_or(f64::NAN),
            zq("step_us", "median"),
            zq("alg31_only_round_us", "median"),
        );
    }
}

fn print_table(rs: &[Value], payload: u64, hop: f64, hop_sock: &Value) {
    let q = |r: &Value, k: &str, f: &str| r[k][f].as_f64().unwrap_or(f64::NAN);
    println!(
        "one hop ({payload} B): iceoryx2 {hop:.1} µs, socket {:.1} µs (median of half round trips)",
        hop_sock["median"].as_f64().unwrap_or(f64::NAN)
    );
    println!(
        "| N | d | rounds/step | round µs median / p99 / max (iceoryx2) | socket round µs median | socket ÷ iceoryx2 | round ÷ hop | Alg. 3.1 round µs median iceoryx2 / socket | Alg. 3.4 round µs median | step µs median / p99 (iceoryx2) | socket step µs median | B/agent/step delta | full | CPU µs/agent/step | shm MiB (alloc) | peak RSS MiB | lost |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rs {
        println!(
            "| {} | {} | {} | {:.0} / {:.0} / {:.0} | {:.0} | {:.2} | {:.1} | {:.0} / {:.0} | {:.0} | {:.0} / {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.1} ({:.1}) | {:.1} | {} |",
            r["agents"],
            r["diameter"],
            r["rounds_per_step"],
            q(r, "round_us", "median"),
            q(r, "round_us", "p99"),
            q(r, "round_us", "max"),
            q(r, "socket_round_us", "median"),
            num(r, "socket_over_iceoryx2_round"),
            num(r, "round_over_hop"),
            q(r, "costs_round_us", "median"),
            q(r, "socket_costs_round_us", "median"),
            q(r, "region_round_us", "median"),
            q(r, "step_us", "median"),
            q(r, "step_us", "p99"),
            q(r, "socket_step_us", "median"),
            num(r, "bytes_per_agent_step"),
            num(r, "bytes_per_agent_step_full"),
            num(r, "cpu_us_per_agent_step"),
            num(r, "shm_bytes") / 1048576.0,
            num(r, "shm_allocated_bytes") / 1048576.0,
            num(r, "rss_kib_max") / 1024.0,
            r["lost_steps"],
        );
    }
    println!();
    println!("Alg. 3.1 only (max-merge of n × 360 costs, no union): the transport's share");
    println!(
        "| N | d | round µs median / p99 / max iceoryx2 | socket | socket ÷ iceoryx2 | round ÷ hop | step µs median iceoryx2 / socket | CPU µs/agent/step |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for r in rs {
        let iox = q(r, "alg31_only_round_us", "median");
        let sock = q(r, "alg31_only_socket_round_us", "median");
        println!(
            "| {} | {} | {:.0} / {:.0} / {:.0} | {:.0} / {:.0} / {:.0} | {:.2} | {:.1} | {:.0} / {:.0} | {:.0} |",
            r["agents"],
            r["diameter"],
            iox,
            q(r, "alg31_only_round_us", "p99"),
            q(r, "alg31_only_round_us", "max"),
            sock,
            q(r, "alg31_only_socket_round_us", "p99"),
            q(r, "alg31_only_socket_round_us", "max"),
            sock / iox,
            iox / hop,
            q(r, "alg31_only_step_us", "median"),
            q(r, "alg31_only_socket_step_us", "median"),
            num(r, "alg31_only_cpu_us_per_agent_step"),
        );
    }
}

fn plan(a: &PlanArgs) -> Result<ExitCode> {
    let agent = agent_binary(&a.bin_dir)?;
    let mut results = Vec::new();
    println!(
        "| N | costs ms median / p99 | IRIS ms median / p99 | SQP ms median / p99 | LBAP ms median / p99 | total ms median / p99 / max | mean | thesis mean ÷ ours | thesis max ÷ ours |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for &n in &a.agents {
        let mission = mission_id("plan", n);
        let mut g = Group::new(&mission)?;
        let args: Vec<String> = [
            "bench",
            "plan",
            "--agents",
            &n.to_string(),
            "--steps",
            &a.steps.to_string(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        g.spawn(0, &agent, &args)?;
        let mut v = g
            .collect(1, Duration::from_secs(3600))?
            .into_iter()
            .next()
            .context("no plan result")?;
        g.finish(Duration::from_secs(5));
        let q = |k: &str, f: &str| v[k][f].as_f64().unwrap_or(f64::NAN);
        let mean_ratio = THESIS_MEAN_MS / q("total_ms", "mean");
        let max_ratio = THESIS_MAX_MS / q("total_ms", "max");
        println!(
            "| {n} | {:.2} / {:.2} | {:.2} / {:.2} | {:.2} / {:.2} | {:.3} / {:.3} | {:.2} / {:.2} / {:.2} | {:.2} | {:.0}× | {:.0}× |",
            q("costs_ms", "median"),
            q("costs_ms", "p99"),
            q("iris_ms", "median"),
            q("iris_ms", "p99"),
            q("sqp_ms", "median"),
            q("sqp_ms", "p99"),
            q("lbap_ms", "median"),
            q("lbap_ms", "p99"),
            q("total_ms", "median"),
            q("total_ms", "p99"),
            q("total_ms", "max"),
            q("total_ms", "mean"),
            mean_ratio,
            max_ratio,
        );
        v["thesis_mean_ms"] = json!(THESIS_MEAN_MS);
        v["thesis_max_ms"] = json!(THESIS_MAX_MS);
        v["thesis_mean_over_ours"] = json!(mean_ratio);
        v["thesis_max_over_ours"] = json!(max_ratio);
        results.push(v);
    }
    if let Some(path) = &a.json {
        std::fs::write(path, serde_json::to_string_pretty(&results)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_quantiles() {
        let v: Vec<f64> = (1..=200).map(f64::from).collect();
        let q = quantiles(&v);
        // Nearest rank: median = the 100th value, p99 = the 198th.
        assert_eq!(q["median"], json!(100.0));
        assert_eq!(q["p99"], json!(198.0));
        assert_eq!(q["max"], json!(200.0));
        assert_eq!(quantiles(&[7.0])["p99"], json!(7.0));
        assert!(quantiles(&[])["median"].is_null());
    }

    #[test]
    fn terminate_signals_a_running_child_and_not_a_reaped_one() {
        use std::os::unix::process::ExitStatusExt;
        let mut running = Command::new("sleep").arg("30").spawn().unwrap();
        assert!(terminate(&mut running));
        assert_eq!(running.wait().unwrap().signal(), Some(libc::SIGTERM));
        // Reaped by wait(): its pid may be another process's by now.
        assert!(!terminate(&mut running));
        let mut exited = Command::new("true").spawn().unwrap();
        assert!(exited.wait().unwrap().success());
        assert!(!terminate(&mut exited));
    }
}
