//! `--throttle`: an agent made slow, not dead (issues 15 and 16: "a peer
//! that is slow but alive is not dropped"). Its process is limited to a
//! share of one core by the kernel's CPU controller, as a loaded host
//! would slow it: it keeps running, answering and beaconing, only late.
//!
//! The limit is a cgroup of its own, `fc-<mission>-a<id>`, with
//!
//! ```text
//! quota / period = share        (cgroup v1: cpu.cfs_quota_us / cpu.cfs_period_us;
//!                                cgroup v2: cpu.max = "quota period")
//! ```
//!
//! and a period of 100 ms, longer below 1 % (the kernel's quota is at
//! least 1 ms: 0.5 % is 1 ms every 200 ms, up to a period of 1 s, i.e.
//! down to 0.1 %). Lifting it moves the process back into the
//! cgroup it came from and removes the directory; [`CpuLimit`]'s `Drop`
//! does the same on every exit path, so no cgroup outlives the mission.
//! Needs root and a CPU controller; [`CpuController::find`] says which is
//! missing.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};

/// CFS period of the limit (µs) at 1 % and more.
const PERIOD_US: u64 = 100_000;

/// The longest CFS period the kernel takes (µs).
const MAX_PERIOD_US: u64 = 1_000_000;

/// The kernel's smallest CFS quota (µs).
const MIN_QUOTA_US: u64 = 1_000;

/// Where the CPU controller is mounted, and which interface it has.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CpuController {
    /// cgroup v1: the `cpu` hierarchy's root directory.
    V1(PathBuf),
    /// cgroup v2: the unified hierarchy's root directory.
    V2(PathBuf),
}

impl CpuController {
    /// The controller of this host: v1 `cpu` at `/sys/fs/cgroup/cpu`
    /// (or `cpu,cpuacct`), else v2 with `cpu` enabled for children of
    /// the root. Errors say what is missing (root, the controller).
    pub fn find() -> Result<Self> {
        crate::privilege::require_root("--throttle", crate::privilege::THROTTLE)?;
        let base = Path::new("/sys/fs/cgroup");
        for v1 in ["cpu", "cpu,cpuacct"] {
            let d = base.join(v1);
            if d.join("cpu.cfs_quota_us").exists() {
                return Ok(Self::V1(d));
            }
        }
        for v2 in [base.to_path_buf(), base.join("unified")] {
            let subtree = std::fs::read_to_string(v2.join("cgroup.subtree_control"));
            if subtree.is_ok_and(|s| s.split_whitespace().any(|c| c == "cpu")) {
                return Ok(Self::V2(v2));
            }
        }
        bail!(
            "--throttle needs the cgroup CPU controller: neither /sys/fs/cgroup/cpu \
             (v1) nor a cgroup v2 hierarchy with 'cpu' in cgroup.subtree_control"
        )
    }

    fn root(&self) -> &Path {
        match self {
            Self::V1(d) | Self::V2(d) => d,
        }
    }
}

/// The CFS `(quota, period)` (µs) of a CPU share in (0, 1]: a period of
/// [`PERIOD_US`], longer where the quota would be below the kernel's 1 ms
/// floor (up to 1 s), and a quota of at least 1 ms.
pub fn limits_us(share: f64) -> (u64, u64) {
    let period = ((MIN_QUOTA_US as f64 / share).round() as u64).clamp(PERIOD_US, MAX_PERIOD_US);
    let quota = ((share * period as f64).round() as u64).clamp(MIN_QUOTA_US, period);
    (quota, period)
}

/// A process limited to a share of one core; lifted on drop.
#[derive(Debug)]
pub struct CpuLimit {
    dir: PathBuf,
    /// `cgroup.procs` of the cgroup the process came from.
    back: PathBuf,
    pid: u32,
    lifted: bool,
}

impl CpuLimit {
    /// Limits process `pid` to `share` of one core in a new cgroup `name`.
    pub fn apply(ctl: &CpuController, name: &str, pid: u32, share: f64) -> Result<Self> {
        let back = ctl
            .root()
            .join(own_cgroup(ctl, pid)?.trim_start_matches('/'))
            .join("cgroup.procs");
        let dir = ctl.root().join(name);
        match std::fs::create_dir(&dir) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(e).with_context(|| format!("creating {}", dir.display())),
        }
        // From here on, Drop removes the directory.
        let limit = Self {
            dir,
            back,
            pid,
            lifted: false,
        };
        let (q, period) = limits_us(share);
        match ctl {
            CpuController::V1(_) => {
                write(&limit.dir.join("cpu.cfs_period_us"), &period.to_string())?;
                write(&limit.dir.join("cpu.cfs_quota_us"), &q.to_string())?;
            }
            CpuController::V2(_) => {
                write(&limit.dir.join("cpu.max"), &format!("{q} {period}"))?;
            }
        }
        write(&limit.dir.join("cgroup.procs"), &pid.to_string())?;
        Ok(limit)
    }

    /// Moves the process back and removes the cgroup (a process that has
    /// exited meanwhile has left it already).
    pub fn lift(mut self) -> Result<()> {
        self.lift_now()
    }

    fn lift_now(&mut self) -> Result<()> {
        if self.lifted {
            return Ok(());
        }
        self.lifted = true;
        // ESRCH: the process is gone, and with it from the cgroup.
        let _ = std::fs::write(&self.back, self.pid.to_string());
        std::fs::remove_dir(&self.dir).with_context(|| format!("removing {}", self.dir.display()))
    }
}

