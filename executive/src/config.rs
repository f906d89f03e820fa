//! The executive's configuration, read from TOML: rate and release mode,
//! budgets, estimator, gains, watchdog thresholds, service prefix, LiDAR
//! geometry and real-time settings. Every section has defaults (the paper's
//! values where it gives them), unknown keys are errors, and [`Config::validate`]
//! names the key of any out-of-range value.
//!
//! ```
//! use tunnel_executive::config::{Config, ReleaseMode};
//! let cfg = Config::from_toml_str("[frame]\nrelease = \"data\"\n[control]\nvmax_mps = 4.0\n").unwrap();
//! assert_eq!(cfg.frame.release, ReleaseMode::Data);
//! assert_eq!(cfg.frame.period_ns(), 16_666_667);
//! assert_eq!(cfg.budgets.task_us("fusion"), Some(300));
//! assert_eq!(cfg.control.vmax_mps, 4.0);
//! let err = Config::from_toml_str("[control]\nvmax = 4.0\n").unwrap_err();
//! assert!(err.to_string().contains("vmax"));
//! ```

use crate::envelope::EnvelopeConfig;
use crate::health::HealthConfig;
use crate::table::{TABLE, TASK_COUNT};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tunnel_ipc::LidarGeometry;
use tunnel_tasks::ahead::AheadConfig;
use tunnel_tasks::attitude::AttitudeConfig;
use tunnel_tasks::control::ControlConfig;
use tunnel_tasks::forward::ForwardConfig;
use tunnel_tasks::junction::JunctionConfig;
use tunnel_tasks::multi_scan::MultiScanConfig;
use tunnel_tasks::polylabel::{DEFAULT_PRECISION_M, MAX_PROBED_CELLS};
use tunnel_tasks::rdp::DEFAULT_EPSILON_M;
use tunnel_tasks::section::SectionConfig;
use tunnel_timing::RtConfig;

/// How frames are released (`[frame] release`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReleaseMode {
    /// Time-triggered at `rate_hz` on absolute deadlines (deployment, HIL).
    Time,
    /// Data-triggered lock-step: a frame starts when a scan arrives (bench).
    Data,
}

/// Which ψd drives the controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Estimator {
    /// The yaw CNN (the paper's method).
    Cnn,
    /// The geometric estimator.
    Geometric,
    /// The simulator's ground truth (bench only).
    Truth,
    /// The multi-scan estimate: the CNN's and the geometric ψd fused over
    /// scans with the gyro (`tunnel_tasks::multi_scan`, `[multi_scan]`).
    #[serde(rename = "multi_scan")]
    MultiScan,
}

impl Estimator {
    /// Lower-case name, as in the configuration.
    pub fn name(self) -> &'static str {
        match self {
            Self::Cnn => "cnn",
            Self::Geometric => "geometric",
            Self::Truth => "truth",
            Self::MultiScan => "multi_scan",
        }
    }
}

/// `[frame]`: rate and release.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrameConfig {
    /// Frame rate, Hz (paper: 60).
    pub rate_hz: f64,
    /// Release mode.
    pub release: ReleaseMode,
    /// Data mode: run a frame anyway after this many periods without a scan
    /// (so a dead sensor still leads to Hover), periods.
    pub data_timeout_periods: f64,
    /// Time mode: shift the frame clock to the scan phase (release
    /// `scan_phase_offset_us` after each scan stamp) once the first scan arrives.
    pub align_to_scan: bool,
    /// Time mode with `align_to_scan`: delay from scan stamp to release, µs.
    pub scan_phase_offset_us: u32,
}

impl Default for FrameConfig {
    fn default() -> Self {
        Self {
            rate_hz: 60.0,
            release: ReleaseMode::Time,
            data_timeout_periods: 1.0,
            align_to_scan: false,
            scan_phase_offset_us: 500,
        }
    }
}

impl FrameConfig {
    /// The frame period, ns: `rate_hz` rounded to the nanosecond, once. Every
    /// other period of the executive derives from this one.
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.rate_hz).round() as u64
    }

    /// The frame period, s (the control law's step before a first frame).
    pub fn period_s(&self) -> f32 {
        (self.period_ns() as f64 * 1e-9) as f32
    }

    /// Data mode: how long to wait for a scan before running a frame anyway
    /// (`data_timeout_periods` periods), ns.
    pub fn data_timeout_ns(&self) -> u64 {
        (self.period_ns() as f64 * self.data_timeout_periods) as u64
    }
}

impl EstimatorConfig {
    /// The CNN runs: it flies, or it cross-checks the geometric estimator.
    pub fn uses_cnn(&self) -> bool {
        match self.primary {
            Estimator::Cnn | Estimator::MultiScan => true,
            Estimator::Geometric => self.cross_check,
            Estimator::Truth => false,
        }
    }

