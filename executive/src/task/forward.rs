//! The forward task: the ψd chosen for this scan is held against the heading
//! of travel (`tunnel_tasks::forward`), with the gyro's integrated yaw and the
//! distance flown since the previous scan ([`super::FrameData::scan_travelled_m`]).
//! A refused ψd is replaced by the one along that heading, and the frame flies
//! Degraded (`HEADING_HELD`). Openings beside the UAV are junctions
//! (`tunnel_tasks::junction`): while one is in view the speed is limited, and
//! the opening of the branch in force ([`super::FrameData::branch`]: the
//! newest command, else the configured one) becomes the heading of travel, which the
//! frame steers on until the junction is out of view. A junction makes ψd
//! ambiguous (the fit sees two passages, the CNN was trained on one), so
//! while one is in view its heading also stands in for a ψd that no
//! estimator could give ([`PsiSource::Heading`], Degraded) instead of
//! hovering. At or just past a junction (`[junction] after_junction_m`) a ψd
//! that no second estimate backs does not steer either, the heading of
//! travel standing in for it, and a coast may carry that far (docs/DESIGN.md,
//! "Past a junction").

use super::{Build, Estimate, FrameTask, Step};
use crate::envelope::EnvelopeConfig;
use crate::frame_error::FrameError;
use std::f32::consts::FRAC_PI_2;
use tunnel_ipc::PsiSource;
use tunnel_tasks::angle::wrap_pi;
use tunnel_tasks::coast::Coast;
use tunnel_tasks::forward::{ForwardConfig, ForwardGuard};
use tunnel_tasks::junction::{
    Abreast, AfterJunction, Branch, BranchArm, EntryHeading, JunctionConfig, JunctionView,
    fitted_branch, follow_branch, openings,
};

/// Below this forward speed the UAV has stopped (before a wall, say), m/s.
const STOPPED_MPS: f32 = 0.2;

/// After a turn into a side branch, a nose this far from the heading of
/// travel is still turning into it, rad (20°).
const STILL_TURNING_RAD: f32 = 20.0 * std::f32::consts::PI / 180.0;

/// An opening whose direction lies farther than this from the heading of
/// travel the junction came into view on is behind the UAV, rad (120°): the
/// way it came, seen beside a nose yawed off the axis (a start 57° off it
/// saw the passage behind as the left opening, and the turn into it, clamped
/// to 100° from that heading, flew the UAV back). A side branch is a right
/// angle at most.
const MAX_BRANCH_FROM_TRAVEL_RAD: f32 = 120.0 * std::f32::consts::PI / 180.0;

/// Distance constant of the tunnel radius openings are judged against, m: a
/// wall ahead brings the scan's mean wall distance down within a metre, which
/// would make the side walls look like openings.
const RADIUS_FOLLOW_M: f32 = 5.0;

/// How the frame steers while a junction is in view (gyro frame, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Through {
    /// On the heading of travel as the junction came into view.
    Holding(f32),
    /// Into the chosen side branch: its heading now and when it was chosen
    /// (an opening refines it within 45° of that, a fit only on the branch's
    /// side of the entry heading, so the passage the UAV came from, turning
    /// beside it, is never taken).
    Turning { now_rad: f32, chosen_rad: f32 },
}

impl Through {
    fn heading_rad(self) -> f32 {
        match self {
            Self::Holding(h) | Self::Turning { now_rad: h, .. } => h,
        }
    }
}

/// ψd → ψd kept forward, in frames with a new scan.
pub struct ForwardTask {
    guard: ForwardGuard,
    junction: JunctionConfig,
    arm: BranchArm,
    abreast: Abreast,
    through: Option<Through>,
    /// The side branch turned into and the heading it was chosen on, until
    /// the next turn is armed: a junction that drops out of view for a scan
    /// and comes back is still that turn.
    turned: Option<(Branch, f32)>,
    /// The tunnel's radius over the last metres flown ([`RADIUS_FOLLOW_M`]), m.
    radius_m: Option<f32>,
    /// At or just past a junction.
    after: AfterJunction,
    /// The heading of travel the junction near was entered on.
    entry: EntryHeading,
    /// Since the last valid ψd.
    coast: Coast,
    /// The envelope (coasting needs both rings whole).
    envelope: EnvelopeConfig,
}

