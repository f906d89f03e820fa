//! `tunnel branch`: a mission planner's choice of branch for the junctions
//! ahead, published on `{prefix}/branch` for the executive, which takes the
//! newest one in place of `[junction] branch` from its next frame on.
//!
//! One process publishes at a time (the service has one publisher slot).
//! The command is sent until a subscriber (the executive) has it in its
//! queue, and then kept offered for [`linger`]: four of the executive's
//! reads of the bus (its frame period or, in lock-step before the plant
//! flies, its data timeout, whichever is longer), at least 0.5 s: sent while
//! the executive waited for its plant, a command left in its queue was not
//! received once this process had ended, and the configured branch was
//! flown. Once read, the executive keeps the newest until another replaces it.
//! SIGINT or SIGTERM ends the wait early, and the process leaves the bus as
//! on any other exit.

use anyhow::{Context, Result, bail};
use iceoryx2::prelude::*;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tunnel_ipc::{BRANCH_TOPIC, BranchCode, BranchSample, Bus, Zeroed};

/// Arguments of `tunnel branch`.
#[derive(Debug, clap::Args)]
pub struct BranchArgs {
    /// The branch to take at the junctions ahead.
    #[arg(value_enum)]
    pub branch: BranchArg,
    /// The executive's configuration file (TOML), for its `[ipc]` prefix and
    /// root path.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override `ipc.prefix`.
    #[arg(long)]
    pub prefix: Option<String>,
    /// Give up (exit status 1) when no executive has taken the command
    /// within this time, s.
    #[arg(long, default_value_t = 10.0)]
    pub timeout: f64,
}

/// `branch`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum BranchArg {
    /// Keep the heading of travel.
    Straight,
    /// Take the passage opening on the left.
    Left,
    /// Take the passage opening on the right.
    Right,
}

impl BranchArg {
    /// The branch as the executive's configuration holds it (`[junction] branch`).
    pub fn branch(self) -> tunnel_tasks::junction::Branch {
        use tunnel_tasks::junction::Branch;
        match self {
            Self::Straight => Branch::Straight,
            Self::Left => Branch::Left,
            Self::Right => Branch::Right,
        }
    }

    fn code(self) -> BranchCode {
        match self {
            Self::Straight => BranchCode::Straight,
            Self::Left => BranchCode::Left,
            Self::Right => BranchCode::Right,
        }
    }
}

/// How often an undelivered command is sent again.
const RESEND: Duration = Duration::from_millis(100);

/// Longest `--timeout`, s (a day).
const MAX_TIMEOUT_S: f64 = 86_400.0;

/// How long a delivered command stays offered: four of the executive's reads
/// of the bus under `cfg` (see the module doc), at least 0.5 s.
fn linger(cfg: &tunnel_executive::Config) -> Duration {
    let read_ns = cfg.frame.period_ns().max(cfg.frame.data_timeout_ns());
    Duration::from_nanos(read_ns.saturating_mul(4)).max(Duration::from_millis(500))
}

/// Sleeps `total`, in steps of [`RESEND`]; false when SIGINT or SIGTERM
/// ended it early.
fn wait_unless_stopped(total: Duration) -> bool {
    let end = Instant::now() + total;
    while !tunnel_timing::signals::termination_requested() {
        let left = end.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return true;
        }
        std::thread::sleep(left.min(RESEND));
    }
    false
}

/// Runs `tunnel branch`.
pub fn run(a: &BranchArgs) -> Result<()> {
    if !(a.timeout.is_finite() && a.timeout > 0.0 && a.timeout <= MAX_TIMEOUT_S) {
        bail!(
            "--timeout must be a positive number of seconds up to {MAX_TIMEOUT_S} (a day), not {}",
            a.timeout
        );
    }
    tunnel_timing::signals::install_termination_handler();
    let cfg = super::exec::config_with_prefix(a.config.as_deref(), a.prefix.as_deref())?;
    let node = format!("tunnel-branch-{}", std::process::id());
    let bus = Bus::<ipc::Service>::open_at(&node, &cfg.ipc.prefix, cfg.ipc.root_path.as_deref())?;
    let publisher = bus
        .publisher(&BRANCH_TOPIC)
        .context("another process is publishing a branch now (one publisher at a time)")?;
    let mut sample = BranchSample::zeroed();
    sample.branch = a.branch.code() as u8;
    let deadline = Instant::now() + Duration::from_secs_f64(a.timeout);
    loop {
        sample.seq += 1;
        sample.stamp_ns = tunnel_timing::now_ns();
        let delivered = publisher.send_copy(sample).context("sending the branch")?;
        if delivered > 0 {
            if !wait_unless_stopped(linger(&cfg)) {
                bail!(
                    "stopped while the command was offered on {}/branch: the executive may not have it",
                    cfg.ipc.prefix
                );
            }
            println!(
                "branch {:?} taken by {delivered} subscriber(s) of {}/branch",
                a.branch, cfg.ipc.prefix
            );
            return Ok(());
        }
        if tunnel_timing::signals::termination_requested() {
            bail!(
                "stopped before an executive subscribed to {}/branch",
                cfg.ipc.prefix
            );
        }
        if Instant::now() >= deadline {
            bail!(
                "no executive subscribed to {}/branch within {} s",
                cfg.ipc.prefix,
                a.timeout
            );
        }
        std::thread::sleep(RESEND);
    }
}
