//! The task table built: every task of [`TABLE`] with its budget in the
//! budget table, run in order over one frame's [`Step`], each timed on both
//! clocks (the budget bounds CPU time, the telemetry shows wall time). The
//! record of each task's latest execution is kept for the runner's frame
//! records and the telemetry, so nothing downstream has to recompute it.

use crate::frame_error::FrameError;
use crate::table::{Runs, TABLE};
use crate::task::{Build, FrameTask, Step};
use tunnel_timing::{BudgetTable, HistogramBounds, MAX_TASKS, TaskId, TaskRecord};

/// One built task of the table.
struct Entry {
    runs: Runs,
    id: TaskId,
    task: Box<dyn FrameTask>,
    /// Its execution in the latest frame (`None`: it did not run).
    last: Option<TaskRecord>,
}

/// The frame's tasks, in table order, with their budgets.
pub struct Schedule {
    entries: heapless::Vec<Entry, MAX_TASKS>,
    budgets: BudgetTable,
}

impl Schedule {
    /// Builds every task of [`TABLE`] and adds its budget (setup: allocates).
    pub fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        let mut budgets = BudgetTable::new(HistogramBounds::default());
        let mut entries = heapless::Vec::new();
        for (i, spec) in TABLE.iter().enumerate() {
            let budget_us = b.config.budgets.task_us_at(i).unwrap_or(0);
            let entry = Entry {
                runs: spec.runs,
                id: budgets.add(spec.name, budget_us)?,
                task: (spec.build)(b)?,
                last: None,
            };
            if entries.push(entry).is_err() {
                return Err(tunnel_timing::BudgetAddError::Full(spec.name).into());
            }
        }
        Ok(Self { entries, budgets })
    }

    /// Warms every task up on the calling thread.
    pub fn warm_up(&mut self) {
        for e in self.entries.iter_mut() {
            e.task.warm_up();
        }
    }

    /// Runs the table's tasks for one frame, perception only with a new
    /// scan; returns whether any task's CPU time was over its budget.
    pub fn run(&mut self, step: &mut Step<'_, '_>, scan_fresh: bool) -> bool {
        let mut overrun = false;
        for e in self.entries.iter_mut() {
            e.last = None;
            if e.runs == Runs::OnNewScan && !scan_fresh {
                continue;
            }
            let timer = self.budgets.start(e.id);
            e.task.process(step);
            e.last = self.budgets.stop(timer).ok();
            // A stall (wall time only) is the platform's, not the task's.
            overrun |= e.last.is_some_and(|r| r.overrun);
        }
        overrun
    }

    /// Tells every task the watchdog commanded `sent_mps` instead.
    pub fn commanded_instead(&mut self, sent_mps: [f32; 4]) {
        for e in self.entries.iter_mut() {
            e.task.commanded_instead(sent_mps);
        }
    }

    /// Each task's execution in the latest frame, in table order (`None`:
    /// it did not run).
    pub fn last_records(&self) -> impl Iterator<Item = Option<TaskRecord>> + '_ {
        self.entries.iter().map(|e| e.last)
    }

    /// The per-task budgets, histograms, overrun and stall counters.
    pub fn budgets(&self) -> &BudgetTable {
        &self.budgets
    }

    /// Tasks in the table.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// The table has no task.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}
