//! One certification run, start to end: stressor, consumer, plant and
//! executive up; the executive's frames; everything down; cyclictest under
//! the same load; then analysis and the evidence files.

use super::analysis::{self, Criteria, RunContext};
use super::consumer::Consumer;
use super::cyclictest::{CyclictestPlan, CyclictestReport};
use super::error::{CertifyError, Result, with_causes};
use super::exec_child::ExecOutput;
use super::hlog_out;
use super::load::{self, LoadKind, LoadTool, RunningLoad};
use super::markdown;
use super::plot::{self, Curve};
use super::report::{CertifyReport, PlantReport};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};
use tunnel_bench::child::{Reaped, ScratchDir};
use tunnel_executive::config::{Config, Estimator, ReleaseMode};
use tunnel_timing::StepStatus;
use tunnel_timing::signals::termination_requested;

/// What to run and where to write it.
#[derive(Debug, Clone)]
pub struct CertifyOptions {
    /// Length of the run, s (frames = duration × rate).
    pub duration_s: u64,
    /// Background load.
    pub load: LoadKind,
    /// Stressor to use for it.
    pub load_tool: LoadTool,
    /// The executive's configuration (estimator already applied; the prefix
    /// and release mode are set by the run).
    pub config: Config,
    /// Scenario the plant flies (a circuit is flown for as many laps as it takes).
    pub scenario: String,
    /// Run cyclictest (the OS floor); false only when the user asked to skip
    /// it (`--skip-os-floor`). When it is asked for but cannot run (not
    /// installed, failed) the verdict is INCOMPLETE.
    pub cyclictest: bool,
    /// Drop CAP_SYS_NICE and CAP_IPC_LOCK in the executive's process.
    pub drop_privileges: bool,
    /// Limits of the checks.
    pub criteria: Criteria,
    /// `--report`.
    pub report: Option<PathBuf>,
    /// `--markdown`.
    pub markdown: Option<PathBuf>,
    /// `--hlog`.
    pub hlog_dir: Option<PathBuf>,
    /// `--plot`.
    pub plot: Option<PathBuf>,
    /// The `tunnel` executable to start the children from.
    pub exe: PathBuf,
    /// `--record`: the executive records every other block of frames here,
    /// and the report compares the frames with and without the recorder.
    pub record: Option<PathBuf>,
}

/// The plant runs this many SCHED_FIFO priority levels below the executive.
pub const PLANT_PRIORITY_BELOW: u8 = 10;

/// Scheduling policy name and priority of process `pid`.
fn policy_of(pid: u32) -> (String, i32) {
    let pid = pid as libc::pid_t;
    // SAFETY: plain queries of our own child; `param` is a valid out pointer.
    unsafe {
        let policy = libc::sched_getscheduler(pid);
        let mut param: libc::sched_param = std::mem::zeroed();
        let prio = if libc::sched_getparam(pid, &mut param) == 0 {
            param.sched_priority
        } else {
            0
        };
        (tunnel_timing::rt::policy_name(policy), prio)
    }
}

