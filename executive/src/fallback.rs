//! When the CNN gives way to the geometric estimator: on every frame where the
//! two ψd disagree beyond the watchdog's threshold, and for a set number of
//! frames after the last such frame (the watchdog's recovery), so one frame of
//! agreement does not hand the steering back to a CNN that was just wrong.

/// The fallback's hysteresis, in perception frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fallback {
    hold_frames: u32,
    left: u32,
}

impl Fallback {
    /// Holds the fallback `hold_frames` frames after the last disagreement.
    pub const fn new(hold_frames: u32) -> Self {
        Self {
            hold_frames,
            left: 0,
        }
    }

    /// One perception frame: whether the estimators disagree now; returns
    /// whether to steer on the fallback estimator this frame.
    pub fn update(&mut self, disagree: bool) -> bool {
        if disagree {
            self.left = self.hold_frames;
            return true;
        }
        let hold = self.left > 0;
        self.left = self.left.saturating_sub(1);
        hold
    }
}

#[cfg(test)]
mod tests {
    use super::Fallback;

    #[test]
    fn holds_for_the_set_frames_after_the_last_disagreement() {
        let mut f = Fallback::new(3);
        assert!(!f.update(false), "nothing to fall back from yet");
        assert!(f.update(true));
        // Three agreeing frames still on the fallback, then back.
        assert_eq!(
            [f.update(false), f.update(false), f.update(false)],
            [true; 3]
        );
        assert!(!f.update(false));
        // A new disagreement in the hold restarts it.
        assert!(f.update(true));
        assert!(f.update(false));
        assert!(f.update(true));
        assert_eq!(
            [f.update(false), f.update(false), f.update(false)],
            [true; 3]
        );
        assert!(!f.update(false));
        // No hold: only the disagreeing frames themselves.
        let mut once = Fallback::new(0);
        assert!(once.update(true));
        assert!(!once.update(false));
    }
}
