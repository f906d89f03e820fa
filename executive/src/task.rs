//! What a task of the frame is. A task is a type built once from the
//! configuration ([`FrameTask::new`]: setup, may allocate and fail), warmed up
//! on the frame thread ([`FrameTask::warm_up`]), then run once per frame
//! ([`FrameTask::process`]: no allocation, no panic, no I/O, bounded loops).
//! A task owns its algorithm (a `tunnel_tasks` or `tunnel_models` type) and
//! its settings; what flows from task to task — points, image, polygons, the
//! estimate, the command — lives in the one [`FrameData`] the frame owns and
//! hands to each task in table order ([`crate::table::TABLE`]).
//!
//! A failing algorithm never stops the frame: the task marks the estimate
//! invalid and the watchdog turns it into a safe command.

pub mod ahead;
pub mod attitude;
pub mod cnn;
pub mod control;
pub mod forward;
pub mod fusion;
pub mod geometric;
pub mod polylabel;
pub mod raster;
pub mod section;
pub mod simplify;

use crate::config::Config;
use crate::frame_error::FrameError;
use crate::frame_input::FrameInput;
use tunnel_ipc::{ImuSample, PsiSource};
use tunnel_models::YawNet;
use tunnel_tasks::PointCloud;
use tunnel_tasks::attitude::{AttitudeEstimate, AttitudeFilter};
use tunnel_tasks::junction::Branch;
use tunnel_tasks::polylabel::InscribedCircle;
use tunnel_tasks::raster::{IMAGE_LEN, Image};
use tunnel_tasks::section::SectionPolygon;

/// Longest time between two scans counted as flight, s: after a longer gap
/// (a stalled source) the distance flown is not guessed.
pub const MAX_SCAN_GAP_S: f32 = 0.5;

/// One task of the frame: built once, processed every frame it runs in.
pub trait FrameTask: Send {
    /// Builds the task from the configuration (before the first frame).
    fn new(build: &mut Build<'_>) -> Result<Self, FrameError>
    where
        Self: Sized;

    /// Touches the task's buffers on the frame thread so the first frame runs
    /// on warm caches and mapped pages.
    fn warm_up(&mut self) {}

    /// Runs the task for one frame. Frame path: no allocation, no panic.
    fn process(&mut self, step: &mut Step<'_, '_>);

    /// The watchdog commanded `sent_mps` (vx, vy, vz, yaw rate) instead of
    /// the frame's command (Hover, or Degraded's lower speed).
    fn commanded_instead(&mut self, _sent_mps: [f32; 4]) {}
}

/// Builds `T` as a task of the table.
pub fn build<T: FrameTask + 'static>(b: &mut Build<'_>) -> Result<Box<dyn FrameTask>, FrameError> {
    Ok(Box::new(T::new(b)?))
}

/// What a task is built from: the configuration, and the CNN if one was
/// loaded.
pub struct Build<'a> {
    /// The validated configuration.
    pub config: &'a Config,
    cnn: Option<YawNet>,
    cnn_loaded: bool,
}

impl<'a> Build<'a> {
    /// Builds tasks from `config` with `cnn` (loaded by the caller, or none).
    pub fn new(config: &'a Config, cnn: Option<YawNet>) -> Self {
        let cnn_loaded = cnn.is_some();
        Self {
            config,
            cnn,
            cnn_loaded,
        }
    }

    /// A CNN was loaded (whether or not a task has taken it yet).
    pub fn cnn_loaded(&self) -> bool {
        self.cnn_loaded
    }

    /// Takes the loaded CNN (once).
    pub fn take_cnn(&mut self) -> Option<YawNet> {
        self.cnn.take()
    }
}

/// What one task sees of one frame.
pub struct Step<'s, 'a> {
    /// What the runner handed to the frame.
    pub input: &'s FrameInput<'a>,
    /// The IMU samples queued since the last frame.
    pub imu: &'s mut dyn Iterator<Item = ImuSample>,
    /// Time since the last frame's control step (the period before the
    /// first, at most 0.1 s), s.
    pub dt_s: f32,
    /// The data flowing between tasks.
    pub data: &'s mut FrameData,
}

