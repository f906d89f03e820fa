//! Platform noise: how often, and for how long, the calling thread is kept from running
//! while it is busy, and how much of that time the kernel charges to the thread as its own
//! CPU time (what `osnoise` measures on kernels built with it).
//!
//! A busy loop reads `CLOCK_MONOTONIC` and the thread's CPU clock back to back. A step between
//! two reads longer than the threshold is an *interruption*; the CPU clock's advance over it is
//! the part *charged* to the thread. Steal time (the hypervisor ran another guest) is not
//! charged; interrupt handling on a kernel without `IRQ_TIME_ACCOUNTING`, and exits the
//! hypervisor handles on the vCPU's own time, are. Charged interruptions are what a task's
//! CPU-time budget cannot tell apart from the task's own work, so their rate and length bound
//! what overruns the platform alone causes.
//!
//! The loop runs in frames — `busy_ns` of spinning every `period_ns` — so that it samples the
//! platform the way a cyclic executive loads it.
//!
//! ```
//! use tunnel_timing::noise::{NoiseConfig, measure};
//! let cfg = NoiseConfig { duration_ns: 20_000_000, busy_ns: 2_000_000, period_ns: 5_000_000, threshold_ns: 20_000 };
//! let r = measure(&cfg).unwrap();
//! assert!(r.busy_ns >= 8_000_000);
//! assert!(r.charged.count() <= r.interruptions.count());
//! ```

use crate::clock::{NS_PER_US, now_ns};
use crate::cputime::thread_cpu_ns;
use crate::histogram::{HistogramBounds, HistogramCreateError, LatencyHistogram};

/// How to measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NoiseConfig {
    /// Total run time, ns.
    pub duration_ns: u64,
    /// Spinning per frame, ns.
    pub busy_ns: u64,
    /// Frame period, ns (the thread sleeps for the rest).
    pub period_ns: u64,
    /// Shortest step between two reads counted as an interruption, ns.
    pub threshold_ns: u64,
}

/// Why a measurement could not run.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NoiseError {
    /// A duration is zero, or busy time exceeds the period.
    #[error("noise: need 0 < busy_ns <= period_ns, duration_ns > 0 and threshold_ns > 0")]
    Config,
    /// The histograms could not be created.
    #[error(transparent)]
    Histogram(#[from] HistogramCreateError),
}

/// How many of the longest charged interruptions a [`NoiseReport`] keeps.
pub const LONGEST: usize = 32;

/// One interruption of the busy loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Interruption {
    /// `CLOCK_MONOTONIC` at its start (the last read before it), ns.
    pub start_ns: u64,
    /// Wall length, ns.
    pub wall_ns: u64,
    /// CPU time charged to the thread over it, ns.
    pub charged_ns: u64,
}

/// The [`LONGEST`] interruptions with the most charged time seen so far, longest first.
/// Bounded: inserting never allocates and costs at most `LONGEST` comparisons.
#[derive(Debug, Clone, Default)]
pub struct Longest(heapless::Vec<Interruption, LONGEST>);

impl Longest {
    /// Offers one interruption; kept if it is among the `LONGEST` most charged.
    pub fn offer(&mut self, i: Interruption) {
        let v = &mut self.0;
        if v.is_full() {
            match v.last() {
                Some(last) if last.charged_ns < i.charged_ns => {
                    v.pop();
                }
                _ => return,
            }
        }
        let at = v
            .iter()
            .position(|k| k.charged_ns < i.charged_ns)
            .unwrap_or(v.len());
        // Cannot fail: there is room after the pop above.
        let _ = v.insert(at, i);
    }

    /// The kept interruptions, most charged first.
    pub fn as_slice(&self) -> &[Interruption] {
        &self.0
    }
}

/// What was measured.
#[derive(Debug, Clone)]
pub struct NoiseReport {
    /// Time spent spinning (the sample), ns.
    pub busy_ns: u64,
    /// Wall length of every interruption, ns.
    pub interruptions: LatencyHistogram,
    /// CPU time charged to the thread over each interruption, for those where it exceeded
    /// the threshold, ns.
    pub charged: LatencyHistogram,
    /// The charged interruptions with the most charged time, with their start times (to match
    /// against a kernel trace).
    pub longest: Longest,
}