    /// The geometric estimator runs: it flies, or it cross-checks the CNN.
    pub fn uses_geometric(&self) -> bool {
        match self.primary {
            Estimator::Geometric | Estimator::MultiScan => true,
            Estimator::Cnn => self.cross_check,
            Estimator::Truth => false,
        }
    }
}

/// `[estimator]`: which ψd to fly with, and the CNN's weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorConfig {
    /// Estimator whose ψd drives the controller.
    pub primary: Estimator,
    /// Run the geometric estimator beside the CNN and compare (watchdog).
    pub cross_check: bool,
    /// The CNN's safetensors file (its manifest lies beside it); by default
    /// the installed shipped weights, else the source tree's
    /// (`tunnel_models::shipped`).
    pub weights: PathBuf,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            primary: Estimator::Cnn,
            cross_check: true,
            weights: tunnel_models::shipped::weights_path(),
        }
    }
}

/// `[geometry]`: tuning of simplification and polylabel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeometryConfig {
    /// Ramer–Douglas–Peucker tolerance ε, m.
    pub epsilon_m: f32,
    /// Polylabel precision, m.
    pub precision_m: f32,
    /// Polylabel's cap on probed cells (bounds its worst-case time).
    pub max_cells: usize,
}

impl Default for GeometryConfig {
    fn default() -> Self {
        Self {
            epsilon_m: DEFAULT_EPSILON_M,
            precision_m: DEFAULT_PRECISION_M,
            max_cells: MAX_PROBED_CELLS,
        }
    }
}

/// `[budgets]`: worst-case execution time allowed per task (the thread's CPU
/// time, `CLOCK_THREAD_CPUTIME_ID`), µs, keyed `<task>_us` by the task's name
/// in [`TABLE`] (e.g. `fusion_us`); and the whole frame's wall time, µs
/// (`frame_us`). Defaults are the table's.
///
/// ```
/// use tunnel_executive::config::Config;
/// let cfg = Config::from_toml_str("[budgets]\ncnn_us = 2000\n").unwrap();
/// assert_eq!(cfg.budgets.task_us("cnn"), Some(2000));
/// assert_eq!(cfg.budgets.task_us("fusion"), Some(300));
/// let err = Config::from_toml_str("[budgets]\nfusion = 3\n").unwrap_err();
/// assert!(err.to_string().contains("unknown field `fusion`"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budgets {
    /// Per task, in table order, µs.
    task_us: [u32; TASK_COUNT],
    /// The whole frame, including publishing (wall time, CLOCK_MONOTONIC), µs.
    pub frame_us: u32,
}

impl Default for Budgets {
    fn default() -> Self {
        Self {
            task_us: TABLE.map(|t| t.default_budget_us),
            frame_us: 5000,
        }
    }
}

/// The `[budgets]` key of the frame's wall-time budget.
const FRAME_KEY: &str = "frame_us";

impl Budgets {
    /// The budget of the task called `name`, µs.
    pub fn task_us(&self, name: &str) -> Option<u32> {
        crate::table::index_of(name).map(|i| self.task_us[i])
    }

    /// The budget of the task at `index` in [`TABLE`], µs.
    pub fn task_us_at(&self, index: usize) -> Option<u32> {
        self.task_us.get(index).copied()
    }

    /// Every task's `[budgets]` key with its budget, µs, in table order.
    pub fn iter_keys(&self) -> impl Iterator<Item = (String, u32)> + '_ {
        TABLE
            .iter()
            .zip(self.task_us)
            .map(|(t, us)| (t.budget_key(), us))
    }

    /// The value a `[budgets]` key sets, if the key exists.
    fn slot_mut(&mut self, key: &str) -> Option<&mut u32> {
        if key == FRAME_KEY {
            return Some(&mut self.frame_us);
        }
        let name = key.strip_suffix("_us")?;
        let i = crate::table::index_of(name)?;
        self.task_us.get_mut(i)
    }
}

impl Serialize for Budgets {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(TASK_COUNT + 1))?;
        for (key, us) in self.iter_keys() {
            map.serialize_entry(&key, &us)?;
        }
        map.serialize_entry(FRAME_KEY, &self.frame_us)?;
        map.end()
    }
}

impl<'de> Deserialize<'de> for Budgets {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(BudgetsVisitor)
    }
}

/// Reads `[budgets]` over the defaults; an unknown key is an error naming it.
struct BudgetsVisitor;

impl<'de> serde::de::Visitor<'de> for BudgetsVisitor {
    type Value = Budgets;

    fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("a table of budgets in µs: `<task>_us` and `frame_us`")
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Budgets, A::Error> {
        let mut b = Budgets::default();
        while let Some(key) = map.next_key::<String>()? {
            let Some(slot) = b.slot_mut(&key) else {
                return Err(serde::de::Error::custom(unknown_budget(&key)));
            };
            *slot = map.next_value()?;
        }
        Ok(b)
    }
}

