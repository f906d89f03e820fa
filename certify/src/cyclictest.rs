//! `cyclictest` (rt-tests) as the OS floor of a certification run.
//!
//! It runs one measurement thread under the same conditions as the
//! executive: the policy and priority the executive *obtained* (SCHED_FIFO at
//! its priority, or SCHED_OTHER when FIFO could not be applied), its CPU when
//! it was pinned, `mlockall` when it was locked, one frame period as interval,
//! the run's duration, under the same background load, and the executive's
//! timer slack (1 ns, inherited). `--laptop` keeps cyclictest from holding
//! `/dev/cpu_dma_latency` at 0, which the executive does not do either. Its
//! JSON output (`--json`) gives min/avg/max and the latency histogram (1 µs
//! bins, `-h`).

use super::error::{CertifyError, Result};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use tunnel_bench::child::Reaped;

/// Largest latency kept in cyclictest's histogram, µs (larger ones are overflows).
pub const HISTOGRAM_MAX_US: u64 = 100_000;

/// How to run cyclictest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CyclictestPlan {
    /// The cyclictest executable.
    pub program: PathBuf,
    /// SCHED_FIFO priority, or `None` for SCHED_OTHER.
    pub fifo_priority: Option<i32>,
    /// CPU to pin the measurement thread to.
    pub cpu: Option<usize>,
    /// Lock memory.
    pub mlockall: bool,
    /// Interval, µs.
    pub interval_us: u64,
    /// Duration, s.
    pub duration_s: u64,
}

/// cyclictest's result, as reported.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CyclictestReport {
    /// Largest wake-up latency, µs.
    pub max_us: f64,
    /// Average wake-up latency, µs.
    pub avg_us: f64,
    /// Smallest wake-up latency, µs.
    pub min_us: f64,
    /// Loops measured.
    pub cycles: u64,
    /// "SCHED_FIFO" or "SCHED_OTHER".
    pub policy: String,
    /// Priority (0 for SCHED_OTHER).
    pub priority: i32,
    /// Interval, µs.
    pub interval_us: u64,
    /// Duration, s.
    pub duration_s: u64,
    /// The command line run.
    pub command: String,
    /// Histogram of latencies: (µs, count), 1 µs bins below [`HISTOGRAM_MAX_US`].
    #[serde(skip)]
    pub histogram: Vec<(u64, u64)>,
}

impl CyclictestPlan {
    /// The arguments for this plan, writing JSON to `json`.
    pub fn args(&self, json: &Path, histfile: &Path) -> Vec<String> {
        let mut a = vec![
            "-q".to_string(),
            "-t".into(),
            "1".into(),
            "-i".into(),
            self.interval_us.to_string(),
            "-D".into(),
            self.duration_s.max(1).to_string(),
            "--laptop".into(),
            "-h".into(),
            HISTOGRAM_MAX_US.to_string(),
            format!("--histfile={}", histfile.display()),
            format!("--json={}", json.display()),
        ];
        match self.fifo_priority {
            Some(p) => a.extend(["-p".into(), p.to_string(), "--policy=fifo".into()]),
            None => a.push("--policy=other".into()),
        }
        if let Some(c) = self.cpu {
            a.extend(["-a".into(), c.to_string()]);
        }
        if self.mlockall {
            a.push("-m".into());
        }
        a
    }