impl NoiseReport {
    /// Interruptions longer than `us` per second of busy time (wall, charged).
    pub fn rate_above_us(&self, us: u64) -> (f64, f64) {
        let busy_s = self.busy_ns as f64 * 1e-9;
        let above = |h: &LatencyHistogram| {
            let hist = h.histogram();
            let v = us.saturating_mul(NS_PER_US);
            hist.count_between(hist.highest_equivalent(v) + 1, u64::MAX) as f64
        };
        if busy_s > 0.0 {
            (
                above(&self.interruptions) / busy_s,
                above(&self.charged) / busy_s,
            )
        } else {
            (0.0, 0.0)
        }
    }
}

/// Thresholds [`NoiseReport::figures`] reports, µs.
pub const THRESHOLDS_US: [u64; 5] = [50, 100, 200, 500, 1000];

/// Interruptions longer than `above_us`, per second of busy time.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NoiseRate {
    /// Threshold, µs.
    pub above_us: u64,
    /// Interruptions (wall) per busy second.
    pub interruptions_per_busy_s: f64,
    /// Of those, charged to the thread's CPU time, per busy second.
    pub charged_per_busy_s: f64,
}

/// A [`NoiseReport`] as numbers for reports (JSON).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NoiseFigures {
    /// Time spent spinning, s.
    pub busy_s: f64,
    /// Rates above each of [`THRESHOLDS_US`].
    pub rates: Vec<NoiseRate>,
    /// Longest interruption, µs.
    pub max_interruption_us: f64,
    /// Most CPU time charged to the thread over one interruption, µs.
    pub max_charged_us: f64,
}

impl NoiseReport {
    /// The figures of this measurement.
    pub fn figures(&self) -> NoiseFigures {
        NoiseFigures {
            busy_s: self.busy_ns as f64 * 1e-9,
            rates: THRESHOLDS_US
                .iter()
                .map(|&above_us| {
                    let (interruptions_per_busy_s, charged_per_busy_s) =
                        self.rate_above_us(above_us);
                    NoiseRate {
                        above_us,
                        interruptions_per_busy_s,
                        charged_per_busy_s,
                    }
                })
                .collect(),
            max_interruption_us: self.interruptions.max_ns() as f64 * 1e-3,
            max_charged_us: self.charged.max_ns() as f64 * 1e-3,
        }
    }
}

/// Classifies one step between two reads of both clocks (ns): its wall length if it is an
/// interruption, and the charged CPU time if that also exceeds `threshold_ns`.
pub fn classify(wall_ns: u64, cpu_ns: u64, threshold_ns: u64) -> (Option<u64>, Option<u64>) {
    if wall_ns <= threshold_ns {
        return (None, None);
    }
    (Some(wall_ns), (cpu_ns > threshold_ns).then_some(cpu_ns))
}

/// Runs the busy loop on the calling thread (set its priority and CPU first).
pub fn measure(cfg: &NoiseConfig) -> Result<NoiseReport, NoiseError> {
    measure_until(cfg, || false)
}