/// Runs the certification and writes the files asked for.
pub fn certify(opt: &CertifyOptions) -> Result<CertifyReport> {
    let (cfg, prefix, frames) = prepare_config(opt)?;
    let scratch = ScratchDir::create(&prefix.replace('/', "-"))?;
    let dir = scratch.path();
    let cfg_path = dir.join("exec.toml");
    std::fs::write(&cfg_path, cfg.to_toml())?;
    let exec_out = dir.join("exec.json");

    // Load on the other cores, for the executive's run and cyclictest's.
    let online = std::thread::available_parallelism().map_or(1, |n| n.get());
    let cpus = load::load_cpus(cfg.rt.cpu, online);
    let bound = Duration::from_secs(3 * opt.duration_s + 120);
    let load = RunningLoad::start(opt.load, opt.load_tool, &cpus, bound, dir)?;

    let consumer = Consumer::spawn(&prefix, frames as usize + 64, cfg.rt.priority)?;
    let mut sim = spawn_plant(opt, &cfg, &prefix)?;
    let (plant_policy, plant_priority) = sim.id().map_or((String::new(), 0), policy_of);
    std::thread::sleep(Duration::from_millis(300));
    let mut exec = spawn_executive(opt, &exec_out, &cfg_path, frames)?;
    let (exec_status, plant_status) = await_executive(opt, frames, &mut exec, &mut sim)?;
    let consumer_out = consumer.stop()?;
    let ended_early = plant_status.is_some();
    let plant_status = match plant_status {
        Some(s) => s,
        None => sim
            .terminate(Duration::from_secs(10))?
            .ok_or(CertifyError::PlantVanished)?,
    };
    if !exec_status.success() {
        return Err(CertifyError::ExecutiveFailed(exec_status));
    }
    let exec_output = read_exec_output(&exec_out)?;
    let rt = super::report::RtSection::from_rt(&exec_output.rt);

    // The OS floor under the same conditions (the load is still running).
    let (cyclictest, cyclictest_note) = os_floor(opt, &rt, exec_output.period_ns, dir)?;
    // The platform's noise under the same conditions, for the record.
    let noise_s = opt.duration_s.clamp(1, 10);
    let (platform_noise, platform_noise_note) = match platform_noise(&opt.exe, &rt, noise_s, dir) {
        Ok(n) => (Some(n), None),
        Err(_) if termination_requested() => {
            return Err(CertifyError::StoppedDuring {
                step: "tunnel noise",
            });
        }
        Err(e) => (
            None,
            Some(format!("tunnel noise failed: {}", with_causes(&e))),
        ),
    };
    let load_report = load.stop();

    let series = analysis::series(&exec_output, &consumer_out);
    let ctx = RunContext {
        requested_duration_s: opt.duration_s,
        rate_hz: cfg.frame.rate_hz,
        frame_budget_us: cfg.budgets.frame_us,
        align_to_scan: cfg.frame.align_to_scan,
        scan_phase_offset_us: cfg.frame.scan_phase_offset_us,
        cyclictest,
        cyclictest_note,
        os_floor_skipped_by_request: !opt.cyclictest,
        platform_noise,
        platform_noise_note,
        load: load_report,
        plant: PlantReport {
            scenario: opt.scenario.clone(),
            ended_early,
            status: plant_status.to_string(),
            policy: plant_policy,
            priority: plant_priority,
        },
        estimator: estimator_name(&cfg),
        criteria: opt.criteria,
    };
    let mut report = analysis::analyse(&exec_output, &consumer_out, &series, ctx)?;
    write_files(opt, &mut report, &series, &exec_output)?;
    Ok(report)
}

/// The executive's configuration for the run (its own prefix, time-triggered), the prefix
/// and the number of frames; refuses a run whose CNN weights are missing.
fn prepare_config(opt: &CertifyOptions) -> Result<(Config, String, u64)> {
    if opt.duration_s == 0 {
        return Err(CertifyError::ZeroDuration);
    }
    let mut cfg = opt.config.clone();
    let e = &cfg.estimator;
    if e.uses_cnn() && !e.weights.is_file() {
        return Err(CertifyError::MissingWeights {
            weights: cfg.estimator.weights.clone(),
        });
    }
    let prefix = tunnel_bench::child::unique_prefix("certify");
    cfg.ipc.prefix = prefix.clone();
    cfg.frame.release = ReleaseMode::Time;
    cfg.validate()?;
    let frames = (opt.duration_s as f64 * cfg.frame.rate_hz).round() as u64;
    Ok((cfg, prefix, frames))
}

/// Starts the plant (`tunnel sim --realtime`), SCHED_FIFO below the executive when the
/// executive has a priority.
fn spawn_plant(opt: &CertifyOptions, cfg: &Config, prefix: &str) -> Result<Reaped> {
    let mut sim_cmd = Command::new(&opt.exe);
    sim_cmd
        .args([
            "sim",
            "--scenario",
            &opt.scenario,
            "--prefix",
            prefix,
            "--realtime",
            "--laps",
            "100000",
        ])
        .arg("--max-time")
        .arg((3 * opt.duration_s + 120).to_string())
        .stdout(Stdio::null());
    if let Some(p) = cfg.rt.priority {
        // The plant plays the sensors: real-time below the executive, so the
        // background load does not starve the scans. Best effort (read back below).
        let prio = libc::c_int::from(p.saturating_sub(PLANT_PRIORITY_BELOW).max(1));
        // SAFETY: sched_setscheduler is async-signal-safe; `param` lives on the stack.
        unsafe {
            std::os::unix::process::CommandExt::pre_exec(&mut sim_cmd, move || {
                let param = libc::sched_param {
                    sched_priority: prio,
                };
                libc::sched_setscheduler(0, libc::SCHED_FIFO, &param);
                Ok(())
            });
        }
    }
    Ok(Reaped::new(sim_cmd.spawn().map_err(|source| {
        CertifyError::Start {
            step: "starting the plant process",
            source,
        }
    })?))
}

