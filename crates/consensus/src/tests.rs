//! Multi-agent tests of the protocols over the in-process links: agents run
//! on threads over a [`Hub`], or one agent runs against a scripted link.
//! Expected values are built independently of the code under test.

use std::collections::{BTreeMap, BTreeSet};
use std::time::Duration;

use crate::testing::{Adversary, AdversaryPlan, Hub, ScriptLink};
use crate::wire::{CostRow, Envelope, PROTOCOL_VERSION, Payload, Phase, envelope_len_bound};
use crate::{
    DigestFlood, Dissemination, ExchangeReport, Header, HyperplaneUnion, Inbox, Link, LinkError,
    MaxMerge, Membership, Protocol, Reject, RoundCtx, RowCap, TickClock, run_exchange,
};

const MISSION: u64 = 0xfeed;
const STEP: u64 = 7;
const M: usize = 8;
/// A row cap the tests' groups never reach.
const CAP: RowCap = RowCap {
    max_rows: 1000,
    reference: [0.0; 3],
};

/// Agent `i`'s own cost row: one obstacle bin `i` with cost `1 + i`, and
/// bin 7 blocked (`+∞`, eq. 3-4 with `d_θ < d_s`).
fn own_row(i: u32, pos: [f64; 3]) -> CostRow {
    CostRow {
        robot: i,
        position: pos,
        bins: vec![(i as u16, 1.0 + i as f64), (7, f64::INFINITY)],
    }
}

/// Agents on the x axis 1 m apart; with `r_com = 1.5` only consecutive
/// agents are neighbours, so `d = n − 1`.
fn line(n: u32) -> Vec<(u32, [f64; 3])> {
    (0..n).map(|i| (i, [i as f64, 0.0, 0.0])).collect()
}

fn header(me: u32, pos: [f64; 3], phase: Phase) -> Header {
    Header {
        mission: MISSION,
        step: STEP,
        phase,
        me,
        group: 0,
        position: pos,
    }
}

