//! The range of every configuration key ([`Config::validate`]): each section
//! in turn, the error naming the key as `section.key: why`. A range keeps
//! the watchdog meaningful: no value may switch a check off (a threshold
//! nothing reaches, a budget nothing exceeds) or make the executive hover
//! forever (a control step that can never be taken). Upper bounds are
//! justified where they are set.

use crate::config::{Config, ConfigError, Estimator, LidarMount};
use crate::table::TABLE;
use tunnel_tasks::control::ControlConfigError;
use tunnel_tasks::key_error::KeyError;
use tunnel_tasks::polylabel::MAX_PROBED_CELLS;

/// Every section of `c`, in file order.
pub(crate) fn config(c: &Config) -> Result<(), ConfigError> {
    frame(c)?;
    estimator(c)?;
    c.attitude.validate().map_err(key_error)?;
    c.section.validate().map_err(key_error)?;
    geometry(c)?;
    control(c)?;
    c.forward.validate().map_err(key_error)?;
    c.ahead.validate().map_err(key_error)?;
    c.junction.validate().map_err(key_error)?;
    c.multi_scan.validate().map_err(key_error)?;
    health(c)?;
    c.envelope.validate().map_err(key_error)?;
    budgets(c)?;
    lidar("top", &c.lidar.top)?;
    lidar("bottom", &c.lidar.bottom)?;
    pair_skew(c)?;
    ipc(c)?;
    c.rt.validate().map_err(|e| {
        let key = match e {
            tunnel_timing::RtConfigError::Priority(_) => "rt.priority",
            tunnel_timing::RtConfigError::Cpu(_) => "rt.cpu",
        };
        // RtConfigError's message starts with its key already.
        let text = e.to_string();
        let why = text.split_once(": ").map_or(text.as_str(), |(_, w)| w);
        invalid(key, why)
    })
}

/// A section's own range error as the configuration's.
fn key_error(e: KeyError) -> ConfigError {
    invalid(&e.dotted_key(), e.why)
}

pub(crate) fn invalid(key: &str, why: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        key: key.to_string(),
        why: why.into(),
    }
}

/// `v` is finite and within `lo..=hi`.
fn within<T: Into<f64>>(v: T, lo: f64, hi: f64) -> bool {
    let v = v.into();
    v.is_finite() && v >= lo && v <= hi
}

/// `[frame]`. rate ≤ 1000 Hz (a frame of the whole table takes ~1 ms);
/// data timeout ≤ 30 periods (0.5 s at 60 Hz: a dead plant must end in Hover
/// that soon, whatever the rate).
fn frame(c: &Config) -> Result<(), ConfigError> {
    let f = &c.frame;
    if !within(f.rate_hz, 1.0, 1000.0) {
        return Err(invalid("frame.rate_hz", "must be within 1..=1000 Hz"));
    }
    if !within(f.data_timeout_periods, 0.5, 30.0) {
        return Err(invalid(
            "frame.data_timeout_periods",
            "must be within 0.5..=30 periods",
        ));
    }
    if u64::from(f.scan_phase_offset_us) * 1000 >= f.period_ns() {
        return Err(invalid(
            "frame.scan_phase_offset_us",
            "must be shorter than one frame period",
        ));
    }
    Ok(())
}

/// `[estimator]`: the truth flies alone; the CNN needs a weights file name.
fn estimator(c: &Config) -> Result<(), ConfigError> {
    let e = &c.estimator;
    if e.primary == Estimator::Truth && e.cross_check {
        return Err(invalid(
            "estimator.cross_check",
            "the truth estimator has nothing to cross-check (set it false)",
        ));
    }
    if e.uses_cnn() && e.weights.as_os_str().is_empty() {
        return Err(invalid(
            "estimator.weights",
            "the CNN needs its safetensors file",
        ));
    }
    Ok(())
}

