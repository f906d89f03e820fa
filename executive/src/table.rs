//! The frame's task table: every task of one frame, in the paper's order,
//! each declared once — its name (which keys its budget, `[budgets]
//! <name>_us`, its histogram and its report row), its default budget, when it
//! runs and the [`FrameTask`] type that does the work. The executive builds
//! and runs exactly this list ([`crate::schedule::Schedule`]); adding a task is
//! one entry here and one task type in [`crate::task`].
//!
//! ```
//! use tunnel_executive::table::{Runs, TABLE, index_of};
//! assert_eq!(TABLE[0].name, "attitude");
//! assert_eq!(TABLE[1].budget_key(), "fusion_us");
//! assert_eq!(TABLE[1].runs, Runs::OnNewScan);
//! assert_eq!(index_of("control"), Some(TABLE.len() - 1));
//! ```

use crate::frame_error::FrameError;
use crate::task::ahead::AheadTask;
use crate::task::attitude::AttitudeTask;
use crate::task::cnn::CnnTask;
use crate::task::control::ControlTask;
use crate::task::forward::ForwardTask;
use crate::task::fusion::FusionTask;
use crate::task::geometric::GeometricTask;
use crate::task::polylabel::PolylabelTask;
use crate::task::raster::RasterTask;
use crate::task::section::SectionTask;
use crate::task::simplify::SimplifyTask;
use crate::task::{Build, FrameTask};

/// Which frames a task runs in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Runs {
    /// Every frame.
    EveryFrame,
    /// Only a frame with a new scan (perception).
    OnNewScan,
}

/// Builds one task of the table (setup: may allocate and fail).
pub type BuildFn = fn(&mut Build<'_>) -> Result<Box<dyn FrameTask>, FrameError>;

/// One task of the frame, declared once.
#[derive(Debug, Clone, Copy)]
pub struct TaskSpec {
    /// Name used in budgets, histograms and reports.
    pub name: &'static str,
    /// Budget when `[budgets]` does not set one (CPU time), µs.
    pub default_budget_us: u32,
    /// Which frames it runs in.
    pub runs: Runs,
    /// Builds it from the configuration.
    pub build: BuildFn,
}

impl TaskSpec {
    /// Its key under `[budgets]`: `<name>_us`.
    pub fn budget_key(&self) -> String {
        format!("{}_us", self.name)
    }
}

const fn task<T: FrameTask + 'static>(
    name: &'static str,
    default_budget_us: u32,
    runs: Runs,
) -> TaskSpec {
    TaskSpec {
        name,
        default_budget_us,
        runs,
        build: crate::task::build::<T>,
    }
}

/// The frame, in order. Perception tasks (fusion … polylabel) run only in a
/// frame that has a new scan; attitude and control run in every frame.
/// Default budgets are generous against the medians measured on a 2-core VM,
/// far below the 16.7 ms period.
pub const TABLE: [TaskSpec; 11] = [
    // Drain the IMU queue into the complementary filter (roll, pitch).
    task::<AttitudeTask>("attitude", 200, Runs::EveryFrame),
    // Both scans → stabilized 3D points (`tunnel_tasks::fusion`).
    task::<FusionTask>("fusion", 300, Runs::OnNewScan),
    // Points → the 3×60×80 network image (`tunnel_tasks::raster`).
    task::<RasterTask>("raster", 200, Runs::OnNewScan),
    // Image → ψd by the CNN (`tunnel_models::YawNet`).
    task::<CnnTask>("cnn", 1500, Runs::OnNewScan),
    // Points → ψd by the geometric estimator; the ψd to steer on is chosen.
    task::<GeometricTask>("geometric", 1500, Runs::OnNewScan),
    // ψd held against the heading of travel (`tunnel_tasks::forward`).
    task::<ForwardTask>("forward", 200, Runs::OnNewScan),
    // Points rotated by −ψd → star-shaped section (`tunnel_tasks::section`).
    task::<SectionTask>("section", 300, Runs::OnNewScan),
    // Ramer–Douglas–Peucker (`tunnel_tasks::rdp`).
    task::<SimplifyTask>("simplify", 300, Runs::OnNewScan),
    // Pole of inaccessibility: circle C (`tunnel_tasks::polylabel`).
    task::<PolylabelTask>("polylabel", 500, Runs::OnNewScan),
    // The rings' reach ahead: a wall across the passage (`tunnel_tasks::ahead`).
    task::<AheadTask>("ahead", 200, Runs::OnNewScan),
    // ψd and C → velocity command (`tunnel_tasks::control`).
    task::<ControlTask>("control", 100, Runs::EveryFrame),
];

/// Tasks in the frame.
pub const TASK_COUNT: usize = TABLE.len();

// The table fits the budget table and the telemetry sample.
const _: () = assert!(TASK_COUNT <= tunnel_timing::MAX_TASKS);

/// Position in [`TABLE`] (and in `TelemetrySample::task_time_us`) of the task
/// called `name`.
pub fn index_of(name: &str) -> Option<usize> {
    TABLE.iter().position(|t| t.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_in_paper_order_with_todays_budget_keys() {
        let keys: Vec<_> = TABLE.iter().map(TaskSpec::budget_key).collect();
        assert_eq!(
            keys,
            [
                "attitude_us",
                "fusion_us",
                "raster_us",
                "cnn_us",
                "geometric_us",
                "forward_us",
                "section_us",
                "simplify_us",
                "polylabel_us",
                "ahead_us",
                "control_us"
            ]
        );
        for (i, t) in TABLE.iter().enumerate() {
            assert_eq!(index_of(t.name), Some(i));
            let perception = !matches!(t.name, "attitude" | "control");
            assert_eq!(t.runs == Runs::OnNewScan, perception, "{}", t.name);
        }
    }
}