impl FrameTask for ForwardTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        Ok(Self::fresh(
            b.config.forward,
            b.config.junction,
            b.config.envelope,
        ))
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        if std::mem::take(&mut step.data.gyro_yaw_restarted) {
            *self = Self::fresh(self.guard.config(), self.junction, self.envelope);
        }
        let d = &mut *step.data;
        let view = self.see_junction(d.cloud.points(), &mut d.estimate, d.scan_travelled_m);
        let e = &mut d.estimate;
        let yaw = e.attitude.gyro_yaw_rad;
        // Stopped before the junction (a wall across the way on): turn now.
        let stopped = d.sent_vx_mps < STOPPED_MPS;
        let fit_rad = Some(e.psi_geometric_rad).filter(|_| e.geometric_valid);
        self.take_branch(&view, d.branch, yaw, fit_rad, d.scan_travelled_m, stopped);
        self.keep_forward(e, yaw, d.scan_travelled_m);
        self.steer_through(e, yaw);
        self.coast_on(e, yaw, d.scan_travelled_m);
        if let Some(psi_d_rad) = self.hold_to_entry(yaw) {
            e.psi_d_rad = psi_d_rad;
            e.forward_held = true;
        }
    }
}

/// A ψd that no second estimate backs: the CNN's alone, or the multi-scan
/// estimate's with one measurement (outside the envelope). At or just past a
/// junction it does not steer: a CNN reads a chamber's pocket or a branch as
/// the passage, and the section rotated by that ψd draws the UAV into it.
fn unchecked(e: &Estimate) -> bool {
    let single = matches!(e.psi_source, PsiSource::Cnn | PsiSource::MultiScan);
    e.valid && e.outside_envelope && single && e.psi_d_rad.is_finite()
}

impl ForwardTask {
    /// The openings beside the UAV: flags a junction (and limits the speed at
    /// one) and the metres just past it, and keeps the entry heading while
    /// near one.
    fn see_junction(
        &mut self,
        points: &[[f32; 3]],
        e: &mut Estimate,
        travelled_m: f32,
    ) -> JunctionView {
        let radius_m = self.radius(e.wall_distance_m, travelled_m);
        let view = openings(points, radius_m, &self.junction);
        e.junction = view.junction();
        if e.junction {
            e.speed_limit_mps = e.speed_limit_mps.min(self.junction.junction_speed_mps);
        }
        e.after_junction = self
            .after
            .step(e.junction, travelled_m, self.junction.after_junction_m);
        // A turn taken at a junction's first scans is still at that junction
        // when its view drops out before it counts as one passed.
        let near = e.junction || e.after_junction || self.turned.is_some();
        self.entry.step(near, self.guard.forward_rad());
        view
    }

    /// Holds ψd against the heading of travel; at or just past a junction a
    /// ψd no second estimate backs does not steer, the heading of travel
    /// standing in for it.
    fn keep_forward(&mut self, e: &mut Estimate, yaw_rad: f32, travelled_m: f32) {
        let unchecked = (e.junction || e.after_junction) && unchecked(e);
        if unchecked {
            // Nor does it move the heading of travel.
            e.psi_d_rad = f32::NAN;
        }
        let kept = self.guard.step(yaw_rad, e.psi_d_rad, travelled_m);
        e.psi_d_rad = kept.psi_d_rad;
        e.forward_deviation_rad = kept.deviation_rad;
        e.forward_held = kept.held;
        if let Some(f) = self.guard.forward_rad().filter(|_| unchecked) {
            // For a ψd no second estimate backs (outside the envelope: Degraded).
            self.steer_on_travel(e, yaw_rad, f);
        }
    }