/// serde's message for an unknown field, with the keys `[budgets]` accepts.
fn unknown_budget(key: &str) -> String {
    let keys: Vec<String> = TABLE
        .iter()
        .map(|t| format!("`{}`", t.budget_key()))
        .chain([format!("`{FRAME_KEY}`")])
        .collect();
    format!("unknown field `{key}`, expected one of {}", keys.join(", "))
}

/// `[lidar.top]` / `[lidar.bottom]`: the geometry a LiDAR must declare, in
/// the file's units (degrees); [`LidarMount::geometry`] gives it as the
/// [`LidarGeometry`] the scans carry. [`Config::validate`] checks it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LidarMount {
    /// Beams per sweep.
    pub beams: u32,
    /// Angle of the first beam, degrees.
    pub angle_min_deg: f32,
    /// Angle between beams, degrees.
    pub angle_increment_deg: f32,
    /// Tilt τ of the scan plane, degrees (+ up ahead).
    pub tilt_deg: f32,
    /// Optical centre in the body frame, m.
    pub mount_offset_m: [f32; 3],
    /// Shortest valid range, m.
    pub range_min_m: f32,
    /// Longest valid range, m.
    pub range_max_m: f32,
    /// Sweeps per second the sensor makes, Hz (the driver checks the
    /// sensor's own figure against it; 60 Hz if not given).
    #[serde(default = "default_lidar_rate_hz")]
    pub rate_hz: f32,
}

fn default_lidar_rate_hz() -> f32 {
    60.0
}

/// A parse error missing a key of a `[lidar.top]` / `[lidar.bottom]` section,
/// with the reason: a mount describes its whole sensor, no key of it is
/// taken from another LiDAR's defaults.
fn with_mount_hint(detail: String) -> String {
    let in_mount = detail.contains("[lidar.top]") || detail.contains("[lidar.bottom]");
    if !(in_mount && detail.contains("missing field")) {
        return detail;
    }
    format!(
        "{detail}a [lidar.top] or [lidar.bottom] section describes the whole sensor: give \
         beams, angle_min_deg, angle_increment_deg, tilt_deg, mount_offset_m, range_min_m \
         and range_max_m (rate_hz may be left out), as configs/ust10lx.toml does\n"
    )
}

impl LidarMount {
    /// The mount of a LiDAR of geometry `g` sweeping at `rate_hz`, in the
    /// file's units (the inverse of [`LidarMount::geometry`], to `f32`).
    pub fn from_geometry(g: &LidarGeometry, rate_hz: f64) -> Self {
        Self {
            beams: g.beam_count,
            angle_min_deg: g.angle_min_rad.to_degrees() as f32,
            angle_increment_deg: g.angle_increment_rad.to_degrees() as f32,
            tilt_deg: g.tilt_rad.to_degrees() as f32,
            mount_offset_m: g.mount_offset_m.map(|v| v as f32),
            range_min_m: g.range_min_m as f32,
            range_max_m: g.range_max_m as f32,
            rate_hz: rate_hz as f32,
        }
    }

    /// The mount as the geometry a scan declares: angles converted to radians
    /// in `f32` (the file's precision), then widened exactly.
    pub fn geometry(&self) -> LidarGeometry {
        LidarGeometry {
            beam_count: self.beams,
            angle_min_rad: f64::from(self.angle_min_deg.to_radians()),
            angle_increment_rad: f64::from(self.angle_increment_deg.to_radians()),
            tilt_rad: f64::from(self.tilt_deg.to_radians()),
            mount_offset_m: self.mount_offset_m.map(f64::from),
            range_min_m: f64::from(self.range_min_m),
            range_max_m: f64::from(self.range_max_m),
            ..LidarGeometry::ZERO
        }
    }
}

/// `[lidar]`: both LiDARs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LidarConfig {
    /// The LiDAR above the body.
    pub top: LidarMount,
    /// The LiDAR below the body.
    pub bottom: LidarMount,
    /// A scan declaring other geometry (beams, angles, tilt, mounting or
    /// range limits) than this configuration's is refused (Hover, reason
    /// IMPLAUSIBLE_SCAN). On by default; `false` fuses whatever geometry each
    /// scan declares (benches that swap sensors mid-run), which lets a sample
    /// redefine the mounting.
    pub strict: bool,
    /// Largest time between the newest beams of the two sweeps the frame
    /// pairs, ms: a pair further apart is no pair (the frame does not
    /// perceive; reason LIDAR_MISSING). Two 40 Hz sensors on their own
    /// phases are at most one period (25 ms) apart.
    pub max_pair_skew_ms: f32,
    /// De-skew each beam by the gyro's rotation between its time and the
    /// pair's newest beam (over the sweep and the pair's skew).
    pub deskew: bool,
}

impl LidarConfig {
    /// `max_pair_skew_ms` in ns.
    pub fn max_pair_skew_ns(&self) -> u64 {
        (f64::from(self.max_pair_skew_ms) * 1e6) as u64
    }
}

