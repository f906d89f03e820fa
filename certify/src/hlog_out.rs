//! HdrHistogram interval logs (`--hlog DIR`): one `.hlog` per measured
//! quantity, one interval histogram per second of the run (values in ns,
//! tagged with the quantity's name), readable by the HdrHistogram log tools
//! (`HistogramLogProcessor -i release_jitter.hlog -outputValueUnitRatio 1000`
//! prints µs). cyclictest's histogram becomes a one-interval `cyclictest.hlog`.

use super::analysis::Series;
use super::cyclictest::CyclictestReport;
use super::error::{CertifyError, Result};
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};
use tunnel_timing::{HistogramBounds, HlogWriter, LatencyHistogram, NS_PER_S, NS_PER_US};

/// Length of one interval of the logs.
pub const INTERVAL_NS: u64 = NS_PER_S;

/// The wall-clock time of CLOCK_MONOTONIC `mono_ns` (for the logs' StartTime).
pub fn wall_time_of(mono_ns: u64) -> SystemTime {
    let now_mono = tunnel_timing::now_ns();
    let now_wall = SystemTime::now();
    if mono_ns <= now_mono {
        now_wall - Duration::from_nanos(now_mono - mono_ns)
    } else {
        now_wall + Duration::from_nanos(mono_ns - now_mono)
    }
}

/// Writes `series.hlog` in `dir` with intervals of [`INTERVAL_NS`] from
/// `start_ns` (CLOCK_MONOTONIC) up to the last sample.
pub fn write_series(
    dir: &Path,
    s: &Series,
    start_ns: u64,
    wall_start: SystemTime,
) -> Result<PathBuf> {
    let path = dir.join(format!("{}.hlog", s.name));
    let file = std::fs::File::create(&path).map_err(|source| CertifyError::Create {
        path: path.clone(),
        source,
    })?;
    let comment = format!("tunnel certify: {}, ns", s.label);
    let mut w = HlogWriter::new(BufWriter::new(file), &comment, wall_start)?;
    let mut h = LatencyHistogram::new(HistogramBounds::default())?;
    let mut samples = s.samples.clone();
    samples.sort_unstable_by_key(|&(t, _)| t);
    let last = samples
        .last()
        .map_or(0, |&(t, _)| t.saturating_sub(start_ns) / INTERVAL_NS);
    let mut next = samples.iter().peekable();
    for k in 0..=last {
        h.reset();
        let end = start_ns + (k + 1) * INTERVAL_NS;
        while let Some(&&(t, v)) = next.peek() {
            if t >= end && k < last {
                break;
            }
            h.record(v);
            next.next();
        }
        w.write_interval(
            &h,
            Duration::from_nanos(k * INTERVAL_NS),
            Duration::from_nanos(INTERVAL_NS),
            Some(&s.name),
        )?;
    }
    w.into_inner();
    Ok(path)
}

/// Writes cyclictest's latency histogram as `cyclictest.hlog` (one interval
/// covering its whole run; values in ns at cyclictest's 1 µs resolution).
pub fn write_cyclictest(
    dir: &Path,
    c: &CyclictestReport,
    wall_start: SystemTime,
) -> Result<PathBuf> {
    let path = dir.join("cyclictest.hlog");
    let file = std::fs::File::create(&path).map_err(|source| CertifyError::Create {
        path: path.clone(),
        source,
    })?;
    let comment = format!(
        "tunnel certify: cyclictest wake-up latency, ns ({})",
        c.command
    );
    let mut w = HlogWriter::new(BufWriter::new(file), &comment, wall_start)?;
    let h = cyclictest_histogram(c)?;
    w.write_interval(
        &h,
        Duration::ZERO,
        Duration::from_secs(c.duration_s.max(1)),
        Some("cyclictest"),
    )?;
    w.into_inner();
    Ok(path)
}

/// cyclictest's histogram as a [`LatencyHistogram`] (ns); overflows beyond its
/// histogram range are recorded at its max.
pub fn cyclictest_histogram(c: &CyclictestReport) -> Result<LatencyHistogram> {
    let mut h = LatencyHistogram::new(HistogramBounds::default())?;
    let mut n = 0u64;
    for &(us, count) in &c.histogram {
        for _ in 0..count {
            h.record(us * NS_PER_US);
        }
        n += count;
    }
    for _ in n..c.cycles {
        h.record((c.max_us * NS_PER_US as f64) as u64);
    }
    Ok(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_partition_the_samples() {
        let dir = std::env::temp_dir().join(format!("hlog-out-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let start = 5 * NS_PER_S;
        let s = Series {
            name: "x".into(),
            label: "x".into(),
            samples: (0..300u64)
                .map(|i| (start + i * NS_PER_S / 100, 1_000 + i))
                .collect(),
        };
        let p = write_series(&dir, &s, start, SystemTime::now()).unwrap();
        let log = tunnel_timing::read_hlog(&std::fs::read(&p).unwrap()).unwrap();
        assert_eq!(log.intervals.len(), 3);
        assert!(log.intervals.iter().all(|i| i.histogram.len() == 100));
        assert_eq!(log.intervals[1].tag.as_deref(), Some("x"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