    /// While a junction is in view: steers on its heading, which also stands
    /// in for a ψd no estimator could give.
    fn steer_through(&mut self, e: &mut Estimate, yaw_rad: f32) {
        if let Some(through) = self.through {
            // Steer on the junction's heading: a junction makes ψd ambiguous.
            let heading = through.heading_rad();
            self.guard.turn_to(yaw_rad, wrap_pi(heading - yaw_rad));
            e.psi_d_rad = wrap_pi(yaw_rad - heading);
            e.forward_held = true;
            e.turning_into_branch = matches!(through, Through::Turning { .. });
            if std::mem::take(&mut e.psi_missing) {
                // The junction's heading stands in for a ψd no estimator
                // could give (outside the envelope: Degraded).
                e.valid = true;
                e.psi_source = PsiSource::Heading;
            }
        }
        e.turning_into_branch |= self.still_turning(yaw_rad);
    }

    /// Only a scan of both whole rings that no estimator could read is
    /// coasted through, on along the heading of travel: a blind or
    /// implausible LiDAR hovers.
    fn coast_on(&mut self, e: &mut Estimate, yaw_rad: f32, travelled_m: f32) {
        let coasting = self.coast.step(e.psi_missing, travelled_m, self.coast_m(e))
            && self.envelope.rings_whole(e.min_sector_returns);
        if let Some(f) = self.guard.forward_rad().filter(|_| coasting) {
            // No estimator's ψd, a few metres after the last: on along the
            // heading of travel, slowed (outside the envelope: Degraded).
            e.psi_missing = false;
            e.valid = true;
            self.steer_on_travel(e, yaw_rad, f);
        }
    }

    /// No heading, junction or radius yet.
    fn fresh(forward: ForwardConfig, junction: JunctionConfig, envelope: EnvelopeConfig) -> Self {
        Self {
            guard: ForwardGuard::new(forward),
            junction,
            arm: BranchArm::new(&junction),
            abreast: Abreast::default(),
            through: None,
            turned: None,
            radius_m: None,
            after: AfterJunction::default(),
            entry: EntryHeading::default(),
            coast: Coast::default(),
            envelope,
        }
    }

    /// Never turned back at a junction: a heading of travel farther than
    /// [`tunnel_tasks::junction::MAX_FROM_ENTRY_RAD`] from the one the
    /// junction was entered on is turned back to that bound; the ψd to steer
    /// on then.
    fn hold_to_entry(&mut self, yaw_rad: f32) -> Option<f32> {
        let f = self.entry.clamp(self.guard.forward_rad()?)?;
        self.guard.turn_to(yaw_rad, wrap_pi(f - yaw_rad));
        Some(wrap_pi(yaw_rad - f))
    }

    /// A turn into a side branch is still being flown though its junction
    /// dropped out of view: the nose beyond [`STILL_TURNING_RAD`] of the
    /// heading of travel before the next turn is armed (at a fork's septum
    /// the view comes and goes as the nose turns).
    fn still_turning(&self, yaw_rad: f32) -> bool {
        let off = |f: f32| wrap_pi(f - yaw_rad).abs() > STILL_TURNING_RAD;
        self.turned.is_some() && self.guard.forward_rad().is_some_and(off)
    }

    /// The heading of travel `forward_rad` stands in for ψd, slowed to the
    /// junction speed.
    fn steer_on_travel(&self, e: &mut Estimate, yaw_rad: f32, forward_rad: f32) {
        e.psi_source = PsiSource::Heading;
        e.psi_d_rad = wrap_pi(yaw_rad - forward_rad);
        e.forward_held = true;
        e.speed_limit_mps = e.speed_limit_mps.min(self.junction.junction_speed_mps);
    }

