//! The launcher's one root check: the flags that change the host (network
//! namespaces, cgroups) need root, and say so before anything starts.

use anyhow::{Result, bail};

/// Why `--netns` needs root.
pub const NETNS: &str = "it creates network namespaces, veth pairs and a bridge (run the launcher as root, or fly without --netns)";

/// Why `--throttle` needs root.
pub const THROTTLE: &str = "it limits the agent's CPU with a cgroup";

/// `Ok` when the launcher runs as root; otherwise `"{flag} needs root:
/// {why}"`.
pub fn require_root(flag: &str, why: &str) -> Result<()> {
    // SAFETY: geteuid(2) has no preconditions and cannot fail.
    if unsafe { libc::geteuid() } != 0 {
        bail!("{flag} needs root: {why}");
    }
    Ok(())
}
