//! The one place that turns messages into bytes and back (DESIGN §6: keep
//! the encoding in one module so it can be swapped).
//!
//! Format: bincode 2 through serde with `bincode::config::standard()`
//! (little endian, variable-length integers) and a decode limit of
//! [`MAX_ENCODED_LEN`] bytes. Decoding is total: truncated input, garbage,
//! trailing bytes and length prefixes that claim more than the limit are
//! all a [`DecodeError`], never a panic and never an allocation larger
//! than the limit.
//!
//! [`encode_envelope`] / [`decode_envelope`] write and read the same bytes
//! for swarm [`Envelope`]s without serde for the payloads of every
//! consensus round (`Costs`, `Region`, `Heartbeat` and their `Part`s),
//! which serde's per-element visitor calls made the largest CPU cost of a
//! round after the union (tests compare both paths byte for byte).

use consensus::{CostRow, Envelope, Payload, Phase};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// Largest message the wire format encodes or decodes (bytes, 1 MiB).
/// Transports have their own, smaller per-service limits on top.
pub const MAX_ENCODED_LEN: usize = 1 << 20;

type WireConfig = bincode::config::Configuration<
    bincode::config::LittleEndian,
    bincode::config::Varint,
    bincode::config::Limit<MAX_ENCODED_LEN>,
>;

fn config() -> WireConfig {
    bincode::config::standard().with_limit::<MAX_ENCODED_LEN>()
}

/// Why a value could not be encoded.
#[derive(Debug, thiserror::Error)]
pub enum EncodeError {
    /// The serializer rejected the value (bincode's message).
    #[error("encoding failed: {0}")]
    Encode(String),
    /// The encoding is longer than [`MAX_ENCODED_LEN`].
    #[error("encoded message of {len} bytes exceeds the wire limit of {max} bytes")]
    TooLarge {
        /// Encoded length (bytes).
        len: usize,
        /// [`MAX_ENCODED_LEN`].
        max: usize,
    },
}

/// Why bytes could not be decoded.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// The bytes are not a valid encoding of the type (truncated, garbage,
    /// or a length prefix beyond the limit); bincode's message.
    #[error("decoding failed: {0}")]
    Invalid(String),
    /// A valid value was followed by unread bytes.
    #[error("{trailing} trailing bytes after the message")]
    Trailing {
        /// Unread bytes after the value.
        trailing: usize,
    },
    /// The input is longer than [`MAX_ENCODED_LEN`].
    #[error("input of {len} bytes exceeds the wire limit of {max} bytes")]
    TooLarge {
        /// Input length (bytes).
        len: usize,
        /// [`MAX_ENCODED_LEN`].
        max: usize,
    },
}

/// Encodes `value` (at most [`MAX_ENCODED_LEN`] bytes).
pub fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>, EncodeError> {
    let bytes = bincode::serde::encode_to_vec(value, config())
        .map_err(|e| EncodeError::Encode(e.to_string()))?;
    if bytes.len() > MAX_ENCODED_LEN {
        return Err(EncodeError::TooLarge {
            len: bytes.len(),
            max: MAX_ENCODED_LEN,
        });
    }
    Ok(bytes)
}

/// Decodes exactly one `T` that spans all of `bytes`.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, DecodeError> {
    if bytes.len() > MAX_ENCODED_LEN {
        return Err(DecodeError::TooLarge {
            len: bytes.len(),
            max: MAX_ENCODED_LEN,
        });
    }
    let (value, used) = decode_prefix(bytes)?;
    if used != bytes.len() {
        return Err(DecodeError::Trailing {
            trailing: bytes.len() - used,
        });
    }
    Ok(value)
}

/// Decodes one `T` from the start of `bytes` and returns it with the
/// number of bytes it used (the rest is ignored). Used to peek at a
/// header field (e.g. the protocol version) before the full decode.
pub fn decode_prefix<T: DeserializeOwned>(bytes: &[u8]) -> Result<(T, usize), DecodeError> {
    let bytes = &bytes[..bytes.len().min(MAX_ENCODED_LEN)];
    bincode::serde::decode_from_slice(bytes, config())
        .map_err(|e| DecodeError::Invalid(e.to_string()))
}

// ---------------------------------------------------------------------------
// Envelopes: the same bytes as `encode` / `decode`, hand-written for the
// payloads of every consensus round.

