//! Interval logs written by tunnel-timing read back through HdrHistogram's interval log
//! reader with the same counts, tags and timestamps.

use std::time::{Duration, SystemTime, UNIX_EPOCH};

use tunnel_timing::{
    HistogramBounds, HlogWriter, IntervalSeries, LatencyHistogram, NS_PER_S, read_hlog,
};

#[test]
fn written_log_reads_back_with_same_counts() {
    let start = UNIX_EPOCH + Duration::from_secs(1_800_000_000);
    let mut w = HlogWriter::new(Vec::new(), "tunnel certify: release jitter (ns)", start).unwrap();
    let mut originals = Vec::new();
    for k in 0..3u64 {
        let mut h = LatencyHistogram::new(HistogramBounds::default()).unwrap();
        for i in 0..(1_000 * (k + 1)) {
            h.record(1_000 + i * 37 + k * 1_000_000);
        }
        w.write_interval(
            &h,
            Duration::from_secs(k),
            Duration::from_secs(1),
            Some("jitter"),
        )
        .unwrap();
        originals.push(h);
    }
    let bytes = w.into_inner();
    let text = String::from_utf8(bytes.clone()).unwrap();
    assert!(text.starts_with("#tunnel certify"));
    assert!(text.contains("#[Histogram log format version 1.3]"));
    assert!(text.contains("\"StartTimestamp\",\"Interval_Length\""));

    let file = read_hlog(&bytes).unwrap();
    assert_eq!(file.start_time, Some(Duration::from_secs(1_800_000_000)));
    assert_eq!(file.base_time, Some(Duration::from_secs(1_800_000_000)));
    assert_eq!(file.intervals.len(), 3);
    for (k, (iv, orig)) in file.intervals.iter().zip(&originals).enumerate() {
        assert_eq!(iv.tag.as_deref(), Some("jitter"));
        assert_eq!(iv.start, Duration::from_secs(k as u64));
        assert_eq!(iv.duration, Duration::from_secs(1));
        assert_eq!(iv.histogram.len(), orig.count());
        assert_eq!(iv.histogram.max(), orig.max_ns());
        assert_eq!(
            iv.histogram.value_at_quantile(0.99),
            orig.value_at_quantile_ns(0.99)
        );
        assert!((iv.max - orig.max_ns() as f64).abs() < 1.0);
        // Bucket for bucket identical.
        let a: Vec<_> = iv
            .histogram
            .iter_recorded()
            .map(|v| (v.value_iterated_to(), v.count_at_value()))
            .collect();
        let b: Vec<_> = orig
            .histogram()
            .iter_recorded()
            .map(|v| (v.value_iterated_to(), v.count_at_value()))
            .collect();
        assert_eq!(a, b);
    }
}

#[test]
fn interval_series_writes_only_used_intervals() {
    let t0 = 5 * NS_PER_S;
    let mut s = IntervalSeries::new(HistogramBounds::default(), t0, NS_PER_S, 10).unwrap();
    for i in 0..300u64 {
        // 100 samples in each of the first three seconds.
        s.record(t0 + (i / 100) * NS_PER_S + i, 10_000 + i);
    }
    let bytes = s
        .write_hlog(Vec::new(), "frame time (ns)", SystemTime::now(), None)
        .unwrap();
    let file = read_hlog(&bytes).unwrap();
    assert_eq!(file.intervals.len(), 3);
    let total: u64 = file.intervals.iter().map(|iv| iv.histogram.len()).sum();
    assert_eq!(total, s.total().count());
    assert!(
        file.intervals
            .iter()
            .all(|iv| iv.histogram.len() == 100 && iv.tag.is_none())
    );
}