/// `[geometry]`. ε ≤ 0.5 m: a coarser simplification moves the walls of a
/// 1 m tunnel by half its radius; precision ≤ 0.2 m: circle C known to less
/// than half the 0.4 m margin of rsc over the half span is no safety circle.
fn geometry(c: &Config) -> Result<(), ConfigError> {
    let g = &c.geometry;
    if !within(g.epsilon_m, 0.0, 0.5) || g.epsilon_m == 0.0 {
        return Err(invalid("geometry.epsilon_m", "must be within (0, 0.5] m"));
    }
    if !within(g.precision_m, 0.0, 0.2) || g.precision_m == 0.0 {
        return Err(invalid("geometry.precision_m", "must be within (0, 0.2] m"));
    }
    if g.max_cells < 16 || g.max_cells > MAX_PROBED_CELLS {
        return Err(invalid(
            "geometry.max_cells",
            format!("must be within 16..={MAX_PROBED_CELLS}"),
        ));
    }
    Ok(())
}

/// `[control]`: the controller's own ranges, then what depends on the frame
/// rate. Gains k·T ≤ 0.5 per frame period T (a first-order loop sampled at
/// T oscillates from k·T = 1 and diverges from 2). max_dt_s at least
/// min(2 periods, 0.1 s): the frame's control step is the time since the
/// last frame, at most 0.1 s, and one slipped frame must not reject it (a
/// shorter bound rejects every step and hovers forever).
fn control(c: &Config) -> Result<(), ConfigError> {
    c.control.validate().map_err(control_key)?;
    let k = &c.control;
    let period_s = c.frame.period_ns() as f64 * 1e-9;
    let max_gain = 0.5 / period_s;
    for (key, gain) in [("k_psi", k.k_psi), ("ky", k.ky), ("kz", k.kz)] {
        if f64::from(gain) > max_gain {
            return Err(invalid(
                &format!("control.{key}"),
                format!("must be at most 0.5 / frame period = {max_gain:.1} /s"),
            ));
        }
    }
    let min_dt_s = (2.0 * period_s).min(0.1);
    if f64::from(k.max_dt_s) < min_dt_s - 1e-9 {
        return Err(invalid(
            "control.max_dt_s",
            format!(
                "must be at least min(2 frame periods, 0.1 s) = {min_dt_s:.4} s, or every control step is rejected"
            ),
        ));
    }
    Ok(())
}

fn control_key(e: ControlConfigError) -> ConfigError {
    let key = match e {
        ControlConfigError::NotFiniteNonNegative(k)
        | ControlConfigError::ZeroLimit(k)
        | ControlConfigError::AboveBound(k, _) => k,
        ControlConfigError::ZeroSafetyRadius => "rsc_m",
        ControlConfigError::SpeedOrder => "vmin_mps",
        ControlConfigError::Threshold => "th",
    };
    invalid(&format!("control.{key}"), e.to_string())
}

/// `[health]`: the watchdog's own ranges, then what ties it to the other
/// sections: the degraded speed within vmax, the half span within rsc (the
/// safety circle holds the airframe), and no more points asked for than the
/// two LiDARs have beams.
fn health(c: &Config) -> Result<(), ConfigError> {
    let h = &c.health;
    h.validate().map_err(key_error)?;
    if f64::from(h.degraded_speed_mps) > f64::from(c.control.vmax_mps) {
        return Err(invalid(
            "health.degraded_speed_mps",
            "must not exceed control.vmax_mps",
        ));
    }
    if h.half_span_m > c.control.rsc_m {
        return Err(invalid(
            "health.half_span_m",
            "must not exceed control.rsc_m (the safety circle holds the airframe)",
        ));
    }
    let beams = u64::from(c.lidar.top.beams) + u64::from(c.lidar.bottom.beams);
    if u64::from(h.min_points) > beams {
        return Err(invalid(
            "health.min_points",
            "must not exceed the beams of both LiDARs (it could never be met)",
        ));
    }
    Ok(())
}