impl Default for LidarConfig {
    fn default() -> Self {
        let mount = |tilt_deg: f32, z: f32| LidarMount {
            beams: 360,
            angle_min_deg: -180.0,
            angle_increment_deg: 1.0,
            tilt_deg,
            mount_offset_m: [0.0, 0.0, z],
            range_min_m: 0.1,
            range_max_m: 30.0,
            rate_hz: 60.0,
        };
        Self {
            top: mount(45.0, 0.1),
            bottom: mount(-45.0, -0.1),
            strict: true,
            max_pair_skew_ms: 30.0,
            deskew: true,
        }
    }
}

/// `[ipc]`: where the samples travel.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IpcConfig {
    /// Service-name prefix: every service is `"{prefix}/{leaf}"`.
    pub prefix: String,
    /// iceoryx2's root directory (its `global.root-path`: node and service
    /// files) for a deployment: a directory of the flight user's own, mode
    /// 0750 or 0700 (`docs/SECURITY.md`). Unset: iceoryx2's shared default
    /// `/tmp/iceoryx2/`, which any local user can write.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub root_path: Option<std::path::PathBuf>,
}

impl Default for IpcConfig {
    fn default() -> Self {
        Self {
            prefix: "tunnel".to_string(),
            root_path: None,
        }
    }
}

/// The whole configuration file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// `[frame]`.
    pub frame: FrameConfig,
    /// `[estimator]`.
    pub estimator: EstimatorConfig,
    /// `[attitude]`: the complementary filter.
    pub attitude: AttitudeConfig,
    /// `[section]`: the section polygon.
    pub section: SectionConfig,
    /// `[geometry]`: RDP and polylabel.
    pub geometry: GeometryConfig,
    /// `[control]`: gains and limits (paper defaults).
    pub control: ControlConfig,
    /// `[forward]`: the heading of travel kept against single scans.
    pub forward: ForwardConfig,
    /// `[ahead]`: the stop before a wall across the passage.
    pub ahead: AheadConfig,
    /// `[junction]`: openings, their speed and the branch to take.
    pub junction: JunctionConfig,
    /// `[multi_scan]`: the multi-scan ψd (with `primary = "multi_scan"`).
    pub multi_scan: MultiScanConfig,
    /// `[health]`: watchdog thresholds.
    pub health: HealthConfig,
    /// `[envelope]`: the scans the executive flies on.
    pub envelope: EnvelopeConfig,
    /// `[budgets]`: per-task worst-case times.
    pub budgets: Budgets,
    /// `[lidar]`: expected LiDAR geometry.
    pub lidar: LidarConfig,
    /// `[ipc]`: service names.
    pub ipc: IpcConfig,
    /// `[rt]`: real-time setup.
    pub rt: RtConfig,
}

/// Why a configuration could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read configuration {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The TOML is malformed, has an unknown key or a value of the wrong type.
    #[error("{origin}: {detail}")]
    Parse {
        /// File name, or "configuration" for a string.
        origin: String,
        /// toml's message, which names the key and the line.
        detail: String,
    },
    /// A value of a file is out of range.
    #[error("{origin}: {key}: {why}")]
    InvalidIn {
        /// The file.
        origin: String,
        /// Dotted key, e.g. `frame.rate_hz`.
        key: String,
        /// What is wrong.
        why: String,
    },
    /// A value is out of range.
    #[error("{key}: {why}")]
    Invalid {
        /// Dotted key, e.g. `frame.rate_hz`.
        key: String,
        /// What is wrong.
        why: String,
    },
}

