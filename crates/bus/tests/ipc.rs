//! Real iceoryx2 between real processes. The test binary re-executes
//! itself (`current_exe() --exact peer_main`) with `BUS_TEST_PEER` set to
//! run a peer; without it `peer_main` does nothing. Every test uses its
//! own mission id and asserts that no file of it is left behind.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use bus::{
    CommandMsg, CommandPublisher, CommandSubscriber, MissionNode, Motion, NodeLiveness, Role,
    SenseMsg, SensePublisher, SenseSubscriber, ServiceSettings, SwarmLink, cleanup_stale,
    list_nodes, mission_files, mission_hash, remove_mission_files,
};
use consensus::{CostRow, Envelope, PROTOCOL_VERSION, Payload, Phase};

const PEER: &str = "BUS_TEST_PEER";
const LIMIT: Duration = Duration::from_secs(30);
const TICK: Duration = Duration::from_millis(20);

/// Children that are always killed and reaped, even when a test fails.
struct Peers(Vec<Child>);

impl Peers {
    fn spawn(role: &str, mission: &str, ids: std::ops::Range<u32>, n: u32) -> Self {
        Peers(
            ids.map(|id| peer_command(role, mission, id, n).spawn().unwrap())
                .collect(),
        )
    }

    /// Waits for every child and asserts it exited with success.
    fn assert_success(&mut self) {
        for c in &mut self.0 {
            let status = c.wait().unwrap();
            assert!(status.success(), "peer {} failed: {status}", c.id());
        }
    }
}

impl Drop for Peers {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn peer_command(role: &str, mission: &str, id: u32, n: u32) -> Command {
    let mut cmd = Command::new(std::env::current_exe().unwrap());
    cmd.args(["--exact", "peer_main", "--nocapture", "--test-threads", "1"])
        .env(PEER, role)
        .env("BUS_TEST_MISSION", mission)
        .env("BUS_TEST_ID", id.to_string())
        .env("BUS_TEST_N", n.to_string())
        .stdout(Stdio::null());
    cmd
}

/// After every process of the mission is gone only iceoryx2's per-prefix
/// management segment and the doorbells (swarm bus, beacons) may be left; they are
/// removed and nothing else remains.
fn assert_no_leftovers(mission: &str) {
    let left = mission_files(mission).unwrap();
    assert!(
        left.iter().all(|p| {
            let p = p.to_string_lossy();
            p.ends_with(".global_mgmt") || p.contains(".doorbell.")
        }),
        "{left:?}"
    );
    remove_mission_files(mission).unwrap();
    assert_eq!(
        mission_files(mission).unwrap(),
        Vec::<std::path::PathBuf>::new()
    );
}

fn mission(name: &str) -> String {
    format!("{name}-{}", std::process::id())
}

fn settings(n: u32) -> ServiceSettings {
    ServiceSettings::for_agents(n as usize)
}

fn env(
    mission: &str,
    sender: u32,
    step: u64,
    phase: Phase,
    round: u32,
    payload: Payload,
) -> Envelope {
    Envelope {
        version: PROTOCOL_VERSION,
        mission: mission_hash(mission),
        step,
        phase,
        round,
        sender,
        group: 0,
        position: [f64::from(sender), 0.5, 1.5],
        sent_us: 0,
        payload,
    }
}

fn deadline() -> Instant {
    Instant::now() + LIMIT
}

/// A link plus the envelopes that arrived while waiting for something
/// else (a peer that is one phase ahead must not lose its message).
struct Mailbox {
    link: SwarmLink,
    pending: VecDeque<Envelope>,
}

impl Mailbox {
    fn open(mission: &str, me: u32, n: u32) -> Self {
        Mailbox {
            link: SwarmLink::open(mission, me, settings(n)).unwrap(),
            pending: VecDeque::new(),
        }
    }

    fn send(&self, e: &Envelope) {
        self.link.send_envelope(e).unwrap();
    }