    /// How far a coast may carry: `[forward] coast_m`, or just past a
    /// junction `[junction] after_junction_m` when that is longer (in a
    /// chamber no estimator sees one passage's axis for metres, and the
    /// speed there is already one the rings can stop from).
    fn coast_m(&self, e: &Estimate) -> f32 {
        let coast_m = self.guard.config().coast_m;
        if e.after_junction {
            coast_m.max(self.junction.after_junction_m)
        } else {
            coast_m
        }
    }

    /// The radius openings are judged against: the scan's mean wall distance,
    /// or the one of the last metres flown when that is larger.
    fn radius(&mut self, wall_distance_m: f32, travelled_m: f32) -> f32 {
        if !wall_distance_m.is_finite() {
            return self.radius_m.unwrap_or(f32::NAN);
        }
        let gain = (travelled_m.max(0.0) / RADIUS_FOLLOW_M).min(1.0);
        let followed = self
            .radius_m
            .map_or(wall_distance_m, |r| r + (wall_distance_m - r) * gain);
        self.radius_m = Some(followed);
        followed.max(wall_distance_m)
    }

    /// While a junction is in view the frame steers on the junction's heading:
    /// the heading of travel as it came into view, then, for a side branch,
    /// its opening's once the UAV is abreast of it or has stopped (once per
    /// junction), refined as the UAV turns by the valid geometric fit's ψd
    /// `fit_rad` when its axis is the branch's, else by the opening nearest it.
    fn take_branch(
        &mut self,
        view: &JunctionView,
        branch: Branch,
        yaw_rad: f32,
        fit_rad: Option<f32>,
        travelled_m: f32,
        stopped: bool,
    ) {
        let armed = self.arm.armed(travelled_m);
        if armed {
            self.turned = None;
        }
        if !view.junction() {
            self.through = None;
            self.abreast.reset();
            return;
        }
        let fitted = |(turned_into, _): (Branch, f32)| {
            fitted_branch(yaw_rad, fit_rad?, self.entry.entry_rad()?, turned_into)
        };
        self.through = match self.through {
            None => self.guard.forward_rad().map(|f| match self.turned {
                Some((_, chosen_rad)) => Through::Turning {
                    now_rad: f,
                    chosen_rad,
                },
                None => Through::Holding(f),
            }),
            Some(Through::Holding(h)) => Some(
                self.side_branch(view, branch, (yaw_rad, h), travelled_m, stopped, armed)
                    .unwrap_or(Through::Holding(h)),
            ),
            Some(Through::Turning {
                now_rad,
                chosen_rad,
            }) => Some(Through::Turning {
                now_rad: self
                    .turned
                    .and_then(fitted)
                    .or_else(|| follow_branch(view, yaw_rad, chosen_rad))
                    .unwrap_or(now_rad),
                chosen_rad,
            }),
        };
    }

    /// The side branch in force, once its opening is abreast (or the UAV
    /// has stopped) and a turn is armed; never one behind the heading of
    /// travel `holding_rad` (gyro yaw `yaw_rad`).
    fn side_branch(
        &mut self,
        view: &JunctionView,
        branch: Branch,
        (yaw_rad, holding_rad): (f32, f32),
        travelled_m: f32,
        stopped: bool,
        armed: bool,
    ) -> Option<Through> {
        let o = view
            .of(branch)
            .filter(|o| !behind(yaw_rad + o.bearing_rad, holding_rad))?;
        let abreast = self
            .abreast
            .step(o.bearing_rad, travelled_m, self.junction.settle_m);
        if !(armed && (abreast || stopped)) {
            return None;
        }
        self.arm.turned();
        let chosen_rad = wrap_pi(yaw_rad + o.bearing_rad.clamp(-FRAC_PI_2, FRAC_PI_2));
        self.turned = Some((branch, chosen_rad));
        Some(Through::Turning {
            now_rad: chosen_rad,
            chosen_rad,
        })
    }
}

