//! Measures release jitter of a periodic loop with the crate's RT setup, and writes a JSON
//! summary (stdout) and optionally an `.hlog` — a small stand-in for `tunnel certify` that
//! exercises only this crate.
//!
//! `cargo run --release -p tunnel-timing --example jitter -- [SECONDS] [PERIOD_US] [PRIORITY] [CPU] [HLOG]`
//! (PRIORITY / CPU: `-` for none). Defaults: 2 s, 1000 µs, no priority, no CPU, no log.

use std::time::SystemTime;

use tunnel_timing::rt::{self, RtConfig};
use tunnel_timing::{
    HistogramBounds, IntervalSeries, NS_PER_S, NS_PER_US, PeriodicRelease, now_ns,
};

fn arg<T: std::str::FromStr>(args: &[String], i: usize) -> Option<T> {
    args.get(i)
        .filter(|s| s.as_str() != "-")
        .and_then(|s| s.parse().ok())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seconds: u64 = arg(&args, 0).unwrap_or(2);
    let period_us: u64 = arg(&args, 1).unwrap_or(1_000);
    let cfg = RtConfig {
        priority: arg(&args, 2),
        cpu: arg(&args, 3),
        mlockall: true,
        required: false,
    };
    let hlog: Option<String> = arg(&args, 4);

    let report = rt::apply(&cfg)?;
    for w in &report.warnings {
        eprintln!("rt warning: {w}");
    }
    let period_ns = period_us * NS_PER_US;
    let frames = seconds * NS_PER_S / period_ns;
    let wall_start = SystemTime::now();
    let mut release = PeriodicRelease::starting_now(period_ns)?;
    let start_ns = release.next_release_ns();
    let mut jitter = IntervalSeries::new(
        HistogramBounds::default(),
        start_ns,
        NS_PER_S,
        usize::try_from(seconds.max(1))?,
    )?;
    for _ in 0..frames {
        let r = release.wait_next();
        jitter.record(r.actual_ns, r.jitter_ns());
    }
    let elapsed_ns = now_ns().saturating_sub(start_ns);
    if let Some(path) = hlog {
        let f = std::io::BufWriter::new(std::fs::File::create(&path)?);
        jitter.write_hlog(f, "release jitter (ns)", wall_start, Some("release_jitter"))?;
    }
    let out = serde_json::json!({
        "frames": release.releases(),
        "missed": release.total_missed(),
        "elapsed_s": elapsed_ns as f64 / 1e9,
        "release_jitter_us": jitter.total().summary(),
        "rt": report,
    });
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
