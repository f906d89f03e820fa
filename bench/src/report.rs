//! The flight report: what `tunnel fly` prints and writes as JSON.

use crate::ended_by::EndedBy;
use crate::record::FlightRecord;
use crate::row::Row;
use serde::{Deserialize, Serialize};
use tunnel_models::calibration::slope;

/// Max and RMS of a quantity.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize, PartialEq)]
pub struct MaxRms {
    /// Largest absolute value.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub max: f64,
    /// Root mean square.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub rms: f64,
}

/// Latency percentiles, µs.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize, PartialEq)]
pub struct LatencyUs {
    /// Median.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub p50: f64,
    /// 99th percentile.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub p99: f64,
    /// Largest.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub max: f64,
}

/// The JSON report of one flight.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct FlightReport {
    /// Scenario name (or mesh file).
    pub scenario: String,
    /// Constant speed of a speed trial, m/s; null when the speed law applies.
    pub speed_mps: Option<f64>,
    /// The end condition was reached.
    pub completed: bool,
    /// Contacts of the airframe with the walls (0 or 1: a contact ends the flight).
    pub collisions: u32,
    /// Distance flown along the axis (or flown, without an axis), m.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub distance_m: f64,
    /// Simulated duration, s.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub duration_s: f64,
    /// distance_m / duration_s, m/s.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub avg_speed_mps: f64,
    /// |true ψd| after take-off ([`TAKE_OFF_S`]), rad.
    pub heading_error_rad: MaxRms,
    /// The executive's ψd minus the true ψd at the instant of the sweeps it was computed
    /// on, rad.
    #[serde(default = "MaxRms::unknown")]
    pub psi_estimate_error_rad: MaxRms,
    /// Least-squares slope of the executive's ψd against the true ψd at the instant of the
    /// sweeps it was computed on, after take-off (1: the estimate neither shrinks nor
    /// stretches ψd; the loop's effective yaw gain is kψ times it); NaN when not known.
    #[serde(default = "nan_f64", deserialize_with = "super::nan::f64_or_nan")]
    pub psi_estimate_slope: f64,
    /// The same slope for the CNN's ψd, whichever estimator steered: with the geometric
    /// estimator steering, the truth does not follow the CNN's errors, so this is the CNN's
    /// own slope in flight; NaN when not known or no CNN ran.
    #[serde(default = "nan_f64", deserialize_with = "super::nan::f64_or_nan")]
    pub psi_cnn_slope: f64,
    /// Distance from the axis (lateral), after take-off, m.
    pub lateral_error_m: MaxRms,
    /// Smallest distance from the airframe's centre to a wall, m.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub min_clearance_m: f64,
    /// Laps completed (closed circuits).
    pub laps: u32,
    /// RMS distance of each lap's crossing point to the mean crossing point,
    /// at stations every 0.5 m of axis (closed circuits, ≥ 2 laps), m.
    pub lap_spread_m: Option<f64>,
    /// Frames (scans) flown.
    pub frames: u64,
    /// Executive frames in Hover.
    pub hover_frames: u64,
    /// Executive frames in Degraded.
    pub degraded_frames: u64,
    /// Executive frames with a junction in view (flown at the junction speed).
    #[serde(default)]
    pub junction_frames: u64,
    /// Task executions whose CPU time exceeded their budget in the executive
    /// (from its summary).
    pub overruns: Option<u64>,
    /// The same by task name, only the tasks that overran.
    #[serde(default)]
    pub overruns_by_task: std::collections::BTreeMap<String, u64>,
    /// Task executions whose wall time exceeded their budget while their CPU
    /// time stayed within it: the platform (a vCPU stall, preemption) kept the
    /// task from running. Evidence, not an overrun (from the executive's summary).
    #[serde(default)]
    pub stalls: Option<u64>,
    /// The longest CPU time of each task that overran, µs (how far over its
    /// budget the worst execution went).
    #[serde(default)]
    pub overrun_cpu_max_us: std::collections::BTreeMap<String, f64>,
    /// The longest run of consecutive overruns of any one task: what the
    /// watchdog compares with its K (1 means every overrun was isolated).
    #[serde(default)]
    pub max_consecutive_overruns: Option<u32>,
    /// The longest run of consecutive frames with any overrun (any task, or
    /// the frame's wall budget): the watchdog hovers when it reaches its K.
    #[serde(default)]
    pub max_consecutive_overrun_frames: Option<u32>,
    /// Every health reason the executive's telemetry gave (start-up and
    /// recovery included), by name.
    #[serde(default)]
    pub watchdog_reasons: Vec<String>,
    /// Lock-step waits of the executive that ended without a scan (the plant
    /// was late, or gone): each published Hover and left the flight's state
    /// as it was (from the executive's summary).
    #[serde(default)]
    pub data_timeouts: Option<u64>,
    /// Lock-step: scan published → its command received by the plant (wall
    /// clock). Real time: scan stamp → command sent (the command's stamp), so
    /// it includes the scan's wait for the executive's next 60 Hz frame. µs.
    pub latency_us: LatencyUs,
    /// The ψd source the executive flew with.
    pub yaw_estimator: String,
    /// Simulated seconds per wall second.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub speedup: f64,
    /// Why the flight ended.
    pub ended_by: EndedBy,
    /// Crash position (m) and time (s), if any.
    pub crash: Option<([f64; 3], f64)>,
    /// Seconds the plant's own command watchdog held position.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub plant_held_s: f64,
    /// Scans the executive did not answer in time (lock-step).
    pub unanswered_scans: u64,
    /// Speed at the last row, m/s.
    #[serde(default = "f64_nan", deserialize_with = "super::nan::f64_or_nan")]
    pub final_speed_mps: f64,
    /// The emulated flight controller (`--hil`): its counts and what it flew.
    #[serde(default)]
    pub autopilot: Option<crate::autopilot::AutopilotReport>,
    /// The MAVLink bridge's figures (`--hil`, when it stopped cleanly).
    #[serde(default)]
    pub bridge: Option<BridgeFigures>,
}