    /// Runs cyclictest (blocking for `duration_s`) and parses its JSON.
    pub fn run(&self, dir: &Path) -> Result<CyclictestReport> {
        let json = dir.join("cyclictest.json");
        let hist = dir.join("cyclictest.hist");
        let args = self.args(&json, &hist);
        let mut cmd = Command::new(&self.program);
        let errors = dir.join("cyclictest.err");
        let stderr = std::fs::File::create(&errors).map_err(|source| CertifyError::Create {
            path: errors.clone(),
            source,
        })?;
        cmd.args(&args).stdout(Stdio::null()).stderr(stderr);
        // SAFETY: prctl is async-signal-safe; the measurement thread inherits
        // the timer slack the executive runs with.
        unsafe {
            std::os::unix::process::CommandExt::pre_exec(&mut cmd, || {
                libc::prctl(
                    libc::PR_SET_TIMERSLACK,
                    tunnel_timing::rt::TIMER_SLACK_NS as libc::c_ulong,
                );
                Ok(())
            });
        }
        // A signal to certify stops cyclictest too.
        let child = cmd.spawn().map_err(|source| CertifyError::Start {
            step: "running cyclictest",
            source,
        })?;
        let status = Reaped::new(child).wait_unless_stopped(std::time::Duration::from_secs(5))?;
        let command = format!("cyclictest {}", args.join(" "));
        if !status.success() {
            return Err(CertifyError::CyclictestFailed {
                command,
                status,
                stderr: std::fs::read_to_string(&errors)
                    .unwrap_or_default()
                    .trim()
                    .to_string(),
            });
        }
        let text = std::fs::read_to_string(&json).map_err(|source| CertifyError::Read {
            path: json.clone(),
            source,
        })?;
        let mut r = parse_json(&text)?;
        r.policy = if self.fifo_priority.is_some() {
            "SCHED_FIFO"
        } else {
            "SCHED_OTHER"
        }
        .into();
        r.priority = self.fifo_priority.unwrap_or(0);
        r.interval_us = self.interval_us;
        r.duration_s = self.duration_s;
        r.command = command;
        Ok(r)
    }
}

/// Parses cyclictest's `--json` output (thread 0).
pub fn parse_json(text: &str) -> Result<CyclictestReport> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|source| CertifyError::Parse {
            what: "cyclictest JSON",
            source,
        })?;
    let t = &v["thread"]["0"];
    let num = |k: &str| {
        t[k].as_f64()
            .ok_or_else(|| CertifyError::CyclictestField(k.to_string()))
    };
    let mut histogram: Vec<(u64, u64)> = t["histogram"]
        .as_object()
        .map(|m| {
            m.iter()
                .filter_map(|(k, c)| Some((k.parse::<u64>().ok()?, c.as_u64()?)))
                .collect()
        })
        .unwrap_or_default();
    histogram.sort_unstable();
    Ok(CyclictestReport {
        max_us: num("max")?,
        avg_us: num("avg")?,
        min_us: num("min")?,
        cycles: num("cycles")? as u64,
        policy: String::new(),
        priority: 0,
        interval_us: 0,
        duration_s: 0,
        command: String::new(),
        histogram,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_cyclictest_json() {
        let text = r#"{"thread": {"0": {"histogram": {"26": 1, "30": 3}, "cycles": 4,
                      "min": 26, "max": 31, "avg": 29.5, "cpu": 0, "node": 0}}}"#;
        let r = parse_json(text).unwrap();
        assert_eq!(
            (r.min_us, r.avg_us, r.max_us, r.cycles),
            (26.0, 29.5, 31.0, 4)
        );
        assert_eq!(r.histogram, vec![(26, 1), (30, 3)]);
        assert!(parse_json("{}").is_err());
    }

    #[test]
    fn arguments_follow_the_executive_setup() {
        let plan = CyclictestPlan {
            program: "cyclictest".into(),
            fifo_priority: Some(80),
            cpu: Some(1),
            mlockall: true,
            interval_us: 16_667,
            duration_s: 60,
        };
        let a = plan
            .args(Path::new("/t/c.json"), Path::new("/t/c.hist"))
            .join(" ");
        for want in [
            "-p 80 --policy=fifo",
            "-i 16667",
            "-D 60",
            "-a 1",
            "-m",
            "--json=/t/c.json",
        ] {
            assert!(a.contains(want), "{a} lacks {want}");
        }
        let plan = CyclictestPlan {
            fifo_priority: None,
            cpu: None,
            mlockall: false,
            ..plan
        };
        let a = plan
            .args(Path::new("/t/c.json"), Path::new("/t/c.hist"))
            .join(" ");
        assert!(
            a.contains("--policy=other") && !a.contains("-p ") && !a.contains("-a "),
            "{a}"
        );
    }
}