    /// The first envelope matching `wanted`, or `None` when the wait of up
    /// to `TICK` brought nothing wanted (others are kept).
    fn take(&mut self, wanted: impl Fn(&Envelope) -> bool) -> Option<Envelope> {
        if let Some(i) = self.pending.iter().position(&wanted) {
            return self.pending.remove(i);
        }
        match self.link.recv_envelope(TICK).unwrap() {
            Some(e) if wanted(&e) => Some(e),
            Some(e) => {
                self.pending.push_back(e);
                None
            }
            None => None,
        }
    }
}

/// Start barrier (DESIGN §6, history 0): everyone repeats `Hello{heard}`
/// until it has heard every peer and every peer reports having heard all.
fn barrier(mb: &mut Mailbox, mission: &str, me: u32, n: u32) {
    let end = deadline();
    let mut heard = BTreeSet::new();
    let mut complete = BTreeSet::new();
    let hello = |heard: &BTreeSet<u32>| {
        env(
            mission,
            me,
            0,
            Phase::Hello,
            0,
            Payload::Hello {
                heard: heard.iter().copied().collect(),
            },
        )
    };
    mb.send(&hello(&heard));
    while heard.len() + 1 < n as usize || complete.len() + 1 < n as usize {
        assert!(
            Instant::now() < end,
            "barrier of agent {me} timed out: heard {heard:?}"
        );
        match mb.take(|e| e.phase == Phase::Hello) {
            Some(Envelope {
                sender,
                sent_us: 0,
                payload: Payload::Hello { heard: theirs },
                ..
            }) => {
                if theirs.len() + 1 == n as usize {
                    complete.insert(sender);
                }
                if heard.insert(sender) {
                    mb.send(&hello(&heard));
                }
            }
            Some(other) => panic!("malformed hello {other:?}"),
            None => mb.send(&hello(&heard)),
        }
    }
    mb.pending.retain(|e| e.phase != Phase::Hello);
}

const FINISHED: u32 = u32::MAX;
const QUIT: u32 = u32::MAX - 1;

/// End handshake: agents 1.. report `FINISHED` to agent 0, which answers
/// `QUIT` once all did, so nobody leaves while a message to it is unread.
fn finish(mb: &mut Mailbox, mission: &str, me: u32, n: u32) {
    let end = deadline();
    let control = |round| {
        env(
            mission,
            me,
            u64::MAX,
            Phase::Heartbeat,
            round,
            Payload::Heartbeat,
        )
    };
    if me == 0 {
        let mut finished = BTreeSet::new();
        while finished.len() + 1 < n as usize {
            assert!(Instant::now() < end, "finish timed out: {finished:?}");
            if let Some(e) = mb.take(|e| e.phase == Phase::Heartbeat && e.round == FINISHED) {
                finished.insert(e.sender);
            }
        }
        mb.send(&control(QUIT));
    } else {
        mb.send(&control(FINISHED));
        while mb
            .take(|e| e.phase == Phase::Heartbeat && e.round == QUIT && e.sender == 0)
            .is_none()
        {
            assert!(Instant::now() < end, "agent {me} never got QUIT");
        }
    }
}

const PINGS: u64 = 50;

/// Agent 0 sends `Decision(k)`, agent 1 answers `Decision(k + 1000)`.
fn pingpong(mission: &str, me: u32) {
    let mut mb = Mailbox::open(mission, me, 2);
    barrier(&mut mb, mission, me, 2);
    let end = deadline();
    let decision = |e: &Envelope| e.phase == Phase::Decision;
    for k in 1..=PINGS {
        if me == 0 {
            mb.send(&env(
                mission,
                0,
                k,
                Phase::Decision,
                1,
                Payload::Decision(k),
            ));
        }
        let got = loop {
            assert!(Instant::now() < end, "agent {me}: nothing for ping {k}");
            if let Some(e) = mb.take(decision) {
                break e;
            }
        };
        assert_eq!(got.sender, 1 - me);
        assert_eq!(got.step, k);
        assert_eq!(got.position, [f64::from(1 - me), 0.5, 1.5]);
        if me == 0 {
            assert_eq!(got.payload, Payload::Decision(k + 1000));
        } else {
            assert_eq!(got.payload, Payload::Decision(k));
            mb.send(&env(
                mission,
                1,
                k,
                Phase::Decision,
                1,
                Payload::Decision(k + 1000),
            ));
        }
    }
    finish(&mut mb, mission, me, 2);
    let r = mb.link.rejected();
    assert_eq!(r.decode + r.mission + r.version + r.oversized, 0);
}

const ROUNDS: u32 = 20;

fn row(sender: u32, round: u32) -> CostRow {
    CostRow {
        robot: sender,
        position: [f64::from(sender), f64::from(round), 0.0],
        bins: vec![(round as u16, f64::from(sender) * 100.0 + f64::from(round))],
    }
}

/// Barrier-style all-to-all rounds: in round r every agent broadcasts its
/// row and waits for the round-r rows of all others (a peer may already be
/// one round ahead: its message waits in the mailbox).
fn all_to_all(mission: &str, me: u32, n: u32) {
    let mut mb = Mailbox::open(mission, me, n);
    barrier(&mut mb, mission, me, n);
    let end = deadline();
    for r in 1..=ROUNDS {
        mb.send(&env(
            mission,
            me,
            1,
            Phase::Costs,
            r,
            Payload::Costs(vec![row(me, r)]),
        ));
        let mut got = BTreeSet::new();
        while got.len() + 1 < n as usize {
            assert!(
                Instant::now() < end,
                "agent {me} stuck in round {r}: {got:?}"
            );
            let Some(e) = mb.take(|e| e.phase == Phase::Costs && e.round == r) else {
                continue;
            };
            assert_eq!(e.payload, Payload::Costs(vec![row(e.sender, r)]));
            assert!(
                got.insert(e.sender),
                "duplicate from {} in round {r}",
                e.sender
            );
        }
    }
    finish(&mut mb, mission, me, n);
    // Only late hellos and other agents' FINISHED may be left unread.
    assert!(
        mb.pending
            .iter()
            .all(|e| matches!(e.phase, Phase::Hello | Phase::Heartbeat)),
        "unexpected {:?}",
        mb.pending
    );
}

const WORLD_STEPS: u64 = 5;
const SCAN_POINTS: usize = 16 * 360;

fn scan_for(step: u64, id: u32) -> Vec<[f32; 3]> {
    (0..SCAN_POINTS)
        .map(|k| {
            let a = k as f32 * 0.001;
            [a + step as f32, -a * id as f32, (k % 16) as f32 + 0.25]
        })
        .collect()
}

fn sense(step: u64, id: u32) -> SenseMsg {
    SenseMsg {
        step,
        tick: (step % 7) as u32,
        t: step as f64 * 0.1,
        id,
        position: [f64::from(id), step as f64, 1.5],
        velocity: [0.1, 0.2, -0.3],
        scan: scan_for(step, id),
    }
}

/// Agent side of the world round trip: answer every sense with a command
/// for its step; leave on the `u64::MAX` step.
fn world_agent(mission: &str, id: u32) {
    let node = MissionNode::open(mission, Role::Agent(id), settings(2)).unwrap();
    let mut sub = SenseSubscriber::open(&node, id).unwrap();
    let cmd = CommandPublisher::open(&node, id).unwrap();
    let end = deadline();
    loop {
        assert!(Instant::now() < end, "agent {id} got no quit");
        let Some(msg) = sub.recv(TICK).unwrap() else {
            continue;
        };
        if msg.step == u64::MAX {
            break;
        }
        assert_eq!(
            msg,
            sense(msg.step, id),
            "scan of step {} differs",
            msg.step
        );
        let p = msg.position;
        cmd.send(&CommandMsg {
            step: msg.step,
            id,
            tick: msg.tick,
            motion: if msg.step % 2 == 0 {
                Motion::Hold
            } else {
                Motion::Position {
                    target: [p[0] + 1.0, p[1], p[2]],
                    velocity: [0.0, 0.5, 0.0],
                }
            },
        })
        .unwrap();
    }
    assert_eq!(sub.rejected(), 0);
}

#[test]
fn peer_main() {
    let Ok(role) = std::env::var(PEER) else {
        return;
    };
    let mission = std::env::var("BUS_TEST_MISSION").unwrap();
    let id: u32 = std::env::var("BUS_TEST_ID").unwrap().parse().unwrap();
    let n: u32 = std::env::var("BUS_TEST_N").unwrap().parse().unwrap();
    match role.as_str() {
        "pingpong" => pingpong(&mission, id),
        "all_to_all" => all_to_all(&mission, id, n),
        "world_agent" => world_agent(&mission, id),
        "idle" => {
            let _link = SwarmLink::open(&mission, id, settings(n)).unwrap();
            println!("BUS_PEER_READY");
            // Block until killed (stdin is a pipe the parent never writes).
            let mut line = String::new();
            let _ = std::io::stdin().read_line(&mut line);
        }
        other => panic!("unknown peer role {other}"),
    }
}

#[test]
fn swarm_round_trip_two_processes() {
    let m = mission("pingpong");
    {
        let mut peers = Peers::spawn("pingpong", &m, 1..2, 2);
        pingpong(&m, 0);
        peers.assert_success();
    }
    assert_no_leftovers(&m);
}

#[test]
fn swarm_all_to_all_four_processes() {
    let m = mission("alltoall");
    {
        let mut peers = Peers::spawn("all_to_all", &m, 1..4, 4);
        all_to_all(&m, 0, 4);
        peers.assert_success();
    }
    assert_no_leftovers(&m);
}

#[test]
fn world_services_round_trip() {
    let m = mission("world");
    {
        let node = MissionNode::open(&m, Role::Worldsim, settings(2)).unwrap();
        let mut cmds = CommandSubscriber::open(&node, &[0, 1]).unwrap();
        let pubs = [
            SensePublisher::open(&node, 0).unwrap(),
            SensePublisher::open(&node, 1).unwrap(),
        ];
        let mut peers = Peers::spawn("world_agent", &m, 0..2, 2);
        let end = deadline();
        for step in 0..WORLD_STEPS {
            let mut answered: BTreeMap<u32, CommandMsg> = BTreeMap::new();
            for p in &pubs {
                p.send(&sense(step, p.id())).unwrap();
            }
            while answered.len() < 2 {
                assert!(Instant::now() < end, "step {step}: commands {answered:?}");
                match cmds.recv(TICK).unwrap() {
                    Some(c) if c.step == step => {
                        answered.insert(c.id, c);
                    }
                    Some(c) => assert!(c.step < step, "command from the future {c:?}"),
                    // Late joiners miss samples (history 0): resend.
                    None => {
                        for p in pubs.iter().filter(|p| !answered.contains_key(&p.id())) {
                            p.send(&sense(step, p.id())).unwrap();
                        }
                    }
                }
            }
            for (id, c) in answered {
                assert_eq!(c.tick, (step % 7) as u32);
                let expected = if step % 2 == 0 {
                    Motion::Hold
                } else {
                    Motion::Position {
                        target: [f64::from(id) + 1.0, step as f64, 1.5],
                        velocity: [0.0, 0.5, 0.0],
                    }
                };
                assert_eq!(c.motion, expected);
            }
        }
        for p in &pubs {
            let mut quit = sense(0, p.id());
            quit.step = u64::MAX;
            p.send(&quit).unwrap();
        }
        peers.assert_success();
        assert_eq!(cmds.rejected(), 0);
    }
    assert_no_leftovers(&m);
}

#[test]
fn killed_peer_is_dead_and_cleaned_up() {
    let m = mission("deadnode");
    {
        let mut child = peer_command("idle", &m, 7, 8)
            .stdout(Stdio::piped())
            .stdin(Stdio::piped())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let mut peers = Peers(vec![child]);
        let ready = BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
            .any(|l| l.contains("BUS_PEER_READY"));
        assert!(ready, "peer exited before it was ready");
        let pid = peers.0[0].id() as i32;

        let nodes = list_nodes(&m).unwrap();
        assert_eq!(nodes.len(), 1, "{nodes:?}");
        assert_eq!(nodes[0].role, Some(Role::Agent(7)));
        assert_eq!(nodes[0].pid, Some(pid));
        assert_eq!(nodes[0].state, NodeLiveness::Alive);
        assert_eq!(cleanup_stale(&m).unwrap().cleaned, 0);
        // Who is alive, as an agent asks: 7 (listed, then by its process
        // the second time); 9 never opened the mission.
        let presence =
            bus::Presence::Iceoryx2(bus::MissionId::new(&m).unwrap(), Default::default());
        let asked = BTreeSet::from([7, 9]);
        assert_eq!(presence.alive_agents(&asked), Some(BTreeSet::from([7])));
        assert_eq!(presence.alive_agents(&asked), Some(BTreeSet::from([7])));
        assert_eq!(
            presence.alive_agents(&BTreeSet::from([7])),
            Some(BTreeSet::from([7]))
        );

        peers.0[0].kill().unwrap(); // SIGKILL
        // Killed, not yet reaped (a zombie): dead by its process.
        let dead = Instant::now() + Duration::from_secs(5);
        while presence.alive_agents(&BTreeSet::from([7])) != Some(BTreeSet::new()) {
            assert!(Instant::now() < dead, "a killed peer still alive");
            std::thread::yield_now();
        }
        peers.0[0].wait().unwrap();
        assert_eq!(presence.alive_agents(&asked), Some(BTreeSet::new()));
        let nodes = list_nodes(&m).unwrap();
        assert_eq!(nodes.len(), 1, "{nodes:?}");
        assert_eq!(nodes[0].state, NodeLiveness::Dead);
        assert_eq!(nodes[0].role, Some(Role::Agent(7)));
        assert!(!mission_files(&m).unwrap().is_empty());

        let report = cleanup_stale(&m).unwrap();
        assert_eq!((report.cleaned, report.failed), (1, 0));
        assert!(list_nodes(&m).unwrap().is_empty());
    }
    assert_no_leftovers(&m);
}

#[test]
fn missions_are_isolated() {
    // Same service names, different missions: nothing crosses over.
    let (a, b) = (mission("iso_a"), mission("iso_b"));
    {
        let mut la = SwarmLink::open(&a, 0, settings(2)).unwrap();
        let lb = SwarmLink::open(&b, 1, settings(2)).unwrap();
        lb.send_envelope(&env(&b, 1, 1, Phase::Decision, 1, Payload::Decision(9)))
            .unwrap();
        assert_eq!(la.recv_envelope(Duration::from_millis(30)).unwrap(), None);
        assert_eq!(la.rejected().total(), 0);
        assert_eq!(list_nodes(&a).unwrap().len(), 1);
    }
    assert_no_leftovers(&a);
    assert_no_leftovers(&b);
}