/// The figures of the bridge a hardware-in-the-loop flight reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BridgeFigures {
    /// Newest sweep's last beam (as its driver stamped it) → setpoint datagram sent, µs.
    pub scan_to_setpoint_us: tunnel_timing::PercentilesUs,
    /// Board command → setpoint datagram sent, µs.
    pub command_to_setpoint_us: tunnel_timing::PercentilesUs,
    /// Setpoints sent.
    pub setpoints_sent: u64,
    /// IMU samples the bridge published from the autopilot's.
    pub imu_samples: u64,
    /// Round trip of the TIMESYNC estimate at the end, µs.
    pub timesync_rtt_us: Option<f64>,
}

fn f64_nan() -> f64 {
    f64::NAN
}

impl MaxRms {
    /// Not measured (a report written before the quantity was).
    pub fn unknown() -> Self {
        Self {
            max: f64::NAN,
            rms: f64::NAN,
        }
    }
}

fn max_rms(values: impl Iterator<Item = f64>) -> MaxRms {
    let (mut max, mut sum2, mut n) = (0.0f64, 0.0f64, 0usize);
    for v in values.filter(|v| v.is_finite()) {
        max = max.max(v.abs());
        sum2 += v * v;
        n += 1;
    }
    MaxRms {
        max: if n > 0 { max } else { f64::NAN },
        rms: if n > 0 {
            (sum2 / n as f64).sqrt()
        } else {
            f64::NAN
        },
    }
}

fn nan_f64() -> f64 {
    f64::NAN
}