/// [`measure`], ending early at the first frame where `stop()` is true (a
/// signal, say); the report covers the frames run.
pub fn measure_until(
    cfg: &NoiseConfig,
    mut stop: impl FnMut() -> bool,
) -> Result<NoiseReport, NoiseError> {
    if cfg.duration_ns == 0
        || cfg.busy_ns == 0
        || cfg.busy_ns > cfg.period_ns
        || cfg.threshold_ns == 0
    {
        return Err(NoiseError::Config);
    }
    let bounds = HistogramBounds::default();
    let mut r = NoiseReport {
        busy_ns: 0,
        interruptions: LatencyHistogram::new(bounds)?,
        charged: LatencyHistogram::new(bounds)?,
        longest: Longest::default(),
    };
    let start = now_ns();
    let mut release = start;
    while release < start.saturating_add(cfg.duration_ns) && !stop() {
        let (mut w0, mut c0) = (now_ns(), thread_cpu_ns());
        let frame_start = w0;
        while w0.saturating_sub(frame_start) < cfg.busy_ns {
            let (w, c) = (now_ns(), thread_cpu_ns());
            let (wall, charged) =
                classify(w.saturating_sub(w0), c.saturating_sub(c0), cfg.threshold_ns);
            if let Some(v) = wall {
                r.interruptions.record(v);
            }
            if let Some(v) = charged {
                r.charged.record(v);
                r.longest.offer(Interruption {
                    start_ns: w0,
                    wall_ns: w.saturating_sub(w0),
                    charged_ns: v,
                });
            }
            (w0, c0) = (w, c);
        }
        r.busy_ns += w0.saturating_sub(frame_start);
        release = release.saturating_add(cfg.period_ns);
        if let Some(wait) = release.checked_sub(now_ns()) {
            std::thread::sleep(std::time::Duration::from_nanos(wait));
        }
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    #[test]
    fn longest_keeps_the_most_charged_in_order() {
        let mut l = super::Longest::default();
        let mut all = Vec::new();
        // A deterministic shuffle of 0..200 with repeats.
        for k in 0..400u64 {
            let charged = (k * 7919) % 200;
            let i = super::Interruption {
                start_ns: k,
                wall_ns: charged + 5,
                charged_ns: charged,
            };
            l.offer(i);
            all.push(charged);
        }
        all.sort_unstable_by(|a, b| b.cmp(a));
        let kept: Vec<u64> = l.as_slice().iter().map(|i| i.charged_ns).collect();
        assert_eq!(kept, all[..super::LONGEST]);
        assert!(l.as_slice().iter().all(|i| i.wall_ns == i.charged_ns + 5));
    }

    use super::*;

    #[test]
    fn steps_are_classified_by_wall_then_charged_time() {
        assert_eq!(classify(10_000, 10_000, 20_000), (None, None));
        // Held off the CPU (steal): an interruption, nothing charged.
        assert_eq!(classify(300_000, 1_000, 20_000), (Some(300_000), None));
        // Charged to the thread (interrupt handling, hypervisor exit).
        assert_eq!(
            classify(300_000, 290_000, 20_000),
            (Some(300_000), Some(290_000))
        );
        // The threshold itself is not an interruption.
        assert_eq!(classify(20_000, 20_000, 20_000), (None, None));
    }

    #[test]
    fn bad_configs_are_errors() {
        let ok = NoiseConfig {
            duration_ns: 1,
            busy_ns: 1,
            period_ns: 1,
            threshold_ns: 1,
        };
        for bad in [
            NoiseConfig {
                duration_ns: 0,
                ..ok
            },
            NoiseConfig { busy_ns: 0, ..ok },
            NoiseConfig { busy_ns: 2, ..ok },
            NoiseConfig {
                threshold_ns: 0,
                ..ok
            },
        ] {
            assert!(matches!(measure(&bad), Err(NoiseError::Config)), "{bad:?}");
        }
    }

    #[test]
    fn a_short_run_spins_its_busy_share_and_counts_consistently() {
        let cfg = NoiseConfig {
            duration_ns: 40_000_000,
            busy_ns: 1_000_000,
            period_ns: 4_000_000,
            threshold_ns: 10_000,
        };
        let r = measure(&cfg).unwrap();
        // Ten frames of 1 ms each (the loop ends at the first read past 1 ms).
        assert!(
            r.busy_ns >= 10_000_000 && r.busy_ns < 40_000_000,
            "{}",
            r.busy_ns
        );
        assert!(r.charged.count() <= r.interruptions.count());
        let (wall, charged) = r.rate_above_us(0);
        assert!(charged <= wall);
        let expect = r.interruptions.count() as f64 / (r.busy_ns as f64 * 1e-9);
        assert!(
            (wall - expect).abs() <= 1e-9 * expect.max(1.0),
            "{wall} vs {expect}"
        );
    }
}