/// Encodes an envelope: byte for byte what [`encode`] produces, written
/// directly (no serde) for the round payloads (`Heartbeat`, `Costs`,
/// `Region` and a `Part` of one of them); other payloads go through
/// [`encode`].
pub fn encode_envelope(env: &Envelope) -> Result<Vec<u8>, EncodeError> {
    let Some(len) = fast_len(&env.payload) else {
        return encode(env);
    };
    let mut out = Vec::with_capacity(len + 64);
    put_varint(&mut out, u64::from(env.version));
    put_varint(&mut out, env.mission);
    put_varint(&mut out, env.step);
    put_varint(&mut out, env.phase as u64);
    put_varint(&mut out, u64::from(env.round));
    put_varint(&mut out, u64::from(env.sender));
    put_varint(&mut out, u64::from(env.group));
    put_f64s(&mut out, &env.position);
    put_varint(&mut out, env.sent_us);
    put_payload(&mut out, &env.payload);
    if out.len() > MAX_ENCODED_LEN {
        return Err(EncodeError::TooLarge {
            len: out.len(),
            max: MAX_ENCODED_LEN,
        });
    }
    Ok(out)
}

/// Decodes one envelope spanning all of `bytes`: the same result as
/// [`decode`]`::<Envelope>` (tested on valid, truncated and mutated
/// encodings), read directly for the round payloads; anything else, and
/// any input the direct reader refuses, is left to [`decode`].
pub fn decode_envelope(bytes: &[u8]) -> Result<Envelope, DecodeError> {
    if bytes.len() <= MAX_ENCODED_LEN {
        let mut r = Reader { b: bytes, at: 0 };
        if let Some(env) = r.envelope()
            && r.at == bytes.len()
        {
            return Ok(env);
        }
    }
    decode(bytes)
}

/// Payload variant indices of [`Payload`] (declaration order).
const HEARTBEAT: u64 = 1;
const COSTS: u64 = 2;
const REGION: u64 = 3;
const PART: u64 = 8;

/// Encoded payload length bound when the payload has a direct encoding.
fn fast_len(p: &Payload) -> Option<usize> {
    match p {
        Payload::Heartbeat => Some(1),
        Payload::Costs(rows) => {
            Some(10 + rows.iter().map(|r| 40 + 11 * r.bins.len()).sum::<usize>())
        }
        Payload::Region(planes) => Some(10 + 32 * planes.len()),
        Payload::Part { body, .. } if !matches!(**body, Payload::Part { .. }) => {
            fast_len(body).map(|l| l + 8)
        }
        _ => None,
    }
}

/// bincode-2 `standard()` varint: one byte below 251, else a marker
/// (251: u16, 252: u32, 253: u64) and the little-endian value.
fn put_varint(out: &mut Vec<u8>, v: u64) {
    if v < 251 {
        out.push(v as u8);
    } else if v <= u64::from(u16::MAX) {
        out.push(251);
        out.extend_from_slice(&(v as u16).to_le_bytes());
    } else if v <= u64::from(u32::MAX) {
        out.push(252);
        out.extend_from_slice(&(v as u32).to_le_bytes());
    } else {
        out.push(253);
        out.extend_from_slice(&v.to_le_bytes());
    }
}