/// Runs one exchange per agent on its own thread. `make` builds each
/// agent's machine; `rounds` overrides `d` when given.
fn run_group<L, P, F>(
    members: &[(u32, [f64; 3])],
    r_com: f64,
    phase: Phase,
    rounds: Option<u32>,
    timeout: Duration,
    links: Vec<L>,
    make: F,
) -> BTreeMap<u32, (P, ExchangeReport)>
where
    L: Link + Send,
    P: Protocol + Send,
    F: Fn(u32, [f64; 3]) -> P + Sync,
{
    let membership = Membership::new(members.iter().copied());
    std::thread::scope(|s| {
        let handles: Vec<_> = members
            .iter()
            .zip(links)
            .map(|(&(id, pos), mut link)| {
                let (membership, make) = (&membership, &make);
                s.spawn(move || {
                    let clock = TickClock::new(1);
                    let mut ctx =
                        RoundCtx::new(header(id, pos, phase), membership, r_com, timeout, &clock)
                            .unwrap();
                    if let Some(r) = rounds {
                        ctx.rounds = r;
                    }
                    let mut machine = make(id, pos);
                    let mut inbox = Inbox::default();
                    let report = run_exchange(&mut link, &ctx, &mut machine, &mut inbox).unwrap();
                    (id, (machine, report))
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

fn ids(members: &[(u32, [f64; 3])]) -> Vec<u32> {
    members.iter().map(|m| m.0).collect()
}

fn max_merge(
    members: &[(u32, [f64; 3])],
    mode: Dissemination,
) -> impl Fn(u32, [f64; 3]) -> MaxMerge + Sync {
    let all = ids(members);
    move |id, pos| MaxMerge::new(own_row(id, pos), M, all.clone(), mode).unwrap()
}

/// True when every counted reason is one of `allowed`.
fn only(rejected: &BTreeMap<Reject, u64>, allowed: &[Reject]) -> bool {
    rejected.keys().all(|k| allowed.contains(k))
}

const LONG: Duration = Duration::from_secs(20);

#[test]
fn alg_3_1_line_of_5_every_agent_holds_every_row_after_d_rounds() {
    let members = line(5);
    assert_eq!(
        Membership::new(members.clone()).graph(1.5).diameter(),
        Some(4)
    );
    let expected: BTreeMap<u32, CostRow> =
        members.iter().map(|&(i, p)| (i, own_row(i, p))).collect();
    let mut matrices = Vec::new();
    for mode in [Dissemination::Full, Dissemination::Delta] {
        let links = Hub::endpoints(&ids(&members), usize::MAX);
        let out = run_group(
            &members,
            1.5,
            Phase::Costs,
            None,
            LONG,
            links,
            max_merge(&members, mode),
        );
        for (id, (m, report)) in &out {
            assert_eq!(m.rows(), &expected, "agent {id}, {mode:?}");
            assert_eq!(report.rounds, 4);
            assert_eq!(report.round_us.len(), 4);
            assert!(
                report.missing.is_empty(),
                "agent {id}: {:?}",
                report.missing
            );
            // The hub is a broadcast medium: only non-neighbours are dropped.
            assert!(
                only(&report.rejected, &[Reject::NotNeighbour]),
                "agent {id}: {:?}",
                report.rejected
            );
            // ∞ bins survive the merge.
            assert!(m.rows().values().all(|r| r.bins[1] == (7, f64::INFINITY)));
        }
        matrices.push(
            out.into_iter()
                .map(|(id, (m, r))| (id, (m.into_rows(), r)))
                .collect::<BTreeMap<_, _>>(),
        );
    }
    let (full, delta) = (&matrices[0], &matrices[1]);
    for id in 0..5 {
        assert_eq!(full[&id].0, delta[&id].0);
    }
    // Bytes by the bounds (128 header + 40 per row + 11 per bin; each row
    // has 2 bins → 62), one envelope per round:
    //   end agent 0, Full: rounds carry 1, 2, 3, 4 rows → 4·128 + 10·62 = 1132;
    //                Delta: one new row per round → 4·128 + 4·62 = 760.
    //   middle agent 2, Full: 1, 3, 5, 5 rows → 512 + 14·62 = 1380;
    //                   Delta: 1, 2, 2, 0 rows → 512 + 5·62 = 822.
    assert_eq!(full[&0].1.bytes_sent, 1132);
    assert_eq!(delta[&0].1.bytes_sent, 760);
    assert_eq!(full[&2].1.bytes_sent, 1380);
    assert_eq!(delta[&2].1.bytes_sent, 822);
    for id in 0..5 {
        assert!(delta[&id].1.bytes_sent < full[&id].1.bytes_sent);
    }
}

#[test]
fn alg_3_1_after_d_minus_1_rounds_an_end_agent_misses_the_far_row() {
    let members = line(5);
    for mode in [Dissemination::Full, Dissemination::Delta] {
        let links = Hub::endpoints(&ids(&members), usize::MAX);
        let out = run_group(
            &members,
            1.5,
            Phase::Costs,
            Some(3),
            LONG,
            links,
            max_merge(&members, mode),
        );
        // After k rounds agent i knows exactly the rows of agents within k hops.
        for (id, (m, _)) in &out {
            let known: Vec<u32> = m.rows().keys().copied().collect();
            let within: Vec<u32> = (0..5).filter(|j: &u32| j.abs_diff(*id) <= 3).collect();
            assert_eq!(known, within, "agent {id}, {mode:?}");
        }
        assert_eq!(out[&0].0.missing(), BTreeSet::from([4]));
        assert_eq!(out[&4].0.missing(), BTreeSet::from([0]));
    }
}

/// Counts the largest envelope sent through a link.
struct Recording<L> {
    inner: L,
    largest: usize,
}

impl<L: Link> Link for Recording<L> {
    fn send(&mut self, env: &Envelope) -> Result<(), LinkError> {
        self.largest = self.largest.max(envelope_len_bound(env));
        self.inner.send(env)
    }
    fn recv(&mut self, timeout: Duration) -> Result<Option<Envelope>, LinkError> {
        self.inner.recv(timeout)
    }
    fn max_message_len(&self) -> usize {
        self.inner.max_message_len()
    }
}

#[test]
fn small_messages_are_split_into_parts_with_the_same_result() {
    let members = line(5);
    let expected: BTreeMap<u32, CostRow> =
        members.iter().map(|&(i, p)| (i, own_row(i, p))).collect();
    // Room for the header and a full row of M bins (the least a link must
    // carry, 40 + 8·11 = 128 bytes): two 62-byte rows, not three.
    let max = 128 + 40 + M * 11;
    let links: Vec<_> = Hub::endpoints(&ids(&members), max)
        .into_iter()
        .map(|l| Recording {
            inner: l,
            largest: 0,
        })
        .collect();
    let membership = Membership::new(members.clone());
    let make = max_merge(&members, Dissemination::Full);
    let out: Vec<_> = std::thread::scope(|s| {
        let hs: Vec<_> = members
            .iter()
            .zip(links)
            .map(|(&(id, pos), mut link)| {
                let (membership, make) = (&membership, &make);
                s.spawn(move || {
                    let clock = TickClock::new(1);
                    let ctx =
                        RoundCtx::new(header(id, pos, Phase::Costs), membership, 1.5, LONG, &clock)
                            .unwrap();
                    let mut m = make(id, pos);
                    let r = run_exchange(&mut link, &ctx, &mut m, &mut Inbox::default()).unwrap();
                    (id, m, r, link.largest)
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (id, m, r, largest) in out {
        assert_eq!(m.rows(), &expected, "agent {id}");
        assert!(largest <= max, "agent {id}: {largest} > {max}");
        assert!(
            only(&r.rejected, &[Reject::NotNeighbour]),
            "{:?}",
            r.rejected
        );
        if id == 2 {
            // Full, middle agent: 1, 3, 5, 5 rows → 1 + 2 + 3 + 3 parts.
            assert_eq!(r.envelopes_sent, 9);
        }
    }
}

/// Shared world-bound rows (every agent adds the same six) plus one row of
/// its own: the unit normal at angle `i · 2π/n` in the XY plane, `b = 2`.
fn region_rows(i: u32, n: u32) -> Vec<[f64; 4]> {
    let a = std::f64::consts::TAU * i as f64 / n as f64;
    let mut rows = vec![
        [1.0, 0.0, 0.0, 10.0],
        [-1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 10.0],
        [0.0, -1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 5.0],
        [0.0, 0.0, -1.0, 0.0],
    ];
    rows.push([a.cos(), a.sin(), 0.0, 2.0]);
    rows
}

fn ring(n: u32) -> (Vec<(u32, [f64; 3])>, f64) {
    let members = (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            (i * 10 + 3, [a.cos(), a.sin(), 1.0])
        })
        .collect();
    (
        members,
        2.0 * (std::f64::consts::PI / n as f64).sin() * 1.01,
    )
}

fn expected_union(n: u32) -> Vec<[f64; 4]> {
    let mut all: Vec<[f64; 4]> = region_rows(0, n)[..6].to_vec();
    all.extend((0..n).map(|i| region_rows(i, n)[6]));
    all.sort_by(|p, q| {
        p.iter()
            .zip(q)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap()
    });
    all
}

/// Over the row cap every agent of a ring keeps the same rows, the ones of
/// smallest slack at the shared reference point, although each heard them
/// in another order (the cap's selection is a total order, module docs of
/// `union`).
#[test]
fn alg_3_4_ring_union_over_the_cap_keeps_the_same_nearest_rows_everywhere() {
    let n = 6;
    let (members, r_com) = ring(n);
    let c = [5.0, 5.0, 2.5];
    // Own rows: the six world bounds and one at b = 2 + i/2 (12 in all).
    let own = |i: u32| {
        let mut r = region_rows(i, n);
        r[6][3] += 0.5 * f64::from(i);
        r
    };
    let mut all: Vec<[f64; 4]> = (0..n).flat_map(own).collect();
    all.sort_by(|p, q| p.partial_cmp(q).unwrap());
    all.dedup();
    assert_eq!(all.len(), 12);
    let slack = |r: &[f64; 4]| r[3] - (r[0] * c[0] + r[1] * c[1] + r[2] * c[2]);
    all.sort_by(|p, q| slack(p).partial_cmp(&slack(q)).unwrap());
    // The 9 smallest slacks are distinct from the 10th: no tie decides.
    assert!(slack(&all[8]) < slack(&all[9]));
    let mut expected = all[..9].to_vec();
    expected.sort_by(|p, q| p.partial_cmp(q).unwrap());
    let cap = RowCap {
        max_rows: 9,
        reference: c,
    };
    for mode in [Dissemination::Full, Dissemination::Delta] {
        let links = Hub::endpoints(&ids(&members), usize::MAX);
        let mut out = run_group(
            &members,
            r_com,
            Phase::Region,
            None,
            LONG,
            links,
            |id, _| HyperplaneUnion::new(&own((id - 3) / 10), mode, 1e-9, cap).unwrap(),
        );
        for (id, (u, report)) in &mut out {
            assert_eq!(u.rows(), expected.as_slice(), "agent {id}, {mode:?}");
            assert!(u.dropped() >= 1, "agent {id}, {mode:?}");
            assert_eq!(u.region_rows().len(), 9 + 6);
            assert!(report.missing.is_empty());
        }
    }
}

#[test]
fn alg_3_4_ring_union_is_the_same_canonical_set_everywhere() {
    let n = 6;
    let (members, r_com) = ring(n);
    assert_eq!(
        Membership::new(members.clone()).graph(r_com).diameter(),
        Some(3)
    );
    let expected = expected_union(n);
    assert_eq!(expected.len(), 6 + 6);
    for mode in [Dissemination::Full, Dissemination::Delta] {
        let links = Hub::endpoints(&ids(&members), usize::MAX);
        let mut out = run_group(
            &members,
            r_com,
            Phase::Region,
            None,
            LONG,
            links,
            |id, _| HyperplaneUnion::new(&region_rows((id - 3) / 10, n), mode, 1e-9, CAP).unwrap(),
        );
        for (id, (u, report)) in &mut out {
            assert_eq!(u.rows(), expected.as_slice(), "agent {id}, {mode:?}");
            assert!(report.missing.is_empty());
            assert!(
                only(&report.rejected, &[Reject::NotNeighbour]),
                "{:?}",
                report.rejected
            );
        }
    }
}

/// Two members' own IRIS rows that differ in the last digits (what two
/// UAVs facing the same trunk compute): with the default tolerance every
/// member ends with the same rows bit for bit, both of them kept; with a
/// tolerance that makes them one row, each member keeps the one it had
/// first (its own), and their regions differ.
#[test]
fn alg_3_4_near_duplicates_leave_every_member_the_same_rows() {
    let n = 4;
    let (members, _) = ring(n);
    let base = [
        -0.969_747_294_482_147_4,
        0.0,
        -0.244_111_009_265_365_66,
        -24.234_389_094_793_315,
    ];
    let near = [
        base[0] + 1.6e-11,
        base[1] + 2.5e-16,
        base[2] + 6.4e-11,
        base[3] - 2.5e-10,
    ];
    let own = |id: u32| {
        let mut r = vec![[0.0, 0.0, 1.0, 3.0 + f64::from(id)]];
        r.push(if id == members[0].0 { base } else { near });
        r
    };
    let run = |tol: f64| {
        let links = Hub::endpoints(&ids(&members), usize::MAX);
        run_group(
            &members,
            100.0,
            Phase::Region,
            None,
            LONG,
            links,
            |id, _| HyperplaneUnion::new(&own(id), Dissemination::Delta, tol, CAP).unwrap(),
        )
    };
    let mut out = run(crate::union::DEFAULT_TOL);
    let first = out.values_mut().next().unwrap().0.rows().to_vec();
    assert!(first.contains(&base) && first.contains(&near));
    for (id, (u, report)) in &mut out {
        assert_eq!(u.rows(), first.as_slice(), "agent {id}");
        assert!(report.missing.is_empty());
    }
    let mut out = run(1e-9);
    let kept: Vec<bool> = out
        .values_mut()
        .map(|(u, _)| u.rows().contains(&base))
        .collect();
    assert!(
        kept.contains(&true) && kept.contains(&false),
        "with 1e-9 the members keep different rows: {kept:?}"
    );
}

fn hostile_plan(seed: u64) -> AdversaryPlan {
    AdversaryPlan {
        seed,
        duplicate: 0.3,
        delay: 0.3,
        poll: Duration::from_millis(2),
        ..Default::default()
    }
}

#[test]
fn reordered_duplicated_delayed_deliveries_give_the_same_result() {
    let members = line(5);
    let expected: BTreeMap<u32, CostRow> =
        members.iter().map(|&(i, p)| (i, own_row(i, p))).collect();
    for mode in [Dissemination::Full, Dissemination::Delta] {
        let links: Vec<_> = Hub::endpoints(&ids(&members), usize::MAX)
            .into_iter()
            .enumerate()
            .map(|(k, l)| Adversary::new(l, hostile_plan(k as u64 + 1)))
            .collect();
        let out = run_group(
            &members,
            1.5,
            Phase::Costs,
            None,
            LONG,
            links,
            max_merge(&members, mode),
        );
        for (id, (m, r)) in &out {
            assert_eq!(m.rows(), &expected, "agent {id}, {mode:?}");
            assert!(r.missing.is_empty());
            // Only duplicates may be dropped (and late copies of them).
            let ok = [Reject::Duplicate, Reject::Stale, Reject::NotNeighbour];
            assert!(only(&r.rejected, &ok), "{:?}", r.rejected);
        }
    }
    let n = 6;
    let (members, r_com) = ring(n);
    let links: Vec<_> = Hub::endpoints(&ids(&members), usize::MAX)
        .into_iter()
        .enumerate()
        .map(|(k, l)| Adversary::new(l, hostile_plan(100 + k as u64)))
        .collect();
    let mut out = run_group(
        &members,
        r_com,
        Phase::Region,
        None,
        LONG,
        links,
        |id, _| {
            HyperplaneUnion::new(
                &region_rows((id - 3) / 10, n),
                Dissemination::Delta,
                1e-9,
                CAP,
            )
            .unwrap()
        },
    );
    for (u, _) in out.values_mut() {
        assert_eq!(u.rows(), expected_union(n).as_slice());
    }
}

#[test]
fn silent_neighbour_times_out_and_the_others_still_agree() {
    // Complete graph of 4 (d = 1); agent 3 never speaks.
    let members: Vec<_> = (0..4).map(|i| (i, [i as f64, 0.0, 0.0])).collect();
    let mut links = Hub::endpoints(&ids(&members), usize::MAX);
    let _silent = links.pop();
    let live = &members[..3];
    let all = ids(&members);
    let membership = Membership::new(members.clone());
    let out: BTreeMap<u32, (MaxMerge, ExchangeReport)> = std::thread::scope(|s| {
        let hs: Vec<_> = live
            .iter()
            .zip(links)
            .map(|(&(id, pos), mut link)| {
                let (membership, all) = (&membership, &all);
                s.spawn(move || {
                    let clock = TickClock::new(1);
                    let ctx = RoundCtx::new(
                        header(id, pos, Phase::Costs),
                        membership,
                        100.0,
                        Duration::from_millis(300),
                        &clock,
                    )
                    .unwrap();
                    let mut m =
                        MaxMerge::new(own_row(id, pos), M, all.clone(), Dissemination::Delta)
                            .unwrap();
                    let r = run_exchange(&mut link, &ctx, &mut m, &mut Inbox::default()).unwrap();
                    (id, (m, r))
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let expected: BTreeMap<u32, CostRow> = live.iter().map(|&(i, p)| (i, own_row(i, p))).collect();
    for (id, (m, r)) in &out {
        assert_eq!(r.rounds, 1);
        assert_eq!(r.missing, BTreeSet::from([3]), "agent {id}");
        assert_eq!(m.rows(), &expected);
        assert_eq!(m.missing(), BTreeSet::from([3]));
    }
}

fn env(sender: u32, round: u32, payload: Payload) -> Envelope {
    Envelope {
        version: PROTOCOL_VERSION,
        mission: MISSION,
        step: STEP,
        phase: Phase::Costs,
        round,
        sender,
        group: 0,
        position: [sender as f64, 0.0, 0.0],
        sent_us: 0,
        payload,
    }
}

fn row_at(i: u32) -> CostRow {
    own_row(i, [i as f64, 0.0, 0.0])
}

/// Agent 1 in the middle of the line 0 – 1 – 2 (d = 2) against a script.
fn run_middle(script: Vec<Envelope>, inbox: &mut Inbox) -> (MaxMerge, ExchangeReport, ScriptLink) {
    run_middle_on(script, inbox, &TickClock::new(1))
}

/// [`run_middle`] on `clock`.
fn run_middle_on(
    script: Vec<Envelope>,
    inbox: &mut Inbox,
    clock: &dyn crate::Clock,
) -> (MaxMerge, ExchangeReport, ScriptLink) {
    let members = line(3);
    let membership = Membership::new(members.clone());
    let ctx = RoundCtx::new(
        header(1, [1.0, 0.0, 0.0], Phase::Costs),
        &membership,
        1.5,
        LONG,
        clock,
    )
    .unwrap();
    assert_eq!(ctx.rounds, 2);
    let mut link = ScriptLink::new(script);
    let mut m = MaxMerge::new(row_at(1), M, ids(&members), Dissemination::Delta).unwrap();
    let r = run_exchange(&mut link, &ctx, &mut m, inbox).unwrap();
    (m, r, link)
}

fn genuine() -> [Envelope; 4] {
    [
        env(0, 1, Payload::Costs(vec![row_at(0)])),
        env(2, 1, Payload::Costs(vec![row_at(2)])),
        env(0, 2, Payload::Costs(vec![row_at(1)])),
        env(2, 2, Payload::Costs(vec![row_at(1)])),
    ]
}

#[test]
fn next_round_message_before_this_round_is_kept_and_used() {
    let [a1, b1, a2, b2] = genuine();
    let (m, r, link) = run_middle(vec![a2, b1, b2, a1], &mut Inbox::default());
    let expected: BTreeMap<u32, CostRow> = (0..3).map(|i| (i, row_at(i))).collect();
    assert_eq!(m.rows(), &expected);
    assert!(r.missing.is_empty());
    assert_eq!(r.rejected_total(), 0);
    // Delta: round 1 own row; round 2 the rows of 0 and 2 learned in round 1.
    assert_eq!(link.sent.len(), 2);
    assert_eq!(
        link.sent[1].payload,
        Payload::Costs(vec![row_at(0), row_at(2)])
    );
    assert_eq!(link.sent[1].round, 2);
}

#[test]
fn a_round_awaits_the_neighbours_still_silent() {
    // Agent 1 hears 0 and 2 in each of its two rounds; a duplicate of 0's
    // round 1 and a message of round 2 that comes early do not complete
    // anybody of the round it waits in.
    let [a1, b1, a2, b2] = genuine();
    let (m, r, link) = run_middle(vec![a1.clone(), a1, a2, b1, b2], &mut Inbox::default());
    assert!(r.missing.is_empty());
    assert_eq!(m.rows().len(), 3);
    // Round 1: both silent (2); after a1, only 2 (1), through the
    // duplicate and the early a2; b1 ends it. Round 2: a2 is held, so it
    // begins awaiting 2 alone (1) and b2 ends it.
    assert_eq!(link.awaited, vec![2, 1, 1, 1, 1]);
}

#[test]
fn hostile_payloads_are_dropped_and_counted_result_unchanged() {
    let [a1, b1, a2, b2] = genuine();
    let mut nan = row_at(0);
    nan.bins[0].1 = f64::NAN;
    let mut neg = row_at(2);
    neg.bins[0].1 = -1.0;
    let mut wrong_group = env(0, 1, Payload::Costs(vec![row_at(0)]));
    wrong_group.group = 5;
    let mut nan_pos = env(2, 1, Payload::Costs(vec![row_at(2)]));
    nan_pos.position[1] = f64::NAN;
    let mut inf_row = row_at(0);
    inf_row.position[0] = f64::INFINITY;
    let mut other_mission = env(0, 1, Payload::Costs(vec![row_at(0)]));
    other_mission.mission = 1;
    let mut past_step = env(0, 1, Payload::Costs(vec![row_at(0)]));
    past_step.step = STEP - 1;
    let script = vec![
        env(0, 1, Payload::Costs(vec![nan])), // BadCost
        env(
            2,
            1,
            Payload::Costs(vec![CostRow {
                bins: vec![(8, 1.0)],
                ..row_at(2)
            }]),
        ), // BadBin (m = 8)
        env(
            0,
            1,
            Payload::Costs(vec![
                CostRow {
                    bins: vec![],
                    ..row_at(0)
                };
                1_000_000
            ]),
        ), // TooLong
        env(9, 1, Payload::Costs(vec![row_at(0)])), // NotMember
        wrong_group,                          // WrongGroup
        nan_pos,                              // BadPosition
        env(0, 1, Payload::Costs(vec![inf_row])), // BadPosition
        other_mission,                        // WrongMission
        past_step,                            // Stale
        env(0, 0, Payload::Costs(vec![row_at(0)])), // BadRound
        env(0, 9, Payload::Costs(vec![row_at(0)])), // BadRound
        env(1, 1, Payload::Costs(vec![row_at(1)])), // OwnId
        env(0, 1, Payload::Region(vec![[1.0, 0.0, 0.0, 1.0]])), // WrongPayload
        env(
            2,
            1,
            Payload::Part {
                index: 2,
                count: 2,
                body: Box::new(Payload::Costs(vec![])),
            },
        ), // BadPart
        env(2, 1, Payload::Costs(vec![neg])), // BadCost
        env(0, 1, Payload::Costs(vec![row_at(5)])), // ForeignRow
        a1.clone(),
        a1.clone(), // Duplicate
        b1,
        a1, // Stale (round 2 now)
        a2,
        b2,
    ];
    let (m, r, _) = run_middle(script, &mut Inbox::default());
    let expected: BTreeMap<u32, CostRow> = (0..3).map(|i| (i, row_at(i))).collect();
    assert_eq!(m.rows(), &expected);
    assert!(r.missing.is_empty());
    // Only the envelope of a step already left shows its sender behind
    // (a repeated round of this exchange does not).
    assert_eq!(r.late, BTreeSet::from([0]));
    let want = BTreeMap::from([
        (Reject::WrongMission, 1),
        (Reject::OwnId, 1),
        (Reject::NotMember, 1),
        (Reject::WrongGroup, 1),
        (Reject::Stale, 2),
        (Reject::BadRound, 2),
        (Reject::Duplicate, 1),
        (Reject::BadPart, 1),
        (Reject::WrongPayload, 1),
        (Reject::BadPosition, 2),
        (Reject::BadCost, 2),
        (Reject::BadBin, 1),
        (Reject::TooLong, 1),
        (Reject::ForeignRow, 1),
    ]);
    assert_eq!(r.rejected, want);
}

#[test]
fn non_neighbour_messages_are_ignored() {
    // Agent 0 of the line 0 – 1 – 2 hears agent 2 directly (a radio does
    // not know r_com): ignored, so row 2 arrives only via agent 1 in round 2.
    let members = line(3);
    let membership = Membership::new(members.clone());
    let clock = TickClock::new(1);
    let ctx = RoundCtx::new(
        header(0, [0.0; 3], Phase::Costs),
        &membership,
        1.5,
        LONG,
        &clock,
    )
    .unwrap();
    let script = vec![
        env(2, 1, Payload::Costs(vec![row_at(2)])),
        env(1, 1, Payload::Costs(vec![row_at(1)])),
        env(1, 2, Payload::Costs(vec![])),
    ];
    let mut link = ScriptLink::new(script);
    let mut m = MaxMerge::new(row_at(0), M, ids(&members), Dissemination::Full).unwrap();
    let r = run_exchange(&mut link, &ctx, &mut m, &mut Inbox::default()).unwrap();
    assert_eq!(r.rejected, BTreeMap::from([(Reject::NotNeighbour, 1)]));
    assert_eq!(m.missing(), BTreeSet::from([2]));
}

#[test]
fn inbox_is_bounded_and_keeps_later_steps() {
    let [a1, b1, a2, b2] = genuine();
    let later = |k: u32| {
        let mut e = env(0, 1, Payload::Decision(u64::from(k)));
        e.step = STEP + 1;
        e.phase = Phase::Decision;
        e
    };
    let mut inbox = Inbox::new(2);
    let (m, r, _) = run_middle(
        vec![later(1), later(2), later(3), a1, b1, a2, b2],
        &mut inbox,
    );
    assert_eq!(m.rows().len(), 3);
    assert_eq!(r.rejected, BTreeMap::from([(Reject::InboxFull, 1)]));
    assert_eq!(inbox.len(), 2);
    let kept = inbox.take_phase(STEP + 1, Phase::Decision);
    assert_eq!(
        kept.iter().map(|e| e.payload.clone()).collect::<Vec<_>>(),
        vec![Payload::Decision(1), Payload::Decision(2)]
    );
    assert!(inbox.is_empty());
}

#[test]
fn single_agent_runs_zero_rounds_and_tiny_links_are_refused() {
    let membership = Membership::new([(4, [0.0; 3])]);
    let clock = TickClock::new(1);
    let ctx = RoundCtx::new(
        header(4, [0.0; 3], Phase::Costs),
        &membership,
        1.0,
        LONG,
        &clock,
    )
    .unwrap();
    assert_eq!(ctx.rounds, 0);
    let mut link = ScriptLink::new([]);
    let mut m = MaxMerge::new(row_at(4), M, [4], Dissemination::Delta).unwrap();
    let r = run_exchange(&mut link, &ctx, &mut m, &mut Inbox::default()).unwrap();
    assert_eq!((r.rounds, r.bytes_sent, link.sent.len()), (0, 0, 0));
    // A full row of m = 8 bins needs 128 + 40 + 8·11 = 256 bytes.
    link.max_message_len = 255;
    let e = run_exchange(&mut link, &ctx, &mut m, &mut Inbox::default()).unwrap_err();
    assert!(
        matches!(
            e,
            crate::ConsensusError::MessageTooSmall { needed: 256, .. }
        ),
        "{e}"
    );
    let not_member = Membership::new([(5, [0.0; 3])]);
    assert!(
        RoundCtx::new(
            header(4, [0.0; 3], Phase::Costs),
            &not_member,
            1.0,
            LONG,
            &clock
        )
        .is_err()
    );
}

#[test]
fn digest_flood_names_the_disagreeing_agent_everywhere() {
    let members = line(5);
    let links = Hub::endpoints(&ids(&members), usize::MAX);
    let all = ids(&members);
    let out = run_group(
        &members,
        1.5,
        Phase::Decision,
        None,
        LONG,
        links,
        |id, _| {
            let d = if id == 3 { 0xbad } else { 0x600d };
            DigestFlood::new(id, d, all.clone(), Dissemination::Delta).unwrap()
        },
    );
    for (id, (f, _)) in &out {
        let t = f.tally().unwrap();
        assert_eq!(t.resolved, 0x600d, "agent {id}");
        assert_eq!(t.disagreeing, BTreeSet::from([3]));
        assert!(t.missing.is_empty());
    }
}

/// A tick clock whose wall clock reads the values of `walls` in turn.
struct WallTick {
    tick: TickClock,
    walls: std::sync::Mutex<std::collections::VecDeque<u64>>,
}

impl crate::Clock for WallTick {
    fn now_us(&self) -> u64 {
        self.tick.now_us()
    }
    fn wall_us(&self) -> Option<u64> {
        self.walls.lock().unwrap().pop_front()
    }
}

#[test]
fn round_latency_counts_from_the_latest_send_of_the_round() {
    let [mut a1, mut b1, mut a2, mut b2] = genuine();
    (a1.sent_us, b1.sent_us) = (9_000, 9_400);
    (a2.sent_us, b2.sent_us) = (10_300, 10_250);
    // Wall readings: round 1 stamp, round 1 completion, round 2 stamp,
    // round 2 completion.
    let clock = WallTick {
        tick: TickClock::new(1),
        walls: std::sync::Mutex::new([9_500, 10_000, 10_100, 10_700].into()),
    };
    let (_, r, link) = run_middle_on(vec![b1, a1, a2, b2], &mut Inbox::default(), &clock);
    // Round 1: the own send (9 500) was the latest; round 2: agent 0's
    // (10 300).
    assert_eq!(r.latency_us, vec![500, 400]);
    let stamps: Vec<u64> = link.sent.iter().map(|e| e.sent_us).collect();
    assert_eq!(stamps, vec![9_500, 10_100]);
    // No wall clock here: nothing stamped, nothing measured.
    let [a1, b1, a2, b2] = genuine();
    let (_, r, link) = run_middle(vec![a1, b1, a2, b2], &mut Inbox::default());
    assert!(r.latency_us.is_empty());
    assert!(link.sent.iter().all(|e| e.sent_us == 0));
}

#[test]
fn tick_clock_makes_round_times_deterministic() {
    let [a1, b1, a2, b2] = genuine();
    let (_, r1, _) = run_middle(
        vec![a1.clone(), b1.clone(), a2.clone(), b2.clone()],
        &mut Inbox::default(),
    );
    let (_, r2, _) = run_middle(vec![a1, b1, a2, b2], &mut Inbox::default());
    assert_eq!(r1.round_us, r2.round_us);
    // Per round: the start reading, one reading per receive, one per
    // neighbour completing (the pace's sample), the end reading.
    assert_eq!(r1.round_us, vec![5, 5]);
}

/// One step of the survivors of a 4-agent group whose agent 3 died: the
/// cost exchange of step `k` times out on 3, agent 0 alone proposes to drop
/// it (the others have not seen its deadline yet), the loss flood runs over
/// the members whose rows arrived, and at step `k + 1` every survivor runs
/// with the same 3-member group and no timeout.
#[test]
fn membership_change_is_agreed_at_one_step_boundary() {
    use crate::LossFlood;
    let members: Vec<_> = (0..4).map(|i| (i, [i as f64, 0.0, 0.0])).collect();
    let mut links = Hub::endpoints(&ids(&members), usize::MAX);
    let _dead = links.pop();
    let live = &members[..3];
    let before = Membership::new(members.clone());
    type Out = (BTreeSet<u32>, BTreeSet<u32>, ExchangeReport, BTreeSet<u32>);
    let out: BTreeMap<u32, Out> = std::thread::scope(|s| {
        let hs: Vec<_> = live
            .iter()
            .zip(links)
            .map(|(&(id, pos), mut link)| {
                let before = &before;
                s.spawn(move || {
                    // Real time: the deadlines must pass while peers are blocked.
                    let clock = crate::SystemClock::new();
                    let t = Duration::from_millis(300);
                    let hdr = |phase, step| Header {
                        step,
                        ..header(id, pos, phase)
                    };
                    let mut inbox = Inbox::default();
                    // Step k: costs over the old group.
                    let ctx =
                        RoundCtx::new(hdr(Phase::Costs, STEP), before, 100.0, t, &clock).unwrap();
                    let mut m =
                        MaxMerge::new(own_row(id, pos), M, before.ids(), Dissemination::Delta)
                            .unwrap();
                    let r = run_exchange(&mut link, &ctx, &mut m, &mut inbox).unwrap();
                    let missing = r.missing.clone();
                    // Loss flood over the members whose rows arrived.
                    let present = Membership::from_rows(m.rows());
                    let ctx =
                        RoundCtx::new(hdr(Phase::Membership, STEP), &present, 100.0, t, &clock)
                            .unwrap();
                    let suspects: Vec<u32> = if id == 0 { vec![3] } else { vec![] };
                    let mut lf = LossFlood::new(suspects, before.ids(), Dissemination::Delta);
                    run_exchange(&mut link, &ctx, &mut lf, &mut inbox).unwrap();
                    let lost = lf.lost().clone();
                    // Step k + 1: the new group.
                    let after = before.without(lost.iter().copied());
                    let ctx = RoundCtx::new(hdr(Phase::Costs, STEP + 1), &after, 100.0, t, &clock)
                        .unwrap();
                    let mut m =
                        MaxMerge::new(own_row(id, pos), M, after.ids(), Dissemination::Delta)
                            .unwrap();
                    let r2 = run_exchange(&mut link, &ctx, &mut m, &mut inbox).unwrap();
                    let rows: BTreeSet<u32> = m.rows().keys().copied().collect();
                    (id, (missing, lost, r2, rows))
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(out.len(), 3);
    for (id, (missing, lost, r2, rows)) in &out {
        assert_eq!(missing, &BTreeSet::from([3]), "agent {id}");
        assert_eq!(lost, &BTreeSet::from([3]), "agent {id}");
        assert!(r2.missing.is_empty(), "agent {id}: {:?}", r2.missing);
        assert_eq!(rows, &BTreeSet::from([0, 1, 2]), "agent {id}");
    }
}

/// A member that comes back after being dropped is not heard: its
/// envelopes for the old step are stale, for the new step not a member's.
#[test]
fn dropped_member_that_resumes_is_ignored() {
    let members: Vec<_> = (0..3).map(|i| (i, [i as f64, 0.0, 0.0])).collect();
    let group = Membership::new(members.clone()).without([2]);
    let script = vec![
        // Step STEP − 1 (before it hung): stale.
        Envelope {
            step: STEP - 1,
            ..env(2, 1, Payload::Costs(vec![row_at(2)]))
        },
        // Current step, but no longer a member.
        env(2, 1, Payload::Costs(vec![row_at(2)])),
        env(1, 1, Payload::Costs(vec![row_at(1)])),
    ];
    let mut link = ScriptLink::new(script);
    let clock = TickClock::new(1);
    let ctx = RoundCtx::new(
        header(0, [0.0; 3], Phase::Costs),
        &group,
        100.0,
        Duration::from_millis(50),
        &clock,
    )
    .unwrap();
    let mut m = MaxMerge::new(row_at(0), M, group.ids(), Dissemination::Delta).unwrap();
    let r = run_exchange(&mut link, &ctx, &mut m, &mut Inbox::default()).unwrap();
    assert_eq!(m.rows().keys().copied().collect::<Vec<_>>(), vec![0, 1]);
    assert_eq!(r.rejected.get(&Reject::Stale), Some(&1));
    assert_eq!(r.rejected.get(&Reject::NotMember), Some(&1));
    assert!(r.missing.is_empty());
}

/// With a liveness probe, a silent neighbour reported alive is waited for
/// beyond `round_timeout` (its late message is merged), a dead one is not.
#[test]
fn patience_waits_for_slow_alive_neighbours_only() {
    use std::sync::atomic::{AtomicBool, Ordering};
    let members: Vec<_> = (0..2).map(|i| (i, [i as f64, 0.0, 0.0])).collect();
    let group = Membership::new(members.clone());
    for alive in [true, false] {
        let mut links = Hub::endpoints(&ids(&members), usize::MAX);
        let mut slow = links.pop().unwrap();
        let mut fast = links.pop().unwrap();
        let release = AtomicBool::new(false);
        let (m, r) = std::thread::scope(|s| {
            let release = &release;
            s.spawn(move || {
                // Speaks only after agent 0 has asked the probe once.
                while !release.load(Ordering::SeqCst) {
                    std::thread::yield_now();
                }
                let e = Envelope {
                    sender: 1,
                    position: [1.0, 0.0, 0.0],
                    ..env(1, 1, Payload::Costs(vec![row_at(1)]))
                };
                slow.send(&e).unwrap();
            });
            let probe = |silent: &BTreeSet<u32>| {
                release.store(true, Ordering::SeqCst);
                if alive {
                    silent.clone()
                } else {
                    BTreeSet::new()
                }
            };
            let clock = crate::SystemClock::new();
            let ctx = RoundCtx::new(
                header(0, [0.0; 3], Phase::Costs),
                &group,
                100.0,
                Duration::from_millis(20),
                &clock,
            )
            .unwrap()
            .with_patience(LONG, &probe);
            let mut m = MaxMerge::new(row_at(0), M, group.ids(), Dissemination::Delta).unwrap();
            let r = run_exchange(&mut fast, &ctx, &mut m, &mut Inbox::default()).unwrap();
            (m, r)
        });
        let rows: Vec<u32> = m.rows().keys().copied().collect();
        if alive {
            assert_eq!(rows, vec![0, 1]);
            assert!(r.missing.is_empty());
        } else {
            assert_eq!(rows, vec![0]);
            assert_eq!(r.missing, BTreeSet::from([1]));
        }
    }
}

/// The early check ends a round whose silent neighbours are all gone long
/// before `round_timeout`, asking about exactly the silent ones; when they
/// are not gone the round runs to its timeout as before.
#[test]
fn early_check_ends_the_round_for_dead_neighbours_only() {
    use std::cell::RefCell;
    let members: Vec<_> = (0..3).map(|i| (i, [i as f64 * 0.5, 0.0, 0.0])).collect();
    let group = Membership::new(members.clone());
    for dead in [true, false] {
        let mut links = Hub::endpoints(&ids(&members), usize::MAX);
        let _silent = links.pop().unwrap();
        let mut talker = links.pop().unwrap();
        let mut me = links.pop().unwrap();
        let e = Envelope {
            sender: 1,
            position: [0.5, 0.0, 0.0],
            ..env(1, 1, Payload::Costs(vec![row_at(1)]))
        };
        talker.send(&e).unwrap();
        let asked: RefCell<Vec<BTreeSet<u32>>> = RefCell::new(Vec::new());
        let gone = |silent: &BTreeSet<u32>| {
            asked.borrow_mut().push(silent.clone());
            dead
        };
        let clock = crate::SystemClock::new();
        let timeout = if dead {
            Duration::from_secs(30)
        } else {
            Duration::from_millis(20)
        };
        let ctx = RoundCtx::new(
            header(0, [0.0; 3], Phase::Costs),
            &group,
            100.0,
            timeout,
            &clock,
        )
        .unwrap()
        .with_early_check(Duration::from_millis(1), &gone);
        let mut m = MaxMerge::new(row_at(0), M, group.ids(), Dissemination::Delta).unwrap();
        let r = run_exchange(&mut me, &ctx, &mut m, &mut Inbox::default()).unwrap();
        assert_eq!(m.rows().keys().copied().collect::<Vec<_>>(), vec![0, 1]);
        assert_eq!(r.missing, BTreeSet::from([2]));
        assert_eq!(*asked.borrow(), vec![BTreeSet::from([2])]);
        let took = Duration::from_micros(r.round_us[0]);
        if dead {
            assert!(took < timeout, "{took:?}");
        } else {
            assert!(took >= timeout, "{took:?}");
        }
    }
}

/// Envelopes more than one step ahead are dropped, not held: a flood of
/// them cannot fill the inbox (no genuine peer is two steps ahead).
#[test]
fn far_future_steps_are_dropped_not_held() {
    let mut script: Vec<Envelope> = (2..40)
        .map(|k| Envelope {
            step: STEP + k,
            ..env(0, 1, Payload::Costs(vec![row_at(0)]))
        })
        .collect();
    script.extend(genuine());
    let mut inbox = Inbox::new(4);
    let (m, r, _) = run_middle(script, &mut inbox);
    assert_eq!(r.rejected.get(&Reject::FarFuture), Some(&38));
    assert_eq!(r.rejected.get(&Reject::InboxFull), None);
    assert_eq!(m.rows().len(), 3);
    assert!(inbox.is_empty());
}

/// A link that loses the first `lose` envelopes it is asked to send (a
/// lossy radio, an overrun queue).
struct LoseFirst<L> {
    inner: L,
    lose: usize,
    sent: usize,
}

impl<L: Link> Link for LoseFirst<L> {
    fn send(&mut self, env: &Envelope) -> Result<(), crate::LinkError> {
        self.sent += 1;
        if self.sent <= self.lose {
            return Ok(());
        }
        self.inner.send(env)
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Envelope>, crate::LinkError> {
        self.inner.recv(timeout)
    }

    fn may_lose(&self) -> bool {
        true
    }
}

/// Retransmission (issue 15/16): agent 0's cost row is lost. Agent 0
/// completes the cost exchange (it has agent 1's row) and moves on to the
/// next exchange, where it waits for agent 1, which still waits for the
/// lost row. Its retransmission repeats the previous round too, so both
/// exchanges complete on both agents with nothing missing. Without it,
/// agent 1 would give up on agent 0 after its patience.
#[test]
fn a_lost_message_is_sent_again_with_the_previous_round() {
    let members: Vec<_> = (0..2).map(|i| (i, [i as f64, 0.0, 0.0])).collect();
    let group = Membership::new(members.clone());
    let mut links = Hub::endpoints(&ids(&members), usize::MAX);
    let one = links.pop().unwrap();
    let zero = LoseFirst {
        inner: links.pop().unwrap(),
        lose: 1,
        sent: 0,
    };
    let run = |mut link: Box<dyn Link + Send>, me: u32| {
        let clock = crate::SystemClock::new();
        let alive = |silent: &BTreeSet<u32>| silent.clone();
        let mut inbox = Inbox::default();
        let mut out = Vec::new();
        for phase in [Phase::Costs, Phase::Region] {
            let ctx = RoundCtx::new(
                header(me, [me as f64, 0.0, 0.0], phase),
                &group,
                100.0,
                Duration::from_millis(20),
                &clock,
            )
            .unwrap()
            .with_patience(LONG, &alive);
            let mut m = MaxMerge::new(row_at(me), M, group.ids(), Dissemination::Delta).unwrap();
            let r = run_exchange(&mut link, &ctx, &mut m, &mut inbox).unwrap();
            out.push((m.rows().keys().copied().collect::<Vec<u32>>(), r));
        }
        out
    };
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(|| run(Box::new(zero), 0));
        let b = s.spawn(|| run(Box::new(one), 1));
        (a.join().unwrap(), b.join().unwrap())
    });
    for (rows, r) in a.iter().chain(&b) {
        assert_eq!(rows, &vec![0, 1]);
        assert!(r.missing.is_empty(), "{r:?}");
    }
    // Agent 0 retransmitted while waiting in the second exchange.
    assert!(a[1].1.resent >= 1, "{:?}", a[1].1);
    // Agent 1 received its cost row only then, as a resend.
    assert!(b[0].1.slowest_us >= 20_000, "{:?}", b[0].1);
}

impl Link for Box<dyn Link + Send> {
    fn send(&mut self, env: &Envelope) -> Result<(), crate::LinkError> {
        (**self).send(env)
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Envelope>, crate::LinkError> {
        (**self).recv(timeout)
    }

    fn may_lose(&self) -> bool {
        (**self).may_lose()
    }
}

/// Link faults (issue 15): six agents in two groups over links that lose
/// 15 % of receipts and delay them 2 ± 1 ms run 40 steps of five exchanges
/// each, in a chain (d up to 5) and all-to-all (d = 1). Every exchange completes on
/// every agent with every row: retransmission recovers each loss, also of
/// the last exchange, whose sender has moved on (it repeats its step while
/// it waits, as the agent does while it waits for its simulator). (How
/// many resends that takes depends on how the threads are scheduled, so
/// it is not asserted: under the load of a full test run one exchange
/// waited 2.3 s for a starved neighbour and resent 16 times.)
#[test]
fn lossy_links_complete_every_exchange_by_retransmission() {
    for r_com in [1.5, 100.0] {
        lossy_exchanges(r_com);
    }
}

fn lossy_exchanges(r_com: f64) {
    use std::sync::atomic::{AtomicUsize, Ordering};
    // Two groups, {0, 1, 2} and {3, 4, 5}, that meet only in the
    // swarm-wide Groups flood (the merge test, Alg. 3.3), as after a
    // split: the group that completes it runs its other exchanges without
    // the other group, which may still wait for one of its summaries.
    let all: Vec<_> = (0..6).map(|i| (i, [i as f64, 0.0, 0.0])).collect();
    let swarm = Membership::new(all.clone());
    let groups = [
        Membership::new(all[..3].to_vec()),
        Membership::new(all[3..].to_vec()),
    ];
    let members = all;
    let faults: crate::LinkFaults = "delay=2ms,jitter=1ms,loss=15%,seed=21".parse().unwrap();
    let links = Hub::endpoints(&ids(&members), usize::MAX);
    let finished = AtomicUsize::new(0);
    let phases = [
        Phase::Costs,
        Phase::Groups,
        Phase::Region,
        Phase::Decision,
        Phase::Membership,
    ];
    let run = |link: crate::testing::HubLink, me: u32| {
        let mut link = crate::Impaired::new(link, faults.impairment(me, 0));
        let clock = crate::SystemClock::new();
        let alive = |silent: &BTreeSet<u32>| silent.clone();
        let mut inbox = Inbox::default();
        let mut out = Vec::new();
        for step in 0..40u64 {
            for phase in phases {
                let mut h = header(me, [me as f64, 0.0, 0.0], phase);
                h.step = step;
                let (group, gid) = match phase {
                    Phase::Groups => (&swarm, u32::MAX),
                    _ => (&groups[me as usize / 3], me / 3 * 3),
                };
                h.group = gid;
                let ctx = RoundCtx::new(h, group, r_com, Duration::from_millis(10), &clock)
                    .unwrap()
                    .with_patience(LONG, &alive);
                let mut m =
                    MaxMerge::new(row_at(me), M, group.ids(), Dissemination::Delta).unwrap();
                let r = run_exchange(&mut link, &ctx, &mut m, &mut inbox).unwrap();
                let want: Vec<u32> = group.ids().collect();
                out.push((m.rows().keys().copied().collect::<Vec<u32>>() == want, r));
            }
        }
        finished.fetch_add(1, Ordering::SeqCst);
        // Resend every 10 ms while the others finish, as an agent waiting
        // for its simulator does every round timeout: resending after
        // every receipt made the finished agents answer each other's
        // resends at once, and in one CI run (2 cores, other tests beside)
        // a laggard drowned in 1.3 million stale envelopes past its 20 s
        // patience.
        let every = Duration::from_millis(10);
        let mut last: Option<std::time::Instant> = None;
        while finished.load(Ordering::SeqCst) < 6 {
            if last.is_none_or(|t| t.elapsed() >= every) {
                crate::round::resend_previous(&mut link, &inbox).unwrap();
                last = Some(std::time::Instant::now());
            }
            let left = every.saturating_sub(last.map_or(every, |t| t.elapsed()));
            let _ = link.recv(left.max(Duration::from_millis(1)));
        }
        (out, link.counts().dropped())
    };
    let results: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = links
            .into_iter()
            .zip(0u32..)
            .map(|(l, me)| s.spawn(move || run(l, me)))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (out, dropped) in &results {
        // 15 % of some 400 receipts: the links did lose messages.
        assert!(*dropped > 20, "{dropped}");
        assert_eq!(out.len(), 40 * phases.len());
        for (complete, r) in out {
            assert!(complete, "r_com {r_com}: {r:?}");
            assert!(r.missing.is_empty(), "r_com {r_com}: {r:?}");
        }
    }
}