/// The data flowing between the frame's tasks, preallocated once.
pub struct FrameData {
    /// The newest perception results, kept for frames without a new scan.
    pub estimate: Estimate,
    /// Fusion's stabilized points.
    pub cloud: PointCloud,
    /// Raster's network image.
    pub image: Box<Image>,
    /// The section polygon.
    pub polygon: SectionPolygon,
    /// The section polygon after Ramer–Douglas–Peucker.
    pub simplified: SectionPolygon,
    /// This frame: a valid IMU sample reached the attitude filter.
    pub imu_fresh: bool,
    /// The body's angular rate at the newest IMU sample (bias removed),
    /// rad/s: what fusion de-skews the sweeps by.
    pub body_rate_radps: [f32; 3],
    /// This frame: the control law's command (vx, vy, vz, yaw rate), zero
    /// when it did not run.
    pub command: [f32; 4],
    /// This frame: the control law ran and its command is finite.
    pub control_ok: bool,
    /// The forward speed the previous frame sent, m/s.
    pub sent_vx_mps: f32,
    /// The distance flown since the previous scan, m: the forward speed sent
    /// times the time between the scans' stamps (0 after a gap longer than
    /// [`MAX_SCAN_GAP_S`], where it would be a guess).
    pub scan_travelled_m: f32,
    /// The time between the newest scan's stamp and the previous one's, s
    /// (0 at the first scan).
    pub scan_gap_s: f32,
    /// The newest scan's stamp, ns (None before the first).
    last_scan_stamp_ns: Option<u64>,
    /// The attitude filter started again (its gyro yaw with it) since the
    /// forward guard last looked.
    pub gyro_yaw_restarted: bool,
    /// This frame: the branch in force for the junctions ahead (the newest
    /// command, else `[junction] branch`).
    pub branch: Branch,
}

impl FrameData {
    /// Empty buffers and no estimate yet.
    pub fn new(config: &Config) -> Self {
        Self {
            estimate: Estimate::none(AttitudeFilter::new(config.attitude).estimate()),
            cloud: PointCloud::new(),
            image: Box::new([0.0; IMAGE_LEN]),
            polygon: SectionPolygon::new(),
            simplified: SectionPolygon::new(),
            imu_fresh: false,
            body_rate_radps: [0.0; 3],
            command: [0.0; 4],
            control_ok: false,
            sent_vx_mps: 0.0,
            scan_travelled_m: 0.0,
            scan_gap_s: 0.0,
            last_scan_stamp_ns: None,
            gyro_yaw_restarted: false,
            branch: config.junction.branch,
        }
    }

    /// Clears what holds for one frame only.
    pub fn start_frame(&mut self) {
        self.imu_fresh = false;
        self.command = [0.0; 4];
        self.control_ok = false;
    }

    /// A new scan stamped `scan_stamp_ns`: perception starts over, valid
    /// until a task fails.
    pub fn start_perception(&mut self, scan_stamp_ns: u64) {
        let gap_s = self
            .last_scan_stamp_ns
            .map_or(0.0, |t| scan_stamp_ns.saturating_sub(t) as f32 * 1e-9);
        self.last_scan_stamp_ns = Some(scan_stamp_ns);
        self.scan_gap_s = gap_s;
        self.scan_travelled_m = if gap_s <= MAX_SCAN_GAP_S {
            self.sent_vx_mps.max(0.0) * gap_s
        } else {
            0.0
        };
        let e = &mut self.estimate;
        e.valid = true;
        e.psi_cnn_rad = f32::NAN;
        e.psi_geometric_rad = f32::NAN;
        e.geometric_residual_m = f32::NAN;
        e.geometric_inlier_fraction = f32::NAN;
        e.psi_missing = false;
        e.forward_deviation_rad = f32::NAN;
        e.forward_held = false;
        e.free_ahead_m = f32::NAN;
        e.wall_ahead = false;
        e.wall_beside_passage = false;
        e.speed_limit_mps = f32::INFINITY;
        e.junction = false;
        e.turning_into_branch = false;
        e.after_junction = false;
        e.disagreement_rad = f32::NAN;
        e.circle = None;
        e.valid_points = 0;
        e.vertices_before = 0;
        e.vertices_after = 0;
        e.in_window_points = 0;
        e.min_sector_returns = 0.0;
        e.wall_distance_m = f32::NAN;
        e.cnn_valid = false;
        e.geometric_valid = false;
        e.outside_envelope = false;
        e.implausible_scan = false;
    }
}