/// `[budgets]`: every budget at least 1 µs; a task's within the frame's (a
/// larger one could never be the one that overruns), the frame's within the
/// period.
fn budgets(c: &Config) -> Result<(), ConfigError> {
    let b = &c.budgets;
    if b.frame_us == 0 {
        return Err(invalid("budgets.frame_us", "must be at least 1 µs"));
    }
    if u64::from(b.frame_us) * 1000 > c.frame.period_ns() {
        return Err(invalid(
            "budgets.frame_us",
            "must not exceed the frame period",
        ));
    }
    for (i, t) in TABLE.iter().enumerate() {
        let us = b.task_us_at(i).unwrap_or(0);
        if us == 0 || us > b.frame_us {
            return Err(invalid(
                &format!("budgets.{}", t.budget_key()),
                "must be within 1 µs..=budgets.frame_us",
            ));
        }
    }
    Ok(())
}

/// `[lidar.top]`, `[lidar.bottom]`. The sweep covers at most one turn;
/// range_max ≤ 200 m (beyond any LiDAR of this class: a larger one would
/// accept readings no sensor makes); the mount within 1 m of the body
/// origin (on the airframe); a sweep rate within 1..=200 Hz (the LiDARs of
/// this class turn at 5–50 Hz).
fn lidar(name: &str, m: &LidarMount) -> Result<(), ConfigError> {
    let key = |k: &str| format!("lidar.{name}.{k}");
    if m.beams < 3 || m.beams as usize > tunnel_ipc::MAX_BEAMS {
        return Err(invalid(
            &key("beams"),
            format!("must be within 3..={}", tunnel_ipc::MAX_BEAMS),
        ));
    }
    if !within(m.angle_min_deg, -180.0, 180.0) {
        return Err(invalid(
            &key("angle_min_deg"),
            "must be within -180..=180 degrees",
        ));
    }
    let sweep_deg = f64::from(m.angle_increment_deg) * f64::from(m.beams);
    if !(within(m.angle_increment_deg, 0.0, 360.0) && m.angle_increment_deg > 0.0)
        || sweep_deg > 360.0 + 1e-3
    {
        return Err(invalid(
            &key("angle_increment_deg"),
            "must be a positive angle, beams × increment at most 360 degrees",
        ));
    }
    if !within(m.tilt_deg, -89.999, 89.999) {
        return Err(invalid(
            &key("tilt_deg"),
            "must be within (-90, 90) degrees",
        ));
    }
    if !within(m.range_min_m, 0.0, 200.0) {
        return Err(invalid(&key("range_min_m"), "must be within 0..=200 m"));
    }
    if !within(m.range_max_m, 0.0, 200.0) {
        return Err(invalid(&key("range_max_m"), "must be within 0..=200 m"));
    }
    if m.range_max_m <= m.range_min_m {
        return Err(invalid(
            &key("range_min_m"),
            format!("must be below range_max_m ({} m)", m.range_max_m),
        ));
    }
    if !(within(m.rate_hz, 1.0, 200.0)) {
        return Err(invalid(&key("rate_hz"), "must be within 1..=200 Hz"));
    }
    if m.mount_offset_m.iter().any(|v| !within(*v, -1.0, 1.0)) {
        return Err(invalid(
            &key("mount_offset_m"),
            "each coordinate must be within -1..=1 m (on the airframe)",
        ));
    }
    Ok(())
}

/// `lidar.max_pair_skew_ms`: within 0.1 ms and `health.max_scan_age_ms` (a
/// pair further apart than the oldest scan the frame takes could never be
/// fresh).
fn pair_skew(c: &Config) -> Result<(), ConfigError> {
    let skew = c.lidar.max_pair_skew_ms;
    if !(skew >= 0.1 && skew <= c.health.max_scan_age_ms) {
        return Err(invalid(
            "lidar.max_pair_skew_ms",
            "must be within 0.1 ms..=health.max_scan_age_ms",
        ));
    }
    Ok(())
}

/// `[ipc]`: a valid service prefix; a root path, when set, absolute.
fn ipc(c: &Config) -> Result<(), ConfigError> {
    tunnel_ipc::service_name(&c.ipc.prefix, "x")
        .map_err(|e| invalid("ipc.prefix", e.to_string()))?;
    if c.ipc.root_path.as_ref().is_some_and(|p| !p.is_absolute()) {
        return Err(invalid("ipc.root_path", "must be an absolute path"));
    }
    Ok(())
}
