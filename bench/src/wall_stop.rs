//! Whether a flight has come to rest before a wall: the executive has commanded Hover
//! for a wall ahead ([`Reason::WALL_AHEAD`]) and the vehicle has stayed below
//! [`STILL_MPS`] for [`STOPPED_S`]. A flight into a dead end ends there, "stopped before
//! a wall", rather than hovering until its time limit; a stop the executive ends (the
//! reach grows again, a turn into a branch) is shorter, and the flight goes on.
//!
//! ```
//! use tunnel_bench::wall_stop::WallStop;
//! use tunnel_ipc::{Mode, Reason};
//!
//! let mut w = WallStop::default();
//! let wall = Reason::WALL_AHEAD.0;
//! assert!(!w.update(0, Some(Mode::Hover), wall, 0.05));
//! assert!(!w.update(2_900_000_000, Some(Mode::Hover), wall, 0.05));
//! assert!(w.update(3_000_000_000, Some(Mode::Hover), wall, 0.05));
//! ```

use tunnel_ipc::{Mode, Reason};

/// Below this speed the vehicle is at rest, m/s.
pub const STILL_MPS: f64 = 0.2;

/// At rest before a wall this long, the flight has stopped there, s.
pub const STOPPED_S: f64 = 3.0;

/// Since when the vehicle has been at rest before a wall.
#[derive(Debug, Clone, Copy, Default)]
pub struct WallStop {
    since_ns: Option<u64>,
}

impl WallStop {
    /// Takes the state at plant time `t_ns`: the executive's `mode` and the `reason` bits
    /// of its command, and the vehicle's speed; true once it has been at rest before a wall
    /// for [`STOPPED_S`].
    pub fn update(&mut self, t_ns: u64, mode: Option<Mode>, reason: u32, speed_mps: f64) -> bool {
        let resting = mode == Some(Mode::Hover)
            && Reason(reason).contains(Reason::WALL_AHEAD)
            && speed_mps < STILL_MPS;
        if !resting {
            self.since_ns = None;
            return false;
        }
        let since = *self.since_ns.get_or_insert(t_ns);
        t_ns.saturating_sub(since) as f64 * 1e-9 >= STOPPED_S
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    #[test]
    fn any_break_in_the_rest_starts_the_count_again() {
        let wall = Reason::WALL_AHEAD.0;
        let mut w = WallStop::default();
        assert!(!w.update(0, Some(Mode::Hover), wall, 0.0));
        assert!(!w.update(2 * S, Some(Mode::Hover), wall, 0.5)); // moving
        assert!(!w.update(4 * S, Some(Mode::Hover), wall, 0.0));
        assert!(!w.update(6 * S, Some(Mode::Degraded), wall, 0.0)); // turning into a branch
        assert!(!w.update(7 * S, Some(Mode::Hover), Reason::STALE_SCAN.0, 0.0)); // another reason
        assert!(!w.update(8 * S, Some(Mode::Hover), wall | Reason::STALE_SCAN.0, 0.0));
        assert!(w.update(11 * S, Some(Mode::Hover), wall, 0.0));
        assert!(!w.update(12 * S, None, wall, 0.0));
    }
}
