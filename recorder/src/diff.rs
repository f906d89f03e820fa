//! Field-by-field comparison of recorded and replayed outputs: the first
//! field whose value differs, named, with both values (floats as Rust prints
//! them, the shortest text that reads back to the same bits).

use tunnel_ipc::{CommandSample, Mode, Reason, SampleBytes, TelemetrySample};

/// One field that differs.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct FieldDifference {
    /// `command.vx_mps`, `telemetry.psi_d_rad`, ...
    pub field: String,
    /// The recorded value.
    pub recorded: String,
    /// The replayed value.
    pub replayed: String,
}

macro_rules! first_difference {
    ($what:literal, $a:expr, $b:expr, [$($f:ident),+ $(,)?]) => {{
        let (a, b) = ($a, $b);
        if a.as_bytes() == b.as_bytes() {
            None
        } else {
            let mut out = None;
            $(
                let (x, y) = (format!("{:?}", a.$f), format!("{:?}", b.$f));
                if out.is_none() && x != y {
                    out = Some(FieldDifference {
                        field: concat!($what, ".", stringify!($f)).to_string(),
                        recorded: x,
                        replayed: y,
                    });
                }
            )+
            let out = out.map(named);
            // Same printed values, other bits: a NaN's payload.
            out.or_else(|| Some(FieldDifference {
                field: concat!($what, " (a NaN payload)").to_string(),
                recorded: format!("{:02x?}", a.as_bytes()),
                replayed: format!("{:02x?}", b.as_bytes()),
            }))
        }
    }};
}

/// A difference in a reason or mode code with the names of both values
/// (`512 (startup)`); any other as it is.
fn named(d: FieldDifference) -> FieldDifference {
    let name = |text: &str| -> String {
        let code: Option<u32> = text.parse().ok();
        match (code, d.field.rsplit('.').next()) {
            (Some(c), Some("reason")) => format!("{text} ({})", Reason(c)),
            (Some(c), Some("mode")) => {
                let mode = u8::try_from(c).ok().and_then(Mode::from_code);
                format!("{text} ({})", mode.map_or("unknown mode", Mode::name))
            }
            _ => text.to_string(),
        }
    };
    FieldDifference {
        recorded: name(&d.recorded),
        replayed: name(&d.replayed),
        ..d
    }
}

/// The first field of `replayed` that differs from `recorded`, bit for bit.
///
/// ```
/// use tunnel_ipc::CommandSample;
/// use tunnel_recorder::diff::command_difference;
/// let a = CommandSample::hover(1, 2, [3, 3], 4);
/// let mut b = a;
/// assert!(command_difference(&a, &b).is_none());
/// b.vx_mps = -0.0;
/// let d = command_difference(&a, &b).unwrap();
/// assert_eq!((d.field.as_str(), d.recorded.as_str(), d.replayed.as_str()), ("command.vx_mps", "0.0", "-0.0"));
/// ```
pub fn command_difference(
    recorded: &CommandSample,
    replayed: &CommandSample,
) -> Option<FieldDifference> {
    first_difference!(
        "command",
        recorded,
        replayed,
        [
            seq,
            stamp_ns,
            scan_seqs,
            scan_stamp_ns,
            epoch,
            vx_mps,
            vy_mps,
            vz_mps,
            yaw_rate_radps,
            reason,
            mode,
            _pad,
        ]
    )
}

/// The first field of `replayed` that differs from `recorded`, bit for bit.
pub fn telemetry_difference(
    recorded: &TelemetrySample,
    replayed: &TelemetrySample,
) -> Option<FieldDifference> {
    first_difference!(
        "telemetry",
        recorded,
        replayed,
        [
            seq,
            stamp_ns,
            release_ns,
            scan_seqs,
            scan_stamp_ns,
            scan_received_ns,
            cycle_slips,
            epoch,
            record_dropped_frames,
            psi_d_rad,
            psi_cnn_rad,
            psi_geometric_rad,
            geometric_residual_m,
            forward_deviation_rad,
            free_ahead_m,
            roll_rad,
            pitch_rad,
            centre_y_m,
            centre_z_m,
            radius_m,
            vx_mps,
            vy_mps,
            vz_mps,
            yaw_rate_radps,
            pair_skew_us,
            frame_time_us,
            task_time_us,
            task_count,
            valid_points,
            vertices_before,
            vertices_after,
            reason,
            mode,
            psi_source,
            polylabel_converged,
            overrun,
            forward_held,
            wall_ahead,
            junction,
            branch,
        ]
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reason_or_mode_that_differs_is_named() {
        let a = CommandSample::hover(1, 2, [3, 3], 4);
        let mut b = a;
        b.reason = (Reason::STALE_SCAN | Reason::LIDAR_MISSING).0;
        let d = command_difference(&a, &b).unwrap();
        assert_eq!(d.field, "command.reason");
        assert!(d.recorded.starts_with(&format!("{} (", a.reason)), "{d:?}");
        assert!(
            d.replayed.contains("stale_scan") && d.replayed.contains("lidar_missing"),
            "{d:?}"
        );
        let mut c = a;
        c.mode = 7;
        let d = command_difference(&a, &c).unwrap();
        assert_eq!(
            (d.recorded.as_str(), d.replayed.as_str()),
            ("2 (hover)", "7 (unknown mode)")
        );
    }
}
