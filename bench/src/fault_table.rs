//! The fault campaign's table: one row per fault, as text for the terminal, Markdown for
//! the results document and JSON (through serde) for tests and tools.

use crate::campaign::FaultResult;
use crate::fault_expect::Thresholds;

/// The whole campaign's report.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CampaignReport {
    /// The course flown.
    pub scenario: String,
    /// Simulated time of injection, s.
    pub at_s: f64,
    /// Simulated time flown after it, s.
    pub observe_s: f64,
    /// Lock-step or real time.
    pub release: String,
    /// The executive's scheduling as it reported it (first flight with a summary).
    pub executive_policy: String,
    /// Whether the executive ran SCHED_FIFO (the CPU hog's premise).
    pub executive_sched_fifo: bool,
    /// Thresholds of the detection rules.
    pub thresholds: Thresholds,
    /// One result per fault.
    pub faults: Vec<FaultResult>,
    /// Faults that passed.
    pub passed: usize,
    /// Faults that failed.
    pub failed: usize,
}

impl CampaignReport {
    /// The report of `faults`.
    pub fn new(
        scenario: &str,
        at_s: f64,
        observe_s: f64,
        release: &str,
        thresholds: Thresholds,
        faults: Vec<FaultResult>,
    ) -> Self {
        let policy = faults
            .iter()
            .find_map(|f| f.executive_policy.clone())
            .unwrap_or_else(|| "unknown".into());
        let passed = faults.iter().filter(|f| f.verdict.pass).count();
        Self {
            scenario: scenario.into(),
            at_s,
            observe_s,
            release: release.into(),
            executive_sched_fifo: policy.starts_with("SCHED_FIFO"),
            executive_policy: policy,
            thresholds,
            failed: faults.len() - passed,
            passed,
            faults,
        }
    }

    /// The table's cells, header first.
    fn cells(&self) -> Vec<[String; 9]> {
        let head = [
            "fault",
            "expected",
            "mode",
            "frames",
            "reason",
            "coll.",
            "min clr m",
            "verdict",
            "why",
        ]
        .map(String::from);
        let mut v = vec![head];
        for f in &self.faults {
            let r = &f.verdict;
            let opt = |o: Option<String>| o.unwrap_or_else(|| "—".into());
            v.push([
                f.fault.to_string(),
                f.expected.clone(),
                r.mode_reached.unwrap_or("—").to_string(),
                opt(r.frames.map(|n| n.to_string())),
                r.reason.clone(),
                opt(r.collisions.map(|n| n.to_string())),
                opt(r.min_clearance_m.map(|m| format!("{m:.2}"))),
                if r.pass { "PASS" } else { "FAIL" }.to_string(),
                r.failures.join("; "),
            ]);
        }
        v
    }

    /// A short preamble: course, injection, the executive's scheduling.
    fn preamble(&self) -> String {
        let hog = if self.executive_sched_fifo {
            ""
        } else {
            " — the executive did not run SCHED_FIFO, so the CPU hog only competes with it"
        };
        format!(
            "{} ({}), fault at {:.1} s, observed {:.1} s after; executive: {}{hog}; {} passed, {} failed",
            self.scenario,
            self.release,
            self.at_s,
            self.observe_s,
            self.executive_policy,
            self.passed,
            self.failed
        )
    }

    /// Aligned text for the terminal.
    pub fn text(&self) -> String {
        let cells = self.cells();
        let mut widths = [0usize; 9];
        for row in &cells {
            for (w, c) in widths.iter_mut().zip(row) {
                *w = (*w).max(c.chars().count());
            }
        }
        let mut out = format!("{}\n", self.preamble());
        for row in &cells {
            let line: Vec<String> = row
                .iter()
                .zip(widths)
                .map(|(c, w)| format!("{c:<w$}"))
                .collect();
            out.push_str(line.join("  ").trim_end());
            out.push('\n');
        }
        out
    }

    /// A Markdown table.
    pub fn markdown(&self) -> String {
        let cells = self.cells();
        let mut out = format!("{}\n\n", self.preamble());
        for (i, row) in cells.iter().enumerate() {
            out.push_str(&format!("| {} |\n", row.join(" | ")));
            if i == 0 {
                out.push_str(&format!("|{}\n", "---|".repeat(row.len())));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fault_expect::Verdict;

    fn result(fault: &'static str, pass: bool) -> FaultResult {
        FaultResult {
            fault,
            expected: "hover (stale_scan)".into(),
            verdict: Verdict {
                mode_reached: Some("hover"),
                frames: Some(3),
                reason: "stale_scan".into(),
                collisions: Some(0),
                min_clearance_m: Some(1.234),
                pass,
                failures: if pass { vec![] } else { vec!["late".into()] },
            },
            executive_policy: Some("SCHED_FIFO 80 on CPUs [1]".into()),
        }
    }

    fn report() -> CampaignReport {
        let th = Thresholds {
            stale_scan_frames: 2,
            stale_imu_frames: 3,
            overrun_frames: 3,
            command_timeout_frames: 15,
        };
        let faults = vec![result("scans-stop", true), result("imu-stops", false)];
        CampaignReport::new("double-s", 2.0, 3.0, "lock-step", th, faults)
    }

    #[test]
    fn the_report_counts_and_shows_each_verdict() {
        let r = report();
        assert_eq!((r.passed, r.failed), (1, 1));
        assert!(r.executive_sched_fifo);
        let md = r.markdown();
        assert_eq!(md.lines().filter(|l| l.starts_with('|')).count(), 4);
        assert!(
            md.contains("| imu-stops |") && md.contains("| FAIL | late |"),
            "{md}"
        );
        let text = r.text();
        assert!(text.contains("1.23") && text.contains("PASS"), "{text}");
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!(json["faults"][1]["pass"], false);
        assert_eq!(json["faults"][0]["frames"], 3);
    }
}