/// Lap-to-lap spread (see [`FlightReport::lap_spread_m`]).
pub fn lap_spread(rows: &[Row], lap_length_m: f64) -> Option<f64> {
    const STATION_M: f64 = 0.5;
    if !(lap_length_m.is_finite() && lap_length_m > 0.0) {
        return None;
    }
    let stations = (lap_length_m / STATION_M).ceil() as usize;
    // First crossing of each station in each lap: (lap, lateral, vertical).
    let mut crossings: Vec<Vec<(usize, f64, f64)>> = vec![Vec::new(); stations];
    for r in rows
        .iter()
        .filter(|r| r.progress_m >= 0.0 && r.s_m.is_finite())
    {
        let lap = (r.progress_m / lap_length_m).floor() as usize;
        let st = ((r.s_m / STATION_M) as usize).min(stations - 1);
        if !crossings[st].iter().any(|c| c.0 == lap) {
            crossings[st].push((lap, r.lateral_m, r.vertical_m));
        }
    }
    let (mut sum2, mut n) = (0.0, 0usize);
    for c in crossings.iter().filter(|c| c.len() >= 2) {
        let k = c.len() as f64;
        let my = c.iter().map(|x| x.1).sum::<f64>() / k;
        let mz = c.iter().map(|x| x.2).sum::<f64>() / k;
        for x in c {
            sum2 += (x.1 - my).powi(2) + (x.2 - mz).powi(2);
            n += 1;
        }
    }
    (n > 0).then(|| (sum2 / n as f64).sqrt())
}

/// The first seconds of a flight, left out of the heading, ψd and lateral
/// figures: the take-off and the turn from the start pose onto the axis
/// (the summary says so; the clearance counts every instant).
pub const TAKE_OFF_S: f64 = 1.0;

impl FlightReport {
    /// Builds the report from the plant's record.
    pub fn new(
        scenario: &str,
        speed_mps: Option<f64>,
        yaw_estimator: &str,
        lap_length_m: Option<f64>,
        rec: &FlightRecord,
        overruns: Option<u64>,
    ) -> FlightReport {
        let rows = &rec.rows;
        let duration_s = rows.last().map_or(0.0, |r| r.t_s);
        let distance_m = rows.last().map_or(0.0, |r| r.progress_m);
        let flying = || rows.iter().filter(|r| r.t_s > TAKE_OFF_S);
        let measured = rec.latency.count() > 0;
        let lat = |ns: f64| if measured { ns / 1000.0 } else { f64::NAN };
        FlightReport {
            scenario: scenario.to_string(),
            speed_mps,
            completed: rec.completed,
            collisions: u32::from(rec.crash.is_some()),
            distance_m,
            duration_s,
            avg_speed_mps: if duration_s > 0.0 {
                distance_m / duration_s
            } else {
                0.0
            },
            heading_error_rad: max_rms(flying().map(|r| r.psi_d_rad)),
            psi_estimate_error_rad: max_rms(flying().map(|r| f64::from(r.psi_est_error_rad))),
            psi_estimate_slope: slope(flying().map(|r| {
                let est = f64::from(r.psi_est_rad);
                (est - f64::from(r.psi_est_error_rad), est)
            })),
            psi_cnn_slope: slope(flying().map(|r| {
                let truth = f64::from(r.psi_est_rad) - f64::from(r.psi_est_error_rad);
                (truth, truth + f64::from(r.psi_cnn_error_rad))
            })),
            lateral_error_m: max_rms(flying().map(|r| r.lateral_m)),
            min_clearance_m: rows
                .iter()
                .map(|r| r.clearance_m)
                .fold(f64::INFINITY, f64::min),
            laps: rec.laps,
            lap_spread_m: if rec.laps >= 2 {
                lap_length_m.and_then(|l| lap_spread(rows, l))
            } else {
                None
            },
            frames: rows.len() as u64,
            hover_frames: rec.hover_frames,
            degraded_frames: rec.degraded_frames,
            junction_frames: rec.junction_frames,
            overruns,
            overruns_by_task: Default::default(),
            stalls: None,
            overrun_cpu_max_us: Default::default(),
            max_consecutive_overruns: None,
            max_consecutive_overrun_frames: None,
            watchdog_reasons: tunnel_ipc::Reason(rec.reasons)
                .names()
                .map(str::to_string)
                .collect(),
            data_timeouts: None,
            latency_us: LatencyUs {
                p50: lat(rec.latency.value_at_quantile_ns(0.5) as f64),
                p99: lat(rec.latency.value_at_quantile_ns(0.99) as f64),
                max: lat(rec.latency.max_ns() as f64),
            },
            yaw_estimator: yaw_estimator.to_string(),
            speedup: rec.speedup,
            ended_by: rec.ended_by.clone(),
            crash: rec.crash,
            plant_held_s: rec.plant_held_s,
            unanswered_scans: rec.unanswered,
            final_speed_mps: rows.last().map_or(f64::NAN, |r| r.speed_mps),
            autopilot: rec.autopilot.clone(),
            bridge: None,
        }
    }

