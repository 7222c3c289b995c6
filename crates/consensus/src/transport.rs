//! Which transport carries a mission's links (the swarm bus, the world
//! services and liveness).
//!
//! Named here, below both the scenario schema (`config`, `comms.transport`)
//! and the adapters (`bus`), so that the two agree on one type. Whether a
//! build carries a transport is each of those crates' own cargo feature
//! (`bus::is_built`).

use serde::{Deserialize, Serialize};

/// Which transport carries a mission.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Transport {
    /// iceoryx2 shared memory on one host (the default).
    #[default]
    Iceoryx2,
    /// Zenoh in peer mode over TCP (or UDP), one host or many (needs the
    /// `zenoh` cargo feature of the binaries).
    Zenoh,
}

impl Transport {
    /// The name as written in a scenario file and on the command line:
    /// `"iceoryx2"` or `"zenoh"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Transport::Iceoryx2 => "iceoryx2",
            Transport::Zenoh => "zenoh",
        }
    }
}

impl std::fmt::Display for Transport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Transport {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "iceoryx2" => Ok(Transport::Iceoryx2),
            "zenoh" => Ok(Transport::Zenoh),
            _ => Err(format!(
                "unknown transport {s:?} (\"iceoryx2\" or \"zenoh\")"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_ones_are_refused() {
        for t in [Transport::Iceoryx2, Transport::Zenoh] {
            assert_eq!(t.as_str().parse::<Transport>(), Ok(t));
            assert_eq!(t.to_string(), t.as_str());
        }
        assert!(
            "shm"
                .parse::<Transport>()
                .unwrap_err()
                .contains("\"zenoh\"")
        );
        assert_eq!(Transport::default(), Transport::Iceoryx2);
    }
}