/// The newest perception results.
#[derive(Debug, Clone, Copy)]
pub struct Estimate {
    /// Roll and pitch of the attitude filter.
    pub attitude: AttitudeEstimate,
    /// The ψd the controller steers on, rad.
    pub psi_d_rad: f32,
    /// Where `psi_d_rad` came from.
    pub psi_source: PsiSource,
    /// ψd from the CNN, rad (NaN when not run).
    pub psi_cnn_rad: f32,
    /// ψd from the geometric estimator, rad (NaN when not available).
    pub psi_geometric_rad: f32,
    /// Fit residual of the geometric estimator, m.
    pub geometric_residual_m: f32,
    /// Share of the usable points the geometric fit kept.
    pub geometric_inlier_fraction: f32,
    /// Perception was good up to ψd, but no estimator's ψd was valid (a
    /// junction's held heading may stand in: `super::task::forward`).
    pub psi_missing: bool,
    /// The measured axis heading minus the heading of travel, rad
    /// (`tunnel_tasks::forward`; NaN when not judged).
    pub forward_deviation_rad: f32,
    /// The forward guard refused the measured ψd: `psi_d_rad` steers along
    /// the heading of travel.
    pub forward_held: bool,
    /// The nearer reach of the two rings along the flight line, m
    /// (`tunnel_tasks::ahead`; NaN when not measured).
    pub free_ahead_m: f32,
    /// A wall across the passage lies within the braking distance: no
    /// forward speed (`speed_limit_mps` is 0).
    pub wall_ahead: bool,
    /// That wall was seen with circle C's centre outside the rings' corridor
    /// (`[ahead] half_width_m`): the passage may go on beside it, so the UAV
    /// centres on C before a Hover is judged.
    pub wall_beside_passage: bool,
    /// The forward speed the control law may not exceed, m/s: the junction
    /// speed while a junction is in view, the speed that stops within the
    /// reach ahead with `[ahead] sight_limited`, the lower of the two
    /// (infinite when neither).
    pub speed_limit_mps: f32,
    /// A second passage opens beside the UAV (`tunnel_tasks::junction`).
    pub junction: bool,
    /// A junction was in view within the last `[junction] after_junction_m`
    /// flown: the passage ahead may end within the rings' reach.
    pub after_junction: bool,
    /// The frame steers into a chosen side branch.
    pub turning_into_branch: bool,
    /// |ψd(CNN) − ψd(geometric)| when both are valid and compared, rad (NaN
    /// otherwise).
    pub disagreement_rad: f32,
    /// Circle C of the simplified section.
    pub circle: Option<InscribedCircle>,
    /// Valid 3D points after fusion.
    pub valid_points: u32,
    /// Vertices of the section polygon before simplification.
    pub vertices_before: u32,
    /// Vertices after Ramer–Douglas–Peucker.
    pub vertices_after: u32,
    /// Points inside the CNN's image window.
    pub in_window_points: u32,
    /// Fraction of returns in the worst sector of either LiDAR
    /// ([`crate::envelope::min_sector_returns`]).
    pub min_sector_returns: f32,
    /// The tunnel's radius as the scan sees it
    /// ([`crate::envelope::mean_wall_distance_m`]), m (NaN when no point).
    pub wall_distance_m: f32,
    /// ψd(CNN) is finite and its input inside the envelope.
    pub cnn_valid: bool,
    /// ψd(geometric) is finite, its fit close and its input inside the envelope.
    pub geometric_valid: bool,
    /// The scan is outside the envelope ([`crate::envelope`]) for an
    /// estimator the configuration uses, or rc is beyond the sensors' reach.
    pub outside_envelope: bool,
    /// The scan declares other sensors than the configuration's (strict
    /// geometry).
    pub implausible_scan: bool,
    /// Every perception task of the newest scan succeeded so far.
    pub valid: bool,
}

impl Estimate {
    /// Nothing estimated yet.
    fn none(attitude: AttitudeEstimate) -> Self {
        Self {
            attitude,
            psi_d_rad: f32::NAN,
            psi_source: PsiSource::None,
            psi_cnn_rad: f32::NAN,
            psi_geometric_rad: f32::NAN,
            geometric_residual_m: f32::NAN,
            geometric_inlier_fraction: f32::NAN,
            psi_missing: false,
            forward_deviation_rad: f32::NAN,
            forward_held: false,
            free_ahead_m: f32::NAN,
            wall_ahead: false,
            wall_beside_passage: false,
            speed_limit_mps: f32::INFINITY,
            junction: false,
            turning_into_branch: false,
            after_junction: false,
            disagreement_rad: f32::NAN,
            circle: None,
            valid_points: 0,
            vertices_before: 0,
            vertices_after: 0,
            in_window_points: 0,
            min_sector_returns: 0.0,
            wall_distance_m: f32::NAN,
            cnn_valid: false,
            geometric_valid: false,
            outside_envelope: false,
            implausible_scan: false,
            valid: false,
        }
    }
}
