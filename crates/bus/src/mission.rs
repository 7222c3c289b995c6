//! Mission identity: which iceoryx2 files and services belong to one run.
//!
//! A mission id (`[A-Za-z0-9_-]{1,64}`) names everything of one run:
//! * the iceoryx2 file prefix `iox2fc.<mission>.` (`Config::global.prefix`),
//!   so two missions never share a node list, a service or a shared-memory
//!   file, and [`crate::liveness`] can list and clean one mission only
//!   (DESIGN §6). `.` is not a mission character, so no mission's prefix
//!   is a prefix of another's;
//! * the service names `fc/<mission>/…`;
//! * [`mission_hash`], the `Envelope::mission` field.

use iceoryx2::prelude::*;

/// Longest mission id (characters).
pub const MAX_MISSION_LEN: usize = 64;

/// First part of every service name of this project.
pub const SERVICE_PREFIX: &str = "fc";

/// First part of every iceoryx2 file prefix of this project.
pub const FILE_PREFIX: &str = "iox2fc";

/// Why a mission id was rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MissionError {
    /// The id is empty.
    #[error("mission id is empty")]
    Empty,
    /// The id is longer than [`MAX_MISSION_LEN`].
    #[error("mission id has {len} characters, at most {MAX_MISSION_LEN} are allowed")]
    TooLong {
        /// Its length (bytes).
        len: usize,
    },
    /// The id contains a character outside `[A-Za-z0-9_-]`.
    #[error("mission id contains {found:?}; only [A-Za-z0-9_-] is allowed")]
    InvalidCharacter {
        /// The first offending character.
        found: char,
    },
    /// iceoryx2 rejected the derived file prefix (its message).
    #[error("iceoryx2 rejected the file prefix: {0}")]
    Prefix(String),
}

/// A validated mission id.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct MissionId(String);

impl MissionId {
    /// Validates `id` against `[A-Za-z0-9_-]{1,64}`.
    pub fn new(id: &str) -> Result<Self, MissionError> {
        if id.is_empty() {
            return Err(MissionError::Empty);
        }
        if id.len() > MAX_MISSION_LEN {
            return Err(MissionError::TooLong { len: id.len() });
        }
        if let Some(found) = id
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-'))
        {
            return Err(MissionError::InvalidCharacter { found });
        }
        Ok(Self(id.to_owned()))
    }

    /// The id as given.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// [`mission_hash`] of the id.
    pub fn hash(&self) -> u64 {
        mission_hash(&self.0)
    }

    /// Service name `fc/<mission>/<tail>`.
    pub fn service_name(&self, tail: &str) -> String {
        format!("{SERVICE_PREFIX}/{}/{tail}", self.0)
    }

    /// iceoryx2 file prefix of the mission, `iox2fc.<mission>.`.
    pub fn file_prefix(&self) -> String {
        format!("{FILE_PREFIX}.{}.", self.0)
    }

    /// The iceoryx2 configuration of the mission: the defaults with
    /// `global.prefix` set to [`MissionId::file_prefix`]. Every process
    /// of a mission must use it (it decides where nodes and services live).
    pub fn iceoryx_config(&self) -> Result<Config, MissionError> {
        let mut cfg = Config::default();
        cfg.global.prefix = FileName::new(self.file_prefix().as_bytes())
            .map_err(|e| MissionError::Prefix(format!("{e:?}")))?;
        Ok(cfg)
    }
}

impl std::fmt::Display for MissionId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// 64-bit FNV-1a hash of the mission id's UTF-8 bytes, the value of
/// `Envelope::mission`:
///
/// h₀ = 0xcbf29ce484222325, hᵢ₊₁ = (hᵢ ⊕ bᵢ) · 0x100000001b3 (mod 2⁶⁴).
///
/// Stable across processes, builds and platforms (unlike `std`'s hasher).
pub fn mission_hash(id: &str) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    id.bytes()
        .fold(OFFSET, |h, b| (h ^ u64::from(b)).wrapping_mul(PRIME))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_published_vectors() {
        // Test vectors of the FNV reference (Noll, "FNV hash" test suite).
        assert_eq!(mission_hash(""), 0xcbf29ce484222325);
        assert_eq!(mission_hash("a"), 0xaf63dc4c8601ec8c);
        assert_eq!(mission_hash("foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn valid_ids_are_accepted() {
        for id in ["forest", "urban-2", "A_b-9", &"x".repeat(64)] {
            assert_eq!(MissionId::new(id).unwrap().as_str(), id);
        }
    }

    #[test]
    fn invalid_ids_are_rejected_with_reason() {
        assert_eq!(MissionId::new(""), Err(MissionError::Empty));
        assert_eq!(
            MissionId::new(&"x".repeat(65)),
            Err(MissionError::TooLong { len: 65 })
        );
        assert_eq!(
            MissionId::new("a/b"),
            Err(MissionError::InvalidCharacter { found: '/' })
        );
        assert_eq!(
            MissionId::new("a.b"),
            Err(MissionError::InvalidCharacter { found: '.' })
        );
        assert_eq!(
            MissionId::new("flüg"),
            Err(MissionError::InvalidCharacter { found: 'ü' })
        );
    }

    #[test]
    fn names_and_prefix() {
        let m = MissionId::new("forest").unwrap();
        assert_eq!(m.service_name("swarm"), "fc/forest/swarm");
        assert_eq!(m.file_prefix(), "iox2fc.forest.");
        let cfg = m.iceoryx_config().unwrap();
        assert_eq!(cfg.global.prefix.as_bytes(), b"iox2fc.forest.");
        // No mission's prefix is a prefix of another's.
        let other = MissionId::new("forest_2").unwrap();
        assert!(!other.file_prefix().starts_with(&m.file_prefix()));
    }
}