impl Drop for CpuLimit {
    fn drop(&mut self) {
        if let Err(e) = self.lift_now() {
            eprintln!("launcher: throttle: {e:#}");
        }
    }
}

/// The process's cgroup path in `ctl`'s hierarchy (`/proc/PID/cgroup`).
fn own_cgroup(ctl: &CpuController, pid: u32) -> Result<String> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/cgroup"))
        .with_context(|| format!("reading /proc/{pid}/cgroup"))?;
    for line in text.lines() {
        // hierarchy-id:controllers:path
        let mut f = line.splitn(3, ':');
        let (_, controllers, path) = (f.next(), f.next().unwrap_or(""), f.next().unwrap_or(""));
        let hit = match ctl {
            CpuController::V1(_) => controllers.split(',').any(|c| c == "cpu"),
            CpuController::V2(_) => controllers.is_empty(),
        };
        if hit {
            return Ok(path.to_string());
        }
    }
    bail!("process {pid} is in no cgroup of the CPU controller")
}

fn write(path: &Path, value: &str) -> Result<()> {
    std::fs::write(path, value).with_context(|| format!("writing {value} to {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quota_follows_the_share_within_the_kernels_bounds() {
        assert_eq!(limits_us(0.05), (5_000, 100_000));
        assert_eq!(limits_us(0.5), (50_000, 100_000));
        assert_eq!(limits_us(1.0), (100_000, 100_000));
        assert_eq!(limits_us(0.01), (1_000, 100_000));
        // Below 1 %: the 1 ms floor over a longer period.
        assert_eq!(limits_us(0.005), (1_000, 200_000));
        assert_eq!(limits_us(0.003), (1_000, 333_333));
        assert_eq!(limits_us(0.001), (1_000, 1_000_000));
        // Below 0.1 % the period cannot grow further: 0.1 % is the least.
        assert_eq!(limits_us(0.0001), (1_000, 1_000_000), "the kernel's bounds");
    }

    /// A real cgroup on this host (root only): a busy child limited to 5 %
    /// of a core runs at most a few times that over 600 ms, and nothing is
    /// left of the cgroup after the limit is dropped.
    #[test]
    fn a_limited_process_gets_its_share_and_the_cgroup_is_removed() {
        let ctl = match CpuController::find() {
            Ok(c) => c,
            Err(e) if std::env::var("CI").as_deref() != Ok("true") => {
                eprintln!("SKIPPED (not under CI=true): {e:#}");
                return;
            }
            Err(e) => panic!("{e:#}"),
        };
        let mut child = std::process::Command::new("sh")
            .args(["-c", "while :; do :; done"])
            .spawn()
            .unwrap();
        let name = format!("fc-throttle-test-{}", std::process::id());
        let limit = CpuLimit::apply(&ctl, &name, child.id(), 0.05).unwrap();
        let dir = ctl.root().join(&name);
        assert!(dir.exists());
        let ticks = |pid: u32| -> u64 {
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
            let after = &stat[stat.rfind(')').unwrap() + 2..];
            let f: Vec<&str> = after.split_whitespace().collect();
            // utime + stime (fields 14 and 15 of stat, 12 and 13 after the name).
            f[11].parse::<u64>().unwrap() + f[12].parse::<u64>().unwrap()
        };
        let hz = 100.0; // USER_HZ on Linux
        let (t0, c0) = (std::time::Instant::now(), ticks(child.id()));
        // A measurement window, not a synchronisation.
        std::thread::sleep(std::time::Duration::from_millis(600));
        let used = (ticks(child.id()) - c0) as f64 / hz / t0.elapsed().as_secs_f64();
        drop(limit);
        child.kill().unwrap();
        child.wait().unwrap();
        assert!(used < 0.2, "a 5 % limit let it use {:.0} %", used * 100.0);
        assert!(!dir.exists(), "the cgroup outlived its limit");
    }
}
