//! `tunnel branch`: a mission planner's choice of branch for the junctions
//! ahead, published on `{prefix}/branch` for the executive, which takes the
//! newest one in place of `[junction] branch` from its next frame on.
//!
//! One process publishes at a time (the service has one publisher slot).
//! The command is sent until a subscriber (the executive) has it, then the
//! process ends: a sample once delivered stays with its subscriber after its
//! publisher is gone, and the executive keeps the newest until another
//! replaces it.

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

/// Runs `tunnel branch`.
pub fn run(a: &BranchArgs) -> Result<()> {
    if !(a.timeout.is_finite() && a.timeout > 0.0) {
        bail!(
            "--timeout must be a positive number of seconds, not {}",
            a.timeout
        );
    }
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
            println!(
                "branch {:?} taken by {delivered} subscriber(s) of {}/branch",
                a.branch, cfg.ipc.prefix
            );
            return Ok(());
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
