//! `tunnel certify`: a jitter and latency certification run — the executive
//! time-triggered at the configured rate against the real-time plant, in
//! separate processes over iceoryx2, with the configuration's real-time
//! setup, optionally under a background load, compared with cyclictest.
//! Writes the JSON report, Markdown, `.hlog` interval logs and a percentile
//! plot (see [`tunnel_certify`]); prints the Markdown report.

use crate::cmd::exec::EstimatorArg;
use anyhow::{Context, Result, bail};
use std::path::PathBuf;
use tunnel_certify::analysis::Criteria;
use tunnel_certify::exec_child::run_exec_child;
use tunnel_certify::load::{LoadKind, LoadTool};
use tunnel_certify::report::Verdict;
use tunnel_certify::run::{CertifyOptions, certify};
use tunnel_executive::config::Config;
use tunnel_timing::signals;

/// Exit status of a run whose verdict is INCOMPLETE (a FAIL exits 1).
pub const INCOMPLETE_EXIT: i32 = 2;

/// Arguments of `tunnel certify`.
#[derive(Debug, clap::Args)]
pub struct CertifyArgs {
    /// Length of the run, s (frames = duration × rate; required, at most
    /// 25 200 s).
    #[arg(long, required_unless_present = "exec_child")]
    pub duration: Option<u64>,
    /// Background stressor on the other cores during the run.
    #[arg(long, value_enum, default_value = "none")]
    pub load: LoadKind,
    /// Stressor: stress-ng when installed (auto), or the built-in one.
    #[arg(long, value_enum, default_value = "auto")]
    pub load_tool: LoadTool,
    /// Executive configuration (TOML): rate, budgets, real-time setup, frame phase.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Where ψd comes from (overrides the configuration's `[estimator]`,
    /// whose default is the CNN cross-checked by the geometric estimator).
    #[arg(long, value_enum)]
    pub estimator: Option<EstimatorArg>,
    /// Scenario the plant flies (a circuit is flown lap after lap).
    #[arg(long, default_value = "eight")]
    pub scenario: String,
    /// Write the JSON report here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write the Markdown report here.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Write one HdrHistogram interval log (.hlog) per quantity in this directory.
    #[arg(long)]
    pub hlog: Option<PathBuf>,
    /// Draw the latency percentile distributions (SVG) here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Skip the OS floor (cyclictest) on purpose: the report lists it as
    /// skipped by request. Without this flag a run whose OS floor could not
    /// be measured (cyclictest missing or failing) is INCOMPLETE, not PASS.
    #[arg(long = "skip-os-floor", alias = "no-cyclictest")]
    pub skip_os_floor: bool,
    /// Drop CAP_SYS_NICE and CAP_IPC_LOCK in the executive's process first,
    /// to certify what an unprivileged deployment obtains.
    #[arg(long)]
    pub drop_privileges: bool,
    /// Check: largest frame time p99.9, µs.
    #[arg(long, default_value_t = Criteria::default().frame_time_p999_us)]
    pub max_frame_time_p999_us: f64,
    /// Check: largest processing latency p99.9, µs.
    #[arg(long, default_value_t = Criteria::default().processing_p999_us)]
    pub max_processing_p999_us: f64,
    /// Check: largest ratio of our release jitter (avg and max) to cyclictest's.
    #[arg(long, default_value_t = Criteria::default().jitter_ratio)]
    pub max_jitter_ratio: f64,
    /// Record the executive's frames here (MCAP) in alternate 1 s blocks, and
    /// report the frame time with and without the recorder side by side.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Internal: run as the executive's process, writing its output here.
    #[arg(long, hide = true)]
    pub exec_child: Option<PathBuf>,
    /// Internal: frames the executive's process runs.
    #[arg(long, hide = true, default_value_t = 0)]
    pub frames: u64,
}

/// Longest `--duration`, s (7 h): the run keeps 16 bytes a frame (24 MB at
/// 60 Hz), and its plant, given 3 × the duration + 120 s, flies at most a day.
const MAX_DURATION_S: u64 = 25_200;

/// Runs `tunnel certify`.
pub fn run(args: &CertifyArgs) -> Result<()> {
    if let Some(out) = &args.exec_child {
        let cfg = args
            .config
            .as_ref()
            .context("--exec-child needs --config")?;
        return Ok(run_exec_child(
            cfg,
            args.frames,
            out,
            args.drop_privileges,
            args.record.as_deref(),
        )?);
    }
    if let Some(d) = args.duration
        && !(1..=MAX_DURATION_S).contains(&d)
    {
        bail!("--duration must be within 1..={MAX_DURATION_S} s, not {d}");
    }
    super::outputs::check_files(&[
        ("--report", args.report.as_deref()),
        ("--markdown", args.markdown.as_deref()),
        ("--plot", args.plot.as_deref()),
        ("--record", args.record.as_deref()),
    ])?;
    if let Some(d) = &args.hlog {
        super::outputs::check_dir("--hlog", d)?;
    }
    for (flag, v) in [
        ("--max-frame-time-p999-us", args.max_frame_time_p999_us),
        ("--max-processing-p999-us", args.max_processing_p999_us),
        ("--max-jitter-ratio", args.max_jitter_ratio),
    ] {
        if !(v.is_finite() && v > 0.0) {
            bail!("{flag} must be a positive number");
        }
    }
    signals::install_termination_handler();
    let mut config = match &args.config {
        Some(p) => Config::from_file(p)?,
        None => Config::default(),
    };
    if let Some(e) = args.estimator {
        config.set_estimator(e.estimator());
    }
    let opt = CertifyOptions {
        duration_s: args.duration.context("--duration is required")?,
        load: args.load,
        load_tool: args.load_tool,
        config,
        scenario: args.scenario.clone(),
        cyclictest: !args.skip_os_floor,
        drop_privileges: args.drop_privileges,
        criteria: Criteria {
            frame_time_p999_us: args.max_frame_time_p999_us,
            processing_p999_us: args.max_processing_p999_us,
            jitter_ratio: args.max_jitter_ratio,
            ..Criteria::default()
        },
        report: args.report.clone(),
        markdown: args.markdown.clone(),
        hlog_dir: args.hlog.clone(),
        plot: args.plot.clone(),
        exe: std::env::current_exe().context("locating the tunnel executable")?,
        record: args.record.clone(),
    };
    let report = certify(&opt)?;
    print!("{}", tunnel_certify::markdown::render(&report));
    match report.verdict {
        Verdict::Pass => Ok(()),
        Verdict::Fail => bail!("the certification run FAILED its checks (the report says which)"),
        Verdict::Incomplete => {
            let skipped: Vec<&str> = report
                .skipped
                .iter()
                .filter(|s| !s.by_request)
                .map(|s| s.check.as_str())
                .collect();
            eprintln!(
                "the certification run is INCOMPLETE: not run: {} (install what is missing, or pass --skip-os-floor to skip it on purpose)",
                skipped.join("; ")
            );
            std::process::exit(INCOMPLETE_EXIT)
        }
    }
}
