//! The lines `tunnel replay` prints: what was replayed and how the file ends,
//! what its summary lists and what was left out, the keys `--config` changed,
//! and the differences — only those that exist.

use super::replay_config::KeyChange;
use std::fmt::Write;
use std::path::Path;
use tunnel_recorder::replay::{Largest, Outcome, ReplayReport};
use tunnel_recorder::scan::End;

/// The replay's outcome in a few lines.
pub fn summary(
    path: &Path,
    r: &ReplayReport,
    config: Option<&Path>,
    changes: &[KeyChange],
) -> String {
    let mut s = format!(
        "{}: {} steps, {} frames replayed{}",
        path.display(),
        r.steps,
        r.frames,
        ending(r.end)
    );
    if let Some(l) = r.listed {
        let _ = write!(
            s,
            "\nits summary lists {} steps, {} frames in {} chunks",
            l.steps, l.frames, l.chunks
        );
    }
    for d in &r.damage {
        let _ = write!(s, "\nrecording corrupt: {d}");
    }
    if r.frames_not_replayed > 0 {
        let _ = write!(
            s,
            "\nnot replayed: {} frames after the first damaged record (the executive's state past a lost chunk is unknown)",
            r.frames_not_replayed
        );
    }
    if let Some(p) = config {
        s += &config_lines(p, changes);
    }
    s += &differences(r);
    s
}

/// How the file ends, after the counts.
fn ending(end: Option<End>) -> String {
    match end {
        Some(End::CutShort {
            offset,
            mid_record: true,
        }) => format!(
            " (the file was cut short: it ends at byte {offset} inside a record, read to its last whole chunk)"
        ),
        Some(End::CutShort { offset, .. }) => format!(
            " (the file was cut short: it ends at byte {offset} after a whole record, before its summary)"
        ),
        _ => String::new(),
    }
}

/// The keys `--config` changed from the recording.
fn config_lines(path: &Path, changes: &[KeyChange]) -> String {
    if changes.is_empty() {
        return format!(
            "\n--config {}: changes no key from the recorded configuration",
            path.display()
        );
    }
    let mut s = format!(
        "\n--config {}: changes {} key(s) from the recorded configuration:",
        path.display(),
        changes.len()
    );
    let shown = |v: &str| {
        if v.is_empty() {
            "unset".to_string()
        } else {
            v.to_string()
        }
    };
    for c in changes {
        let _ = write!(
            s,
            "\n  {}: recorded {}, replayed {}",
            c.key,
            shown(&c.recorded),
            shown(&c.replayed)
        );
    }
    s
}

/// Identical (the whole recording, or the frames replayed of a part), or
/// the differences that exist.
fn differences(r: &ReplayReport) -> String {
    if r.first_difference.is_none() {
        return match (r.outcome, r.frames) {
            (_, 0) => String::new(),
            (Outcome::Identical, _) => {
                "\nidentical: every command and telemetry field, bit for bit".into()
            }
            (_, n) => format!(
                "\nthe {n} frames replayed are identical: every command and telemetry field, bit for bit"
            ),
        };
    }
    let d = &r.decisions;
    let mut s = String::new();
    match d.first_frame {
        Some(f) => {
            let _ = write!(
                s,
                "\ncommands differing: {} (first at frame {f}); modes differing: {}\nmodes (nominal, degraded, hover): recorded {:?}, replayed {:?}",
                d.differing_commands, d.differing_modes, d.recorded_modes, d.replayed_modes
            );
        }
        None => {
            s += "\ndecisions identical: no command's mode, reasons, velocities or yaw rate differ"
        }
    }
    for (name, l) in [
        ("vx_mps", d.vx_mps),
        ("vy_mps", d.vy_mps),
        ("vz_mps", d.vz_mps),
        ("yaw_rate_radps", d.yaw_rate_radps),
        ("psi_d_rad", d.psi_d_rad),
    ] {
        s += &largest(name, &l);
    }
    if let Some(f) = &r.first_difference {
        let _ = write!(
            s,
            "\nfirst field differing: frame {}: {}: recorded {}, replayed {}",
            f.frame, f.field.field, f.field.recorded, f.field.replayed
        );
    }
    s
}

/// The largest difference of one value, if there is one.
fn largest(name: &str, l: &Largest) -> String {
    if l.difference > 0.0 {
        format!(
            "\nlargest {name} difference {} at frame {} (recorded {}, replayed {})",
            l.difference, l.frame, l.recorded, l.replayed
        )
    } else {
        String::new()
    }
}