    /// A short human-readable table.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let mut row = |k: &str, v: String| s.push_str(&format!("  {k:<22} {v}\n"));
        row("scenario", self.scenario.clone());
        row("yaw estimator", self.yaw_estimator.clone());
        row(
            "speed",
            self.speed_mps
                .map_or("speed law".into(), |v| format!("{v:.1} m/s constant")),
        );
        row(
            "completed",
            format!("{} ({})", self.completed, self.ended_by),
        );
        row("collisions", self.collisions.to_string());
        row(
            "distance",
            format!("{:.1} m in {:.1} s", self.distance_m, self.duration_s),
        );
        row("average speed", format!("{:.2} m/s", self.avg_speed_mps));
        // Without an axis there is no ψd or lateral ground truth to report.
        let unavailable = || "unavailable (no axis, or nothing flown after take-off)".to_string();
        let (h, l) = (self.heading_error_rad, self.lateral_error_m);
        row(
            "measured from",
            format!("{TAKE_OFF_S:.1} s: heading, ψd and lateral figures leave the take-off out"),
        );
        row(
            "heading error",
            if h.max.is_finite() {
                format!("max {:.3} rad, rms {:.3} rad", h.max, h.rms)
            } else {
                unavailable()
            },
        );
        let e = self.psi_estimate_error_rad;
        if e.max.is_finite() {
            row(
                "ψd estimate error",
                format!("max {:.3} rad, rms {:.3} rad", e.max, e.rms),
            );
        }
        if self.psi_estimate_slope.is_finite() {
            row(
                "ψd estimate slope",
                format!("{:.3} against the true ψd", self.psi_estimate_slope),
            );
        }
        if self.psi_cnn_slope.is_finite() {
            row(
                "CNN ψd slope",
                format!("{:.3} against the true ψd", self.psi_cnn_slope),
            );
        }
        row(
            "lateral error",
            if l.max.is_finite() {
                format!("max {:.2} m, rms {:.2} m", l.max, l.rms)
            } else {
                unavailable()
            },
        );
        row("min clearance", format!("{:.2} m", self.min_clearance_m));
        if self.laps > 0 {
            row(
                "laps",
                format!(
                    "{} (spread {})",
                    self.laps,
                    self.lap_spread_m
                        .map_or("n/a".into(), |v| format!("{v:.3} m"))
                ),
            );
        }
        row(
            "frames",
            format!(
                "{} ({} hover, {} degraded)",
                self.frames, self.hover_frames, self.degraded_frames
            ),
        );
        if self.plant_held_s > 0.0 || self.unanswered_scans > 0 {
            row(
                "plant held",
                format!(
                    "{:.2} s on its own watchdog ({} scans unanswered: no executive command)",
                    self.plant_held_s, self.unanswered_scans
                ),
            );
        }
        let by_task: Vec<String> = self
            .overruns_by_task
            .iter()
            .map(|(t, n)| format!("{t} {n}"))
            .collect();
        row(
            "overruns",
            match (self.overruns, by_task.is_empty()) {
                (None, _) => "n/a".into(),
                (Some(v), true) => v.to_string(),
                (Some(v), false) => match self.max_consecutive_overruns {
                    Some(k) => format!(
                        "{v} ({}), at most {k} in a row, {} frames in a row",
                        by_task.join(", "),
                        self.max_consecutive_overrun_frames
                            .map_or("n/a".to_string(), |f| f.to_string())
                    ),
                    None => format!("{v} ({})", by_task.join(", ")),
                },
            },
        );
        row(
            "stalls",
            self.stalls.map_or("n/a".into(), |v| {
                format!("{v} (wall time over budget, CPU time within)")
            }),
        );
        row(
            "watchdog reasons",
            if self.watchdog_reasons.is_empty() {
                "none".to_string()
            } else {
                self.watchdog_reasons.join(", ")
            },
        );
        row(
            "data timeouts",
            self.data_timeouts.map_or("n/a".into(), |v| {
                format!("{v} (waits without a scan, answered with Hover)")
            }),
        );
        let lat = self.latency_us;
        row(
            "latency",
            if lat.p50.is_finite() {
                format!(
                    "p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs",
                    lat.p50, lat.p99, lat.max
                )
            } else {
                "n/a (no command answered a scan)".to_string()
            },
        );
        row("speed-up", format!("{:.1}× real time", self.speedup));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, s: f64, progress: f64, lat: f64) -> Row {
        Row {
            t_s: t,
            position_m: [0.0; 3],
            speed_mps: 1.0,
            psi_d_rad: 0.1,
            lateral_m: lat,
            vertical_m: 0.0,
            clearance_m: 1.0,
            progress_m: progress,
            s_m: s,
            mode: Some(tunnel_ipc::Mode::Nominal),
            plant_hold: false,
            rc_m: 1.0,
            psi_est_rad: 0.1,
            psi_est_error_rad: f32::NAN,
            psi_cnn_error_rad: f32::NAN,
            reason: 0,
            command: [1.0, 0.0, 0.0, 0.0],
            epoch: 1,
            hold_reason: 0,
            fault_active: false,
        }
    }

    #[test]
    fn identical_laps_have_no_spread_and_offset_laps_do() {
        let len = 10.0;
        let mut same = Vec::new();
        let mut shifted = Vec::new();
        for lap in 0..3 {
            for k in 0..40 {
                let s = k as f64 * 0.25;
                let p = lap as f64 * len + s;
                same.push(row(p, s, p, 0.2));
                shifted.push(row(p, s, p, if lap == 1 { 0.3 } else { 0.0 }));
            }
        }
        assert!(lap_spread(&same, len).unwrap() < 1e-12);
        let spread = lap_spread(&shifted, len).unwrap();
        // Crossings 0, 0.3, 0 → mean 0.1 → deviations 0.1, 0.2, 0.1.
        let expected = ((0.01 + 0.04 + 0.01) / 3.0f64).sqrt();
        assert!((spread - expected).abs() < 1e-9, "{spread}");
    }

    #[test]
    fn estimate_slope_measures_shrinkage() {
        let pairs = (0..100).map(|i| {
            let t = (f64::from(i) - 50.0) * 0.002;
            (t, 0.65 * t - 0.001)
        });
        assert!((slope(pairs.clone()) - 0.65).abs() < 1e-9);
        let with_nan = pairs.chain([(f64::NAN, 1.0), (0.3, f64::NAN)]);
        assert!((slope(with_nan) - 0.65).abs() < 1e-9);
        assert!(slope([(0.1, 0.1); 30].into_iter()).is_nan());
        assert!(slope((0..9).map(|i| (f64::from(i), 1.0))).is_nan());
    }

    /// The table says from when the heading figures count, and shows a
    /// plant that held position on its own watchdog (a killed executive).
    #[test]
    fn the_table_names_the_take_off_left_out_and_a_plant_hold() {
        let rows = (0..120).map(|k| row(f64::from(k) / 60.0, 0.0, 0.0, 0.1));
        let rec = FlightRecord::new(rows.collect()).unwrap();
        let mut r = FlightReport::new("s", None, "cnn", None, &rec, None);
        let t = r.table();
        assert!(t.contains("measured from          1.0 s"), "{t}");
        assert!(!t.contains("plant held"), "{t}");
        (r.plant_held_s, r.unanswered_scans) = (2.78, 180);
        let t = r.table();
        assert!(
            t.contains("plant held             2.78 s") && t.contains("180 scans"),
            "{t}"
        );
    }

    #[test]
    fn max_rms_ignores_nan() {
        let m = max_rms([3.0, -4.0, f64::NAN].into_iter());
        assert_eq!(m.max, 4.0);
        assert!((m.rms - 12.5f64.sqrt()).abs() < 1e-12);
        assert!(max_rms([f64::NAN].into_iter()).max.is_nan());
    }
}