impl Config {
    /// Reads and validates a TOML file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let origin = path.display().to_string();
        Self::parse(&text, &origin).map_err(|e| match e {
            ConfigError::Invalid { key, why } => ConfigError::InvalidIn { origin, key, why },
            e => e,
        })
    }

    /// Parses and validates TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        Self::parse(text, "configuration")
    }

    fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| ConfigError::Parse {
            origin: origin.to_string(),
            detail: with_mount_hint(e.to_string()),
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Flies on `estimator`: the CNN is cross-checked by the geometric
    /// estimator, the geometric and truth estimators fly alone.
    pub fn set_estimator(&mut self, estimator: Estimator) {
        self.estimator.primary = estimator;
        self.estimator.cross_check = estimator == Estimator::Cnn;
    }

    /// Flies the speed law `vmax_mps`, `vmin_mps` (paper Eq. (1)), with the
    /// Degraded speed no faster than vmin (left as set when vmin is 0: a
    /// Degraded frame must still move).
    pub fn set_speed_law(&mut self, vmax_mps: f32, vmin_mps: f32) {
        self.control.vmax_mps = vmax_mps;
        self.control.vmin_mps = vmin_mps;
        if vmin_mps > 0.0 {
            self.health.degraded_speed_mps = self.health.degraded_speed_mps.min(vmin_mps);
        }
    }

    /// The configuration as TOML (every key, with its value).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// [`Config::to_toml`] followed by the optional keys left unset (TOML has no
    /// null, so they are absent above), as comments that say what unset means:
    /// every key the executive reads, as `tunnel exec --print-config` prints it.
    pub fn to_toml_with_unset(&self) -> String {
        let unset: [(bool, &str); 3] = [
            (
                self.rt.priority.is_none(),
                "# rt.priority = 1..=99   unset: the normal scheduling policy (no SCHED_FIFO)",
            ),
            (
                self.rt.cpu.is_none(),
                "# rt.cpu = N             unset: any CPU (no pinning)",
            ),
            (
                self.ipc.root_path.is_none(),
                "# ipc.root_path = \"DIR\"  unset: iceoryx2's shared /tmp/iceoryx2/ (docs/SECURITY.md)",
            ),
        ];
        let mut text = self.to_toml();
        let lines: Vec<&str> = unset.iter().filter(|u| u.0).map(|u| u.1).collect();
        if !lines.is_empty() {
            text.push_str("\n# Optional keys left unset:\n");
            for l in lines {
                text.push_str(l);
                text.push('\n');
            }
        }
        text
    }

    /// Checks every value is in range; the error names the key
    /// (`section.key: why`). The ranges are [`crate::validate`]'s.
    pub fn validate(&self) -> Result<(), ConfigError> {
        crate::validate::config(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_toml() {
        let cfg = Config::default();
        cfg.validate().unwrap();
        assert_eq!(cfg.control.vmax_mps, 3.0);
        assert_eq!(cfg.control.vmin_mps, 1.0);
        let back = Config::from_toml_str(&cfg.to_toml()).unwrap();
        assert_eq!(back, cfg);
    }

    #[test]
    fn the_printed_configuration_names_the_unset_optional_keys_and_reads_back() {
        let text = Config::default().to_toml_with_unset();
        for key in ["# rt.priority", "# rt.cpu", "# ipc.root_path"] {
            assert!(text.contains(key), "{key} missing:\n{text}");
        }
        let back: Config = toml::from_str(&text).unwrap();
        assert_eq!(back.to_toml(), Config::default().to_toml());
        let mut set = Config::default();
        set.rt.priority = Some(80);
        set.rt.cpu = Some(1);
        set.ipc.root_path = Some("/run/tunnel".into());
        assert!(!set.to_toml_with_unset().contains("unset"));
    }

    #[test]
    fn unknown_keys_are_errors_naming_the_key() {
        for (text, key) in [
            ("[frame]\nrate = 60.0\n", "rate"),
            ("[health]\nstale_scans = 2\n", "stale_scans"),
            ("[nonsense]\n", "nonsense"),
            ("[lidar.top]\nbeams = 360\ntilt = 45.0\n", "tilt"),
            ("[budgets]\nfusion = 3\n", "fusion"),
            ("[budgets]\nlidar_us = 3\n", "lidar_us"),
        ] {
            let e = Config::from_toml_str(text).unwrap_err().to_string();
            assert!(e.contains(key), "{text:?} -> {e}");
        }
    }

    #[test]
    fn a_speed_law_caps_the_degraded_speed_at_vmin_but_never_to_zero() {
        let mut c = Config::default();
        c.set_speed_law(4.0, 0.5);
        assert_eq!((c.control.vmax_mps, c.control.vmin_mps), (4.0, 0.5));
        assert_eq!(c.health.degraded_speed_mps, 0.5);
        let mut c = Config::default();
        c.set_speed_law(4.0, 0.0);
        assert_eq!(c.health.degraded_speed_mps, 1.0, "vmin 0: left as set");
        assert!(c.validate().is_ok());
    }

    #[test]
    fn out_of_range_values_name_the_key() {
        for (text, key) in [
            ("[frame]\nrate_hz = 0.0\n", "frame.rate_hz"),
            ("[control]\nvmin_mps = 5.0\n", "control.vmin_mps"),
            // A zero vmax (and vmin) never flies: the key set is named, not
            // the degraded speed it would leave above vmax.
            (
                "[control]\nvmax_mps = 0.0\nvmin_mps = 0.0\n",
                "control.vmax_mps",
            ),
            // Alone, above the default vmin: vmax is named, not the order.
            ("[control]\nvmax_mps = 0.0\n", "control.vmax_mps"),
            (
                "[health]\ndegraded_speed_mps = 0.0\n",
                "health.degraded_speed_mps",
            ),
            ("[control]\nth = 1.5\n", "control.th"),
            ("[control]\nk_psi = -1.0\n", "control.k_psi"),
            (
                "[health]\nstale_scan_frames = 1\n",
                "health.stale_scan_frames",
            ),
            ("[budgets]\npolylabel_us = 0\n", "budgets.polylabel_us"),
            ("[budgets]\nattitude_us = 0\n", "budgets.attitude_us"),
            ("[budgets]\nframe_us = 20000\n", "budgets.frame_us"),
            ("[geometry]\nmax_cells = 4\n", "geometry.max_cells"),
            ("[ipc]\nprefix = \"a b\"\n", "ipc.prefix"),
            ("[rt]\npriority = 120\n", "rt"),
        ] {
            let e = Config::from_toml_str(text).unwrap_err();
            assert!(matches!(e, ConfigError::Invalid { .. }), "{text:?} -> {e}");
            assert!(e.to_string().starts_with(key), "{text:?} -> {e}");
        }
    }

    /// A full `[lidar.<name>]` table of the default mount with `key = value`.
    fn lidar_with(name: &str, key: &str, value: &str) -> String {
        let mut fields = vec![
            ("beams", "360".to_string()),
            ("angle_min_deg", "-180.0".to_string()),
            ("angle_increment_deg", "1.0".to_string()),
            ("tilt_deg", "45.0".to_string()),
            ("mount_offset_m", "[0.0, 0.0, 0.1]".to_string()),
            ("range_min_m", "0.1".to_string()),
            ("range_max_m", "30.0".to_string()),
            ("rate_hz", "60.0".to_string()),
        ];
        for f in &mut fields {
            if f.0 == key {
                f.1 = value.to_string();
            }
        }
        let body: Vec<String> = fields.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        format!("[lidar.{name}]\n{}\n", body.join("\n"))
    }

    /// One out-of-range value per key of every section; each must be an
    /// `Invalid` error that starts with its dotted key.
    fn bad_values() -> Vec<(String, String)> {
        let mut rows: Vec<(String, String)> = [
            ("frame", "rate_hz", "0.0"),
            ("frame", "rate_hz", "5000.0"),
            ("frame", "data_timeout_periods", "100.0"),
            ("frame", "data_timeout_periods", "nan"),
            ("frame", "scan_phase_offset_us", "20000"),
            ("estimator", "weights", "\"\""),
            ("attitude", "kp", "nan"),
            ("attitude", "kp", "500.0"),
            ("attitude", "ki", "-1.0"),
            ("attitude", "accel_gate_mps2", "100.0"),
            ("attitude", "max_dt_s", "-1.0"),
            ("attitude", "max_bias_radps", "9.0"),
            ("attitude", "max_rate_radps", "0.5"),
            ("attitude", "max_rate_radps", "inf"),
            ("attitude", "inclinometer_max_rad", "2.0"),
            ("attitude", "inclinometer_gate_rad", "0.5"),
            ("attitude", "inclinometer_acquire_rad", "1.0"),
            ("section", "min_filled_bins", "2"),
            ("section", "max_gap_bins", "200"),
            ("geometry", "epsilon_m", "5.0"),
            ("geometry", "precision_m", "0.0"),
            ("geometry", "max_cells", "4"),
            ("control", "vmax_mps", "50.0"),
            ("control", "vmin_mps", "5.0"),
            ("control", "rsc_m", "0.0"),
            ("control", "th", "1.5"),
            ("control", "k_psi", "100.0"),
            ("control", "ky", "100.0"),
            ("control", "kz", "-1.0"),
            ("control", "max_vy_mps", "0.0"),
            ("control", "max_vz_mps", "50.0"),
            ("control", "max_yaw_rate_radps", "100.0"),
            ("control", "max_accel_x_mps2", "0.0"),
            ("control", "max_accel_yz_mps2", "1000.0"),
            ("control", "max_yaw_accel_radps2", "1000.0"),
            ("control", "max_dt_s", "0.01"),
            ("forward", "max_turn_rad", "0.1"),
            ("forward", "follow_m", "0.0"),
            ("forward", "confirm_m", "100.0"),
            ("forward", "confirm_spread_rad", "1.0"),
            ("forward", "max_confirmed_turn_rad", "1.6"),
            ("forward", "coast_m", "-1.0"),
            ("forward", "coast_m", "25.0"),
            ("multi_scan", "cnn_sigma_rad", "0.0"),
            ("multi_scan", "geometric_sigma_rad", "0.6"),
            ("multi_scan", "geometric_sigma_per_residual", "-1.0"),
            ("multi_scan", "heading_noise", "11.0"),
            ("multi_scan", "turn_rate_noise", "-0.1"),
            ("multi_scan", "gate_sigmas", "0.5"),
            ("multi_scan", "restart_after_scans", "0"),
            ("multi_scan", "max_sigma_rad", "1.0"),
            ("ahead", "half_width_m", "0.0"),
            ("ahead", "window_m", "9.0"),
            ("ahead", "closing_slope", "1.5"),
            ("ahead", "margin_m", "0.0"),
            ("ahead", "brake_mps2", "100.0"),
            ("ahead", "latency_s", "-1.0"),
            ("junction", "opening_ratio", "1.0"),
            ("junction", "opening_points", "0"),
            ("junction", "junction_speed_mps", "0.0"),
            ("junction", "rearm_m", "1000.0"),
            ("junction", "settle_m", "0.0"),
            ("junction", "after_junction_m", "-1.0"),
            ("junction", "after_junction_m", "500.0"),
            ("health", "stale_scan_frames", "4294967295"),
            ("health", "stale_imu_frames", "0"),
            ("health", "overrun_frames", "1000"),
            ("health", "min_points", "2"),
            ("health", "min_points", "1000"),
            ("health", "disagree_rad", "1e9"),
            ("health", "recovery_frames", "100000"),
            ("health", "half_span_m", "0.9"),
            ("health", "degraded_speed_mps", "5.0"),
            ("health", "degraded_speed_mps", "0.0"),
            ("health", "max_scan_age_ms", "0.5"),
            ("health", "max_release_lateness_periods", "0.05"),
            ("health", "max_release_lateness_periods", "1.5"),
            ("health", "max_scan_age_ms", "5000.0"),
            ("envelope", "min_sector_returns", "0.0"),
            ("envelope", "min_sector_returns", "1.5"),
            ("envelope", "max_residual_m", "nan"),
            ("envelope", "max_residual_m", "2.0"),
            ("envelope", "min_inlier_fraction", "0.0"),
            ("envelope", "min_inlier_fraction", "1.5"),
            ("envelope", "min_in_window", "0.0"),
            ("envelope", "max_cnn_radius_m", "25.0"),
            ("envelope", "cnn_shrink_above_m", "0.5"),
            ("envelope", "cnn_shrink_above_m", "nan"),
            ("envelope", "max_geometric_radius_m", "12.0"),
            ("envelope", "max_rc_fraction", "-0.5"),
            ("budgets", "frame_us", "20000"),
            ("budgets", "frame_us", "0"),
            ("lidar", "max_pair_skew_ms", "0.0"),
            ("lidar", "max_pair_skew_ms", "500.0"),
            ("ipc", "prefix", "\"a b\""),
            ("ipc", "root_path", "\"relative/dir\""),
            ("rt", "priority", "120"),
            ("rt", "cpu", "100000"),
        ]
        .iter()
        .map(|(sec, key, v)| (format!("[{sec}]\n{key} = {v}\n"), format!("{sec}.{key}")))
        .collect();
        rows.push((
            "[estimator]\nprimary = \"truth\"\ncross_check = true\n".into(),
            "estimator.cross_check".into(),
        ));
        for t in &TABLE {
            let key = t.budget_key();
            rows.push((format!("[budgets]\n{key} = 0\n"), format!("budgets.{key}")));
            rows.push((
                format!("[budgets]\n{key} = 6000\n"),
                format!("budgets.{key}"),
            ));
        }
        for name in ["top", "bottom"] {
            for (key, v) in [
                ("beams", "2"),
                ("angle_min_deg", "400.0"),
                ("angle_increment_deg", "2.0"),
                ("angle_increment_deg", "0.0"),
                ("tilt_deg", "90.0"),
                ("range_min_m", "-1.0"),
                ("range_max_m", "1000.0"),
                ("range_min_m", "40.0"),
                ("mount_offset_m", "[0.0, 0.0, 5.0]"),
                ("rate_hz", "0.0"),
                ("rate_hz", "500.0"),
            ] {
                rows.push((lidar_with(name, key, v), format!("lidar.{name}.{key}")));
            }
        }
        rows
    }

    #[test]
    fn every_key_has_a_range_and_its_error_names_it() {
        let rows = bad_values();
        for (text, key) in &rows {
            let e = Config::from_toml_str(text).unwrap_err();
            assert!(matches!(e, ConfigError::Invalid { .. }), "{text:?} -> {e}");
            assert!(
                e.to_string().starts_with(&format!("{key}: ")),
                "{text:?} -> {e}"
            );
        }
        // Every numeric key of every section appears in the table.
        let defaults: toml::Table = toml::from_str(&Config::default().to_toml()).unwrap();
        for (section, table) in &defaults {
            let mut keys = Vec::new();
            collect_numeric_keys(section, table, &mut keys);
            for key in keys {
                assert!(
                    rows.iter().any(|(_, k)| *k == key),
                    "{key} has no out-of-range case"
                );
            }
        }
    }

    /// The dotted keys of every number (or array of numbers) under `value`.
    fn collect_numeric_keys(prefix: &str, value: &toml::Value, out: &mut Vec<String>) {
        match value {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    collect_numeric_keys(&format!("{prefix}.{k}"), v, out);
                }
            }
            toml::Value::Integer(_) | toml::Value::Float(_) | toml::Value::Array(_) => {
                out.push(prefix.to_string())
            }
            _ => {}
        }
    }

    #[test]
    fn keys_of_the_wrong_kind_are_parse_errors_naming_the_key() {
        for (text, key) in [
            ("[frame]\nrelease = \"later\"\n", "release"),
            ("[frame]\nalign_to_scan = 3\n", "align_to_scan"),
            ("[estimator]\nprimary = \"magic\"\n", "primary"),
            ("[estimator]\ncross_check = \"yes\"\n", "cross_check"),
            ("[lidar]\nstrict = 1\n", "strict"),
            ("[rt]\nmlockall = 3\n", "mlockall"),
            ("[rt]\nrequired = \"no\"\n", "required"),
            ("[health]\nstale_scan_frames = -1\n", "stale_scan_frames"),
        ] {
            let e = Config::from_toml_str(text).unwrap_err();
            assert!(matches!(e, ConfigError::Parse { .. }), "{text:?} -> {e}");
            assert!(e.to_string().contains(key), "{text:?} -> {e}");
        }
    }

    #[test]
    fn the_period_is_rounded_once_and_derived_everywhere() {
        let mut f = FrameConfig::default();
        assert_eq!(f.period_ns(), 16_666_667);
        // At 60 Hz the rounded period gives the same f32 step as 1/rate.
        assert_eq!(f.period_s(), (1.0 / f.rate_hz) as f32);
        f.data_timeout_periods = 1.5;
        assert_eq!(f.data_timeout_ns(), 25_000_000);
        f.rate_hz = 7.0;
        assert_eq!(f.period_ns(), 142_857_143);
    }

    #[test]
    fn budgets_are_keyed_by_task_name() {
        let cfg = Config::from_toml_str("[budgets]\ncontrol_us = 7\nframe_us = 4000\n").unwrap();
        assert_eq!(cfg.budgets.task_us("control"), Some(7));
        assert_eq!(cfg.budgets.task_us_at(TASK_COUNT - 1), Some(7));
        assert_eq!(cfg.budgets.frame_us, 4000);
        assert_eq!(cfg.budgets.task_us("nonsense"), None);
        let toml = cfg.to_toml();
        for key in [
            "attitude_us",
            "polylabel_us",
            "control_us = 7",
            "frame_us = 4000",
        ] {
            assert!(toml.contains(key), "{key} in {toml}");
        }
        let e = Config::from_toml_str("[budgets]\ncontrol_us = -1\n").unwrap_err();
        assert!(e.to_string().contains("control_us"), "{e}");
    }

    #[test]
    fn the_branch_is_named_in_lowercase() {
        use tunnel_tasks::junction::Branch;
        let cfg = Config::from_toml_str("[junction]\nbranch = \"left\"\n").unwrap();
        assert_eq!(cfg.junction.branch, Branch::Left);
        assert_eq!(Config::default().junction.branch, Branch::Straight);
        let e = Config::from_toml_str("[junction]\nbranch = \"up\"\n").unwrap_err();
        assert!(e.to_string().contains("branch"), "{e}");
    }

    #[test]
    fn missing_file_names_the_file() {
        let e = Config::from_file(Path::new("/nonexistent/exec.toml")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/exec.toml"), "{e}");
    }

    #[test]
    fn a_value_out_of_range_in_a_file_names_the_file_and_the_key() {
        let path =
            std::env::temp_dir().join(format!("tunnel-config-{}-range.toml", std::process::id()));
        std::fs::write(&path, "[control]\nvmax_mps = -1.0\n").unwrap();
        let e = Config::from_file(&path).unwrap_err().to_string();
        std::fs::remove_file(&path).ok();
        assert!(
            e.contains(&*path.to_string_lossy()) && e.contains("control.vmax_mps"),
            "{e}"
        );
    }

    #[test]
    fn a_mount_given_in_part_names_every_key_it_needs() {
        let e = Config::from_toml_str("[lidar.top]\ntilt_deg = 20.0\n").unwrap_err();
        let e = e.to_string();
        assert!(e.contains("missing field `beams`"), "{e}");
        assert!(
            e.contains("describes the whole sensor") && e.contains("range_max_m"),
            "{e}"
        );
        // Other sections fill in defaults key by key, and other errors are left as they are.
        assert!(Config::from_toml_str("[control]\nk_psi = 2.0\n").is_ok());
        let e = Config::from_toml_str("[control]\nvmax_mps = \"fast\"\n").unwrap_err();
        assert!(!e.to_string().contains("whole sensor"), "{e}");
    }

    #[test]
    fn a_hokuyo_configuration_is_accepted() {
        let text = "[lidar.top]\nbeams = 1081\nangle_min_deg = -135.0\nangle_increment_deg = 0.25\n\
                    tilt_deg = 45.0\nmount_offset_m = [0.0, 0.0, 0.1]\nrange_min_m = 0.06\nrange_max_m = 30.0\n";
        let cfg = Config::from_toml_str(text).unwrap();
        assert_eq!(cfg.lidar.top.beams, 1081);
        assert_eq!(cfg.lidar.bottom.beams, 360);
    }
}