fn put_f64s(out: &mut Vec<u8>, v: &[f64]) {
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

/// Only called on payloads `fast_len` accepted.
fn put_payload(out: &mut Vec<u8>, p: &Payload) {
    match p {
        Payload::Heartbeat => put_varint(out, HEARTBEAT),
        Payload::Costs(rows) => {
            put_varint(out, COSTS);
            put_varint(out, rows.len() as u64);
            for row in rows {
                put_varint(out, u64::from(row.robot));
                put_f64s(out, &row.position);
                put_varint(out, row.bins.len() as u64);
                for &(bin, cost) in &row.bins {
                    put_varint(out, u64::from(bin));
                    out.extend_from_slice(&cost.to_le_bytes());
                }
            }
        }
        Payload::Region(planes) => {
            put_varint(out, REGION);
            put_varint(out, planes.len() as u64);
            for plane in planes {
                put_f64s(out, plane);
            }
        }
        Payload::Part { index, count, body } => {
            put_varint(out, PART);
            put_varint(out, u64::from(*index));
            put_varint(out, u64::from(*count));
            put_payload(out, body);
        }
        // Not reached (fast_len is None for them).
        _ => {}
    }
}

/// Direct reader of the bincode-2 `standard()` layout; `None` on anything
/// it does not read (then [`decode`] decides).
struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let end = self.at.checked_add(N)?;
        let s = self.b.get(self.at..end)?;
        self.at = end;
        s.try_into().ok()
    }

    /// Varint of at most `max_marker` width (251: u16, 252: u32, 253: u64),
    /// as bincode decodes a u16, u32 or u64.
    fn varint(&mut self, max_marker: u8) -> Option<u64> {
        let [m] = self.take::<1>()?;
        match m {
            0..=250 => Some(u64::from(m)),
            251 if max_marker >= 251 => Some(u64::from(u16::from_le_bytes(self.take()?))),
            252 if max_marker >= 252 => Some(u64::from(u32::from_le_bytes(self.take()?))),
            253 if max_marker >= 253 => Some(u64::from_le_bytes(self.take()?)),
            _ => None,
        }
    }

    fn u16(&mut self) -> Option<u16> {
        self.varint(251).map(|v| v as u16)
    }

    fn u32(&mut self) -> Option<u32> {
        self.varint(252).map(|v| v as u32)
    }

    fn u64(&mut self) -> Option<u64> {
        self.varint(253)
    }

    fn f64(&mut self) -> Option<f64> {
        Some(f64::from_le_bytes(self.take()?))
    }

    fn f64s<const N: usize>(&mut self) -> Option<[f64; N]> {
        let mut v = [0.0; N];
        for x in &mut v {
            *x = self.f64()?;
        }
        Some(v)
    }

    /// A sequence length whose elements take at least `min_elem` bytes
    /// each: never more than the input left can hold (so nothing larger
    /// than the input is allocated).
    fn len(&mut self, min_elem: usize) -> Option<usize> {
        let n = usize::try_from(self.u64()?).ok()?;
        let left = self.b.len() - self.at;
        (n <= left / min_elem).then_some(n)
    }

    fn envelope(&mut self) -> Option<Envelope> {
        let version = self.u16()?;
        let mission = self.u64()?;
        let step = self.u64()?;
        let phase = match self.u32()? {
            0 => Phase::Hello,
            1 => Phase::Heartbeat,
            2 => Phase::Costs,
            3 => Phase::Region,
            4 => Phase::Decision,
            5 => Phase::Groups,
            6 => Phase::Membership,
            7 => Phase::RegionRetry,
            _ => return None,
        };
        let round = self.u32()?;
        let sender = self.u32()?;
        let group = self.u32()?;
        let position = self.f64s()?;
        let sent_us = self.u64()?;
        let payload = self.payload(true)?;
        Some(Envelope {
            version,
            mission,
            step,
            phase,
            round,
            sender,
            group,
            position,
            sent_us,
            payload,
        })
    }

    fn payload(&mut self, outer: bool) -> Option<Payload> {
        match u64::from(self.u32()?) {
            HEARTBEAT => Some(Payload::Heartbeat),
            COSTS => {
                // robot ≥ 1, position 24, bins length ≥ 1.
                let n = self.len(26)?;
                let mut rows = Vec::with_capacity(n);
                for _ in 0..n {
                    let robot = self.u32()?;
                    let position = self.f64s()?;
                    let k = self.len(9)?;
                    let mut bins = Vec::with_capacity(k);
                    for _ in 0..k {
                        bins.push((self.u16()?, self.f64()?));
                    }
                    rows.push(CostRow {
                        robot,
                        position,
                        bins,
                    });
                }
                Some(Payload::Costs(rows))
            }
            REGION => {
                // `len` checked that the n × 32 bytes are there.
                let n = self.len(32)?;
                let end = self.at + 32 * n;
                let planes = self.b[self.at..end]
                    .chunks_exact(32)
                    .map(|c| {
                        let mut p = [0.0; 4];
                        for (x, b) in p.iter_mut().zip(c.chunks_exact(8)) {
                            *x = f64::from_le_bytes([
                                b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7],
                            ]);
                        }
                        p
                    })
                    .collect();
                self.at = end;
                Some(Payload::Region(planes))
            }
            PART if outer => {
                let index = self.u16()?;
                let count = self.u16()?;
                let body = self.payload(false)?;
                Some(Payload::Part {
                    index,
                    count,
                    body: Box::new(body),
                })
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Sample {
        id: u32,
        name: String,
        points: Vec<[f32; 3]>,
        flag: Option<bool>,
    }

    fn sample() -> Sample {
        Sample {
            id: 7,
            name: "uav".into(),
            points: vec![[1.0, -2.5, 3.25], [0.0, f32::MAX, f32::MIN_POSITIVE]],
            flag: Some(true),
        }
    }

    #[test]
    fn round_trip_preserves_value() {
        let bytes = encode(&sample()).unwrap();
        assert_eq!(decode::<Sample>(&bytes).unwrap(), sample());
    }

    #[test]
    fn varint_layout_is_standard() {
        // standard(): u32 7 -> one byte; string = len varint + utf8;
        // Vec len varint; f32 = 4 LE bytes; Some = 1 then bool byte.
        let bytes = encode(&sample()).unwrap();
        assert_eq!(bytes.len(), 1 + (1 + 3) + 1 + 2 * 12 + 2);
        assert_eq!(&bytes[..5], &[7, 3, b'u', b'a', b'v']);
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = encode(&sample()).unwrap();
        for cut in 0..bytes.len() {
            assert!(
                decode::<Sample>(&bytes[..cut]).is_err(),
                "prefix of {cut} bytes decoded"
            );
        }
    }

    #[test]
    fn trailing_bytes_are_an_error() {
        let mut bytes = encode(&sample()).unwrap();
        bytes.push(0);
        assert!(matches!(
            decode::<Sample>(&bytes),
            Err(DecodeError::Trailing { trailing: 1 })
        ));
    }

    #[test]
    fn huge_length_prefix_is_an_error_not_an_allocation() {
        // id = 0, name length = u64::MAX (varint marker 253 + 8 bytes).
        let mut bytes = vec![0u8, 253];
        bytes.extend_from_slice(&u64::MAX.to_le_bytes());
        assert!(decode::<Sample>(&bytes).is_err());
        // Vec<u8> claiming 2^40 elements, followed by 3 bytes only.
        let mut bytes = vec![253u8];
        bytes.extend_from_slice(&(1u64 << 40).to_le_bytes());
        bytes.extend_from_slice(&[1, 2, 3]);
        assert!(decode::<Vec<u8>>(&bytes).is_err());
    }

    #[test]
    fn oversized_input_is_rejected_before_decoding() {
        let bytes = vec![0u8; MAX_ENCODED_LEN + 1];
        assert!(matches!(
            decode::<Vec<u8>>(&bytes),
            Err(DecodeError::TooLarge { .. })
        ));
    }

    #[test]
    fn oversized_value_is_not_encoded() {
        let big = vec![0u8; MAX_ENCODED_LEN];
        assert!(matches!(encode(&big), Err(EncodeError::TooLarge { .. })));
    }

    fn envelopes() -> Vec<Envelope> {
        let row = |robot: u32, k: u16| CostRow {
            robot,
            position: [1.5, -0.0, f64::MAX],
            bins: (0..k)
                .map(|b| (b * 5, f64::from(b) + 0.25))
                .chain([(359, f64::INFINITY)])
                .collect(),
        };
        let payloads = vec![
            Payload::Heartbeat,
            Payload::Costs(vec![]),
            Payload::Costs(vec![row(0, 0), row(250, 3), row(251, 60), row(70_000, 71)]),
            Payload::Region(vec![]),
            Payload::Region(vec![
                [1.0, 0.0, -0.0, 2.5],
                [0.6, 0.8, 0.0, f64::MIN_POSITIVE],
            ]),
            Payload::Part {
                index: 3,
                count: 300,
                body: Box::new(Payload::Region(vec![[0.0, 1.0, 0.0, 1.0]; 260])),
            },
            Payload::Part {
                index: 0,
                count: 1,
                body: Box::new(Payload::Costs(vec![row(7, 2)])),
            },
            // Not on the direct path: serde both ways.
            Payload::Part {
                index: 0,
                count: 1,
                body: Box::new(Payload::Part {
                    index: 0,
                    count: 1,
                    body: Box::new(Payload::Heartbeat),
                }),
            },
            Payload::Digests(vec![(1, u64::MAX)]),
            Payload::Hello { heard: vec![0, 1] },
        ];
        let ints = [
            0u64,
            250,
            251,
            65_535,
            65_536,
            u64::from(u32::MAX),
            u64::MAX,
        ];
        let mut out = Vec::new();
        for (k, payload) in payloads.into_iter().enumerate() {
            let v = ints[k % ints.len()];
            out.push(Envelope {
                version: consensus::PROTOCOL_VERSION,
                mission: v,
                step: ints[(k + 3) % ints.len()],
                phase: [Phase::Costs, Phase::Region, Phase::Membership][k % 3],
                round: v.min(u64::from(u32::MAX)) as u32,
                sender: ints[(k + 1) % ints.len()].min(u64::from(u32::MAX)) as u32,
                group: 251,
                position: [0.5, -1.0, 1e300],
                sent_us: v,
                payload,
            });
        }
        out
    }

    /// The consensus frames rounds by `consensus::wire`'s bounds: they
    /// must hold for the largest rows and headers, in both bincode layouts.
    #[test]
    fn the_size_bounds_hold_for_the_largest_rows() {
        let worst = CostRow {
            robot: u32::MAX,
            position: [f64::MAX; 3],
            bins: (0..720u16)
                .map(|b| (b + 65_000 - 720, f64::INFINITY))
                .collect(),
        };
        let small = CostRow {
            robot: 3,
            position: [0.0; 3],
            bins: vec![(1, 0.5)],
        };
        for row in [worst, small] {
            let mut env = envelopes().remove(2);
            env.mission = u64::MAX;
            env.step = u64::MAX;
            env.sent_us = u64::MAX;
            env.round = u32::MAX;
            env.sender = u32::MAX;
            env.group = u32::MAX;
            let one = |row: &CostRow| Payload::Costs(vec![row.clone()]);
            env.payload = Payload::Part {
                index: u16::MAX,
                count: u16::MAX,
                body: Box::new(one(&row)),
            };
            let bound = consensus::wire::envelope_len_bound(&env);
            let standard = encode(&env).unwrap().len();
            let fixed = bincode::serde::encode_to_vec(&env, bincode::config::legacy())
                .unwrap()
                .len();
            assert!(standard <= bound, "{standard} > {bound}");
            assert!(fixed <= bound, "{fixed} > {bound}");
            assert!(
                consensus::wire::row_len_bound(&row) + consensus::wire::HEADER_BOUND >= fixed,
                "row bound"
            );
        }
        // Both of an agent's rows (2 × 360 bins) fit the swarm message.
        let full = consensus::wire::HEADER_BOUND
            + consensus::wire::ROW_BOUND
            + 720 * consensus::wire::BIN_BOUND;
        let link = crate::ServiceSettings::default().swarm_slice_len - crate::swarm::HEADER_SLACK;
        assert!(full <= link, "{full} > {link}");
    }

    #[test]
    fn envelope_codec_writes_the_serde_bytes() {
        for env in envelopes() {
            let bytes = encode(&env).unwrap();
            assert_eq!(encode_envelope(&env).unwrap(), bytes, "{env:?}");
            assert_eq!(decode_envelope(&bytes).unwrap(), env);
            // The round payloads are read directly, not by the fallback.
            let mut r = Reader { b: &bytes, at: 0 };
            let direct = r.envelope().filter(|_| r.at == bytes.len());
            assert_eq!(direct.is_some(), fast_len(&env.payload).is_some());
            assert!(direct.is_none_or(|d| d == env));
        }
    }

    #[test]
    fn envelope_codec_reads_what_serde_reads() {
        // Every truncation, every byte set to each of a few values, and a
        // trailing byte: both decoders agree (value or error).
        let same = |b: &[u8]| match (decode_envelope(b), decode::<Envelope>(b)) {
            // Compared by their bytes (a mutated float may be NaN).
            (Ok(x), Ok(y)) => assert_eq!(encode(&x).unwrap(), encode(&y).unwrap()),
            (Err(_), Err(_)) => {}
            (x, y) => panic!("direct {x:?} vs serde {y:?} on {b:?}"),
        };
        for env in envelopes() {
            let good = encode(&env).unwrap();
            if good.len() > 2000 {
                continue;
            }
            for cut in 0..good.len() {
                same(&good[..cut]);
            }
            for at in 0..good.len() {
                for v in [0u8, 1, 2, 3, 8, 9, 250, 251, 252, 253, 254, 255] {
                    let mut b = good.clone();
                    b[at] = v;
                    same(&b);
                }
            }
            let mut b = good.clone();
            b.push(0);
            same(&b);
        }
    }

    #[test]
    fn garbage_never_panics() {
        // Deterministic pseudo-random bytes, all lengths 0..256.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x9E37_79B9_7F4A_7C15);
        for len in 0..256 {
            let bytes: Vec<u8> = (0..len).map(|_| rng.random()).collect();
            let _ = decode::<Sample>(&bytes);
            let _ = decode::<consensus::Envelope>(&bytes);
            let _ = decode_envelope(&bytes);
        }
    }
}
