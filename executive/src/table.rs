//! The frame's task table: every task of one frame, in the paper's order,
//! with the budget key that bounds it. The executive runs exactly this list.

use crate::config::Budgets;

/// One task of the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Task {
    /// Drain the IMU queue into the complementary filter (roll, pitch).
    Attitude,
    /// Both scans → stabilized 3D points (`tunnel_tasks::fusion`).
    Fusion,
    /// Points → the 3×60×80 network image (`tunnel_tasks::raster`).
    Raster,
    /// Image → ψd by the CNN (`tunnel_models::YawNet`).
    Cnn,
    /// Points → ψd by the geometric estimator (`tunnel_models::geometric`).
    Geometric,
    /// Points rotated by −ψd → star-shaped section (`tunnel_tasks::section`).
    Section,
    /// Ramer–Douglas–Peucker (`tunnel_tasks::rdp`).
    Simplify,
    /// Pole of inaccessibility: circle C (`tunnel_tasks::polylabel`).
    Polylabel,
    /// ψd and C → velocity command (`tunnel_tasks::control`).
    Control,
}

/// The frame, in order. Perception tasks (fusion … polylabel) run only in a
/// frame that has a new scan; attitude and control run in every frame.
pub const TABLE: [Task; 9] = [
    Task::Attitude,
    Task::Fusion,
    Task::Raster,
    Task::Cnn,
    Task::Geometric,
    Task::Section,
    Task::Simplify,
    Task::Polylabel,
    Task::Control,
];

impl Task {
    /// Name used in budgets, histograms and reports.
    pub const fn name(self) -> &'static str {
        match self {
            Task::Attitude => "attitude",
            Task::Fusion => "fusion",
            Task::Raster => "raster",
            Task::Cnn => "cnn",
            Task::Geometric => "geometric",
            Task::Section => "section",
            Task::Simplify => "simplify",
            Task::Polylabel => "polylabel",
            Task::Control => "control",
        }
    }

    /// Position in [`TABLE`] (and in `TelemetrySample::task_time_us`).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// This task's budget, µs.
    pub fn budget_us(self, b: &Budgets) -> u32 {
        match self {
            Task::Attitude => b.attitude_us,
            Task::Fusion => b.fusion_us,
            Task::Raster => b.raster_us,
            Task::Cnn => b.cnn_us,
            Task::Geometric => b.geometric_us,
            Task::Section => b.section_us,
            Task::Simplify => b.simplify_us,
            Task::Polylabel => b.polylabel_us,
            Task::Control => b.control_us,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_in_paper_order_and_indices_match() {
        for (i, t) in TABLE.iter().enumerate() {
            assert_eq!(t.index(), i);
        }
        assert!(TABLE.len() <= tunnel_ipc::MAX_TASKS);
        let names: Vec<_> = TABLE.iter().map(|t| t.name()).collect();
        assert_eq!(
            names,
            [
                "attitude",
                "fusion",
                "raster",
                "cnn",
                "geometric",
                "section",
                "simplify",
                "polylabel",
                "control"
            ]
        );
    }
}