/// Starts the executive's process (`tunnel certify --exec-child`) for `frames` frames.
fn spawn_executive(
    opt: &CertifyOptions,
    exec_out: &Path,
    cfg_path: &Path,
    frames: u64,
) -> Result<Reaped> {
    let mut exec_cmd = Command::new(&opt.exe);
    exec_cmd
        .arg("certify")
        .arg("--exec-child")
        .arg(exec_out)
        .arg("--config")
        .arg(cfg_path)
        .arg("--frames")
        .arg(frames.to_string())
        .stdout(Stdio::null());
    if opt.drop_privileges {
        exec_cmd.arg("--drop-privileges");
    }
    if let Some(path) = &opt.record {
        exec_cmd.arg("--record").arg(path);
    }
    Ok(Reaped::new(exec_cmd.spawn().map_err(|source| {
        CertifyError::Start {
            step: "starting the executive process",
            source,
        }
    })?))
}

/// Waits for the executive to finish its frames, watching the plant; the executive's exit
/// status and the plant's, if it ended first.
fn await_executive(
    opt: &CertifyOptions,
    frames: u64,
    exec: &mut Reaped,
    sim: &mut Reaped,
) -> Result<(ExitStatus, Option<ExitStatus>)> {
    let limit = Duration::from_secs(2 * opt.duration_s + 60);
    let start = Instant::now();
    let mut plant_status: Option<ExitStatus> = None;
    loop {
        if termination_requested() {
            // The load, the plant, the executive and the consumer stop as they drop.
            return Err(CertifyError::Stopped);
        }
        if let Some(s) = exec.try_wait()? {
            return Ok((s, plant_status));
        }
        if plant_status.is_none() {
            plant_status = sim.try_wait()?;
            if let Some(s) = plant_status.filter(|s| !s.success()) {
                let _ = exec.terminate(Duration::from_secs(5));
                return Err(CertifyError::PlantFailed(s));
            }
        }
        if start.elapsed() > limit {
            let _ = exec.terminate(Duration::from_secs(5));
            return Err(CertifyError::ExecutiveTimeout { frames, limit });
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Reads what the executive's process handed back.
fn read_exec_output(path: &Path) -> Result<ExecOutput> {
    let bytes = std::fs::read(path).map_err(|source| CertifyError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_slice(&bytes).map_err(|source| CertifyError::Parse {
        what: "parsing the executive's output",
        source,
    })
}

/// cyclictest under the executive's priority, CPU, memory lock and period, when asked and
/// installed; otherwise why not.
fn os_floor(
    opt: &CertifyOptions,
    rt: &super::report::RtSection,
    period_ns: u64,
    dir: &Path,
) -> Result<(Option<CyclictestReport>, Option<String>)> {
    if !opt.cyclictest {
        return Ok((
            None,
            Some("skipped by request (--skip-os-floor)".to_string()),
        ));
    }
    let Some(program) = load::on_path("cyclictest") else {
        let why = "cyclictest is not installed (apt-get install rt-tests)";
        return Ok((None, Some(why.to_string())));
    };
    let plan = CyclictestPlan {
        program,
        fifo_priority: (rt.policy == "SCHED_FIFO").then_some(rt.priority),
        cpu: match (&rt.affinity, rt.cpus.as_slice()) {
            (StepStatus::Applied, [c]) => Some(*c),
            _ => None,
        },
        mlockall: rt.mlockall,
        interval_us: (period_ns + 500) / 1000,
        duration_s: opt.duration_s,
    };
    match plan.run(dir) {
        Ok(r) => Ok((Some(r), None)),
        Err(_) if termination_requested() => {
            Err(CertifyError::StoppedDuring { step: "cyclictest" })
        }
        Err(e) => Ok((
            None,
            Some(format!("cyclictest failed: {}", with_causes(&e))),
        )),
    }
}

/// The ψd estimator flown, as the report names it.
fn estimator_name(cfg: &Config) -> String {
    match (cfg.estimator.primary, cfg.estimator.cross_check) {
        (Estimator::Cnn, true) => "cnn (geometric cross-check)".to_string(),
        (Estimator::Geometric, true) => "geometric (cnn cross-check)".to_string(),
        (p, _) => p.name().to_string(),
    }
}

fn write_files(
    opt: &CertifyOptions,
    report: &mut CertifyReport,
    series: &[analysis::Series],
    exec: &ExecOutput,
) -> Result<()> {
    let t0 = exec.records.first().map_or(0, |r| r.scheduled_ns);
    let wall_start = hlog_out::wall_time_of(t0);
    if let Some(dir) = &opt.hlog_dir {
        std::fs::create_dir_all(dir).map_err(|source| CertifyError::Create {
            path: dir.to_path_buf(),
            source,
        })?;
        for s in series {
            let p = hlog_out::write_series(dir, s, t0, wall_start)?;
            report.files.hlog.push(p.display().to_string());
        }
        if let Some(c) = &report.cyclictest {
            let p = hlog_out::write_cyclictest(dir, c, wall_start)?;
            report.files.hlog.push(p.display().to_string());
        }
    }
    if let Some(path) = &opt.plot {
        write_plot(path, report, series)?;
        report.files.plot = Some(path.display().to_string());
    }
    report.files.report = opt.report.as_ref().map(|p| p.display().to_string());
    report.files.markdown = opt.markdown.as_ref().map(|p| p.display().to_string());
    if let Some(path) = &opt.report {
        write(path, serde_json::to_string_pretty(report)?.as_bytes())?;
    }
    if let Some(path) = &opt.markdown {
        write(path, markdown::render(report).as_bytes())?;
    }
    Ok(())
}

/// The percentile plot of the run's series and cyclictest's, titled with the verdict.
fn write_plot(path: &Path, report: &CertifyReport, series: &[analysis::Series]) -> Result<()> {
    let wanted = [
        "release_jitter",
        "frame_time",
        "scan_age",
        "processing_latency",
        "ipc_latency",
    ];
    let hists: Vec<(String, tunnel_timing::LatencyHistogram)> = series
        .iter()
        .filter(|s| wanted.contains(&s.name.as_str()))
        .map(|s| Ok((s.label.clone(), s.histogram()?)))
        .collect::<Result<_>>()?;
    let ct = report
        .cyclictest
        .as_ref()
        .map(hlog_out::cyclictest_histogram)
        .transpose()?;
    let mut curves: Vec<Curve<'_>> = hists
        .iter()
        .map(|(label, h)| Curve {
            label: label.clone(),
            histogram: h,
        })
        .collect();
    if let Some(h) = &ct {
        curves.push(Curve {
            label: "cyclictest wake-up latency (same priority, interval, load)".into(),
            histogram: h,
        });
    }
    let title = format!(
        "tunnel certify: {} frames, load {:?}, {} prio {} — {}",
        report.frames,
        report.load.kind,
        report.rt.policy,
        report.rt.priority,
        report.verdict.name()
    );
    plot::write_percentile_svg(path, &title, &curves)?;
    Ok(())
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|source| CertifyError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// Runs `tunnel noise` for `seconds` at the priority and on the CPU the
/// executive obtained, and reads its figures.
fn platform_noise(
    exe: &std::path::Path,
    rt: &super::report::RtSection,
    seconds: u64,
    dir: &std::path::Path,
) -> Result<tunnel_timing::noise::NoiseFigures> {
    let path = dir.join("noise.json");
    let mut cmd = Command::new(exe);
    cmd.arg("noise")
        .arg("--duration")
        .arg(seconds.to_string())
        .arg("--report")
        .arg(&path)
        .stdout(Stdio::null());
    if rt.policy == "SCHED_FIFO" {
        cmd.arg("--priority").arg(rt.priority.to_string());
    }
    if let (StepStatus::Applied, [c]) = (&rt.affinity, rt.cpus.as_slice()) {
        cmd.arg("--cpu").arg(c.to_string());
    }
    let child = cmd.spawn().map_err(|source| CertifyError::Start {
        step: "starting tunnel noise",
        source,
    })?;
    let status = Reaped::new(child).wait_unless_stopped(Duration::from_secs(5))?;
    if !status.success() {
        return Err(CertifyError::NoiseFailed(status));
    }
    let bytes = std::fs::read(&path).map_err(|source| CertifyError::Read {
        path: path.clone(),
        source,
    })?;
    let file: tunnel_timing::noise_report::NoiseFile =
        serde_json::from_slice(&bytes).map_err(|source| CertifyError::Parse {
            what: "parsing the noise report",
            source,
        })?;
    Ok(file.figures)
}
