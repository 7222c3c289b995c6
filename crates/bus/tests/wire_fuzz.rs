//! Fuzzing the wire decoder (issue 5: hostile bytes on the bus never crash
//! an agent): 100 000 proptest cases of random bytes, and of valid
//! encodings that were truncated, extended, or had bytes overwritten, fed to
//! every decoder the processes use. Decoding must return (a value or an
//! error), never panic, never allocate beyond the wire limit; a value that
//! decodes must re-encode to at most `MAX_ENCODED_LEN` bytes.

use bus::wire::{self, MAX_ENCODED_LEN};
use bus::{CommandMsg, SenseMsg};
use consensus::{CostRow, Envelope, GroupSummary, PROTOCOL_VERSION, Passing, Payload, Phase};
use proptest::prelude::*;

fn sample(k: u8) -> Envelope {
    let payload = match k % 8 {
        0 => Payload::Hello {
            heard: vec![0, 1, 2],
        },
        1 => Payload::Heartbeat,
        2 => Payload::Costs(vec![CostRow {
            robot: 1,
            position: [1.0, 2.0, 3.0],
            bins: vec![(0, 1.5), (7, f64::INFINITY)],
        }]),
        3 => Payload::Region(vec![[1.0, 0.0, 0.0, 2.0], [0.0, -1.0, 0.0, 3.0]]),
        4 => Payload::Decision(0xdead_beef),
        5 => Payload::Groups(GroupSummary {
            group: 0,
            members: vec![0, 1],
            center: [1.0, 1.0, 1.0],
            heading: Some(0.5),
            positions: vec![[0.0; 3], [1.0; 3]],
            sees_other: k.is_multiple_of(2),
            lattice: k.is_multiple_of(3),
            checking: k.is_multiple_of(5),
            passing: Passing {
                left: k.is_multiple_of(7),
                right: k.is_multiple_of(11),
            },
        }),
        6 => Payload::Lost(vec![3, 4]),
        _ => Payload::Part {
            index: 0,
            count: 2,
            body: Box::new(Payload::Digests(vec![(0, 1), (1, 2)])),
        },
    };
    Envelope {
        version: PROTOCOL_VERSION,
        mission: 0x1234_5678_9abc_def0,
        step: 42,
        phase: Phase::Costs,
        round: 1,
        sender: 2,
        group: 0,
        position: [0.5, -0.5, 1.5],
        sent_us: 1_797_290_908_739_524,
        payload,
    }
}

/// Every decoder a process runs on bytes from shared memory.
fn decode_all(bytes: &[u8]) {
    let serde = wire::decode::<Envelope>(bytes);
    if let Ok(e) = &serde {
        assert!(wire::encode(e).is_ok_and(|b| b.len() <= MAX_ENCODED_LEN));
    }
    // The direct envelope reader the links use agrees with serde (compared
    // by bytes: a mutated float may be NaN).
    match (wire::decode_envelope(bytes), serde) {
        (Ok(a), Ok(b)) => assert_eq!(wire::encode(&a).unwrap(), wire::encode(&b).unwrap()),
        (Err(_), Err(_)) => {}
        (a, b) => panic!("decode_envelope {a:?} vs decode {b:?}"),
    }
    let _ = wire::decode_prefix::<u16>(bytes);
    let _ = wire::decode::<SenseMsg>(bytes);
    let _ = wire::decode::<CommandMsg>(bytes);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 100_000, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        decode_all(&bytes);
    }

    #[test]
    fn mutated_envelopes_never_panic(
        k in any::<u8>(),
        cut in any::<usize>(),
        edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..6),
        tail in proptest::collection::vec(any::<u8>(), 0..16),
    ) {
        let mut b = wire::encode(&sample(k)).unwrap();
        for (at, v) in edits {
            let n = b.len();
            b[at % n] = v;
        }
        let keep = cut % (b.len() + 1);
        b.truncate(keep);
        b.extend_from_slice(&tail);
        decode_all(&b);
    }
}

#[test]
fn huge_length_claims_are_errors() {
    // A Region whose vector claims 10⁹ planes (varint u32 marker 252).
    let mut b = wire::encode(&Envelope {
        payload: Payload::Region(vec![]),
        ..sample(3)
    })
    .unwrap();
    b.pop();
    b.push(252);
    b.extend_from_slice(&1_000_000_000u32.to_le_bytes());
    b.extend_from_slice(&[0; 64]);
    assert!(wire::decode::<Envelope>(&b).is_err());
    // u64::MAX claim.
    b.truncate(b.len() - 69);
    b.push(253);
    b.extend_from_slice(&u64::MAX.to_le_bytes());
    assert!(wire::decode::<Envelope>(&b).is_err());
}
