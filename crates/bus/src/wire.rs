//! The one place that turns messages into bytes and back (DESIGN §6: keep
//! the encoding in one module so it can be swapped).
//!
//! Format: bincode 2 through serde with `bincode::config::standard()`
//! (little endian, variable-length integers) and a decode limit of
//! [`MAX_ENCODED_LEN`] bytes. Decoding is total: truncated input, garbage,
//! trailing bytes and length prefixes that claim more than the limit are
//! all a [`DecodeError`], never a panic and never an allocation larger
//! than the limit.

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

    #[test]
    fn garbage_never_panics() {
        // Deterministic pseudo-random bytes (xorshift64), all lengths 0..256.
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        for len in 0..256 {
            let bytes: Vec<u8> = (0..len)
                .map(|_| {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    s as u8
                })
                .collect();
            let _ = decode::<Sample>(&bytes);
            let _ = decode::<consensus::Envelope>(&bytes);
        }
    }
}