/// An opening in direction `opening_rad` lies behind the heading of travel
/// `travel_rad` (both in the gyro's frame): farther than
/// [`MAX_BRANCH_FROM_TRAVEL_RAD`] from it.
fn behind(opening_rad: f32, travel_rad: f32) -> bool {
    wrap_pi(opening_rad - travel_rad).abs() > MAX_BRANCH_FROM_TRAVEL_RAD
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::task::FrameData;

    #[test]
    fn a_turn_whose_junction_dropped_out_of_view_is_still_turning() {
        let c = Config::default();
        let mut t = ForwardTask::fresh(c.forward, c.junction, c.envelope);
        t.guard.turn_to(0.0, 1.2);
        assert!(!t.still_turning(0.0), "no branch turned into");
        t.turned = Some((Branch::Left, 1.2));
        t.arm.turned();
        assert!(
            t.still_turning(0.0),
            "the nose 69° from the heading of travel"
        );
        assert!(t.still_turning(-3.0), "either way round");
        assert!(!t.still_turning(1.0), "within 20°: turned");
        // Out of the junction's view, before the next turn is armed: still
        // that turn; once it is armed, the turn is over.
        let none = JunctionView::default();
        let rearm_m = c.junction.rearm_m;
        t.take_branch(&none, Branch::Left, 0.0, None, 0.5 * rearm_m, false);
        assert!(t.still_turning(0.0));
        t.take_branch(&none, Branch::Left, 0.0, None, 0.5 * rearm_m, false);
        assert!(t.turned.is_none() && !t.still_turning(0.0));
    }

    /// A UAV at rest with its nose 57° left of the heading of travel sees
    /// the passage behind as a left opening (123° left of the nose): no turn
    /// is taken into it. A left opening at a right angle to the heading of
    /// travel is.
    #[test]
    fn an_opening_behind_the_heading_of_travel_is_never_the_branch() {
        let c = Config::default();
        let view = |bearing_rad: f32| JunctionView {
            left: Some(tunnel_tasks::junction::Opening {
                bearing_rad,
                points: 40,
            }),
            ..JunctionView::default()
        };
        let yaw_rad = 1.0;
        for (bearing_rad, taken) in [(2.14, false), (0.57, true)] {
            let mut t = ForwardTask::fresh(c.forward, c.junction, c.envelope);
            t.guard.turn_to(yaw_rad, -yaw_rad); // heading of travel 0
            let v = view(bearing_rad);
            // In view, then judged with the UAV stopped.
            t.take_branch(&v, Branch::Left, yaw_rad, None, 0.0, true);
            t.take_branch(&v, Branch::Left, yaw_rad, None, 0.0, true);
            let turning = matches!(t.through, Some(Through::Turning { .. }));
            assert_eq!(turning, taken, "opening {bearing_rad} rad left of the nose");
            assert_eq!(t.turned.is_some(), taken);
        }
        assert!(behind(2.2, 0.0) && behind(-2.2, 0.0) && !behind(1.6, 0.0));
        assert!(!behind(-3.0, 3.0) && behind(0.0, 3.0), "across ±π");
    }

    #[test]
    fn only_a_psi_that_no_second_estimate_backs_is_unchecked() {
        use PsiSource::{Cnn, Geometric, Heading, MultiScan};
        let mut data = FrameData::new(&Config::default());
        data.start_perception(0);
        let mut e = data.estimate;
        e.psi_d_rad = 0.3;
        // (source, outside the envelope) → unchecked.
        let cases = [
            (Cnn, true, true),
            (MultiScan, true, true),
            (Cnn, false, false),
            (MultiScan, false, false),
            (Geometric, true, false),
            (Heading, true, false),
        ];
        for (source, outside, want) in cases {
            e.psi_source = source;
            e.outside_envelope = outside;
            assert_eq!(unchecked(&e), want, "{source:?}, outside {outside}");
        }
        e.psi_source = Cnn;
        e.psi_d_rad = f32::NAN;
        assert!(!unchecked(&e), "no ψd: nothing to drop");
        e.psi_d_rad = 0.3;
        e.valid = false;
        assert!(!unchecked(&e), "an invalid estimate hovers anyway");
    }
}
