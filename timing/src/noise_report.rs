//! The platform-noise report (`tunnel noise --report`): the figures of [`crate::noise`] and
//! the conditions they were measured under, written by the noise probe and read back by
//! certification, one type for both.

use crate::noise::NoiseFigures;
use crate::tracefs::Attribution;

/// The `--report` JSON: the figures and the conditions they were measured under.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct NoiseFile {
    /// `--duration`, s.
    pub duration_s: f64,
    /// CPUs the probe ran on.
    pub cpus: Vec<usize>,
    /// Scheduling policy obtained.
    pub policy: String,
    /// Priority obtained.
    pub priority: i32,
    /// `uname -r`.
    pub kernel: String,
    /// What was measured.
    #[serde(flatten)]
    pub figures: NoiseFigures,
    /// With `--trace-irqs`: the guest interrupt time inside each of the longest charged
    /// interruptions, most charged first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attribution: Option<Vec<Attribution>>,
}
