//! The per-task budget table: each task's worst-case execution-time budget, its measured
//! times and its overrun counters (total and consecutive, as the executive's watchdog needs
//! "over budget on K consecutive frames").
//!
//! A budget bounds the task's *execution time*: the CPU time its thread consumed
//! (`CLOCK_THREAD_CPUTIME_ID`, see [`crate::cputime`]), as in AUTOSAR OS timing protection
//! and POSIX execution-time clocks. Each execution is recorded with both clocks:
//!
//! - **overrun**: CPU time > budget — the task itself ran too long. Overruns feed the
//!   consecutive counter the watchdog reads ([`BudgetTable::over_budget_for`]) and a task's
//!   `pass`.
//! - **stall**: wall time > budget while CPU time ≤ budget — the platform (preemption, a
//!   blocked call, a hypervisor stall of the vCPU) kept the task from running. Counted as
//!   evidence, not a failure of the task.
//!
//! The histogram holds wall times (the task's response time, what reports and certification
//! show as its percentiles); the largest CPU time is kept beside it. Deadlines and the frame
//! budget are wall-clock checks made by the executive, not here.
//!
//! The table is filled before the first frame ([`BudgetTable::add`] allocates the task's
//! histogram); timing a task each frame ([`BudgetTable::start`] / [`BudgetTable::stop`],
//! [`BudgetTable::time`], or [`BudgetTable::record`] with a measured [`ExecutionTime`])
//! never allocates.
//!
//! ```
//! use tunnel_timing::{BudgetTable, ExecutionTime, HistogramBounds};
//! let mut table = BudgetTable::new(HistogramBounds::default());
//! let fusion = table.add("fusion", 500).unwrap();
//! let timer = table.start(fusion);
//! // ... run fusion ...
//! let rec = table.stop(timer).unwrap();
//! assert_eq!(rec.overrun, rec.time.cpu_ns > 500_000);
//! assert_eq!(table.stats(fusion).unwrap().histogram.count(), 1);
//!
//! // 900 µs of wall time of which 40 µs executing: the platform stalled it.
//! let rec = table.record(fusion, ExecutionTime { wall_ns: 900_000, cpu_ns: 40_000 }).unwrap();
//! assert!(rec.stall && !rec.overrun);
//! ```

use crate::clock::NS_PER_US;
use crate::cputime::{ExecutionTime, ExecutionTimer};
use crate::histogram::{HistogramBounds, HistogramCreateError, LatencyHistogram, PercentilesUs};

/// Most tasks one table holds. The one definition of the frame's task
/// capacity: `tunnel-ipc` sizes `TelemetrySample::task_time_us` by it (and
/// re-exports it), so a table always fits the telemetry it is reported in.
pub const MAX_TASKS: usize = 12;

/// Index of a task in the [`BudgetTable`] that returned it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub struct TaskId(u8);

impl TaskId {
    /// Position of the task in its table (order of `add`).
    #[inline]
    pub fn index(self) -> usize {
        usize::from(self.0)
    }
}

/// What is kept for one task.
#[derive(Debug, Clone)]
pub struct TaskStats {
    /// Task name (paper order: fusion, raster, inference, ...).
    pub name: &'static str,
    /// Worst-case execution-time (CPU-time) budget, µs.
    pub budget_us: u32,
    /// Wall times (start to end, the task's response time), ns.
    pub histogram: LatencyHistogram,
    /// Largest CPU time of one execution, ns.
    pub cpu_max_ns: u64,
    /// Executions whose CPU time exceeded the budget.
    pub overruns: u64,
    /// Executions whose wall time exceeded the budget while their CPU time stayed within it
    /// (the platform kept the task from running).
    pub stalls: u64,
    /// CPU overruns in a row up to the latest execution (0 after one within budget).
    pub consecutive_overruns: u32,
    /// Longest run of consecutive overruns seen.
    pub max_consecutive_overruns: u32,
    /// Wall and CPU time of the latest execution, ns.
    pub last: ExecutionTime,
}

impl TaskStats {
    /// The budget in ns.
    #[inline]
    pub fn budget_ns(&self) -> u64 {
        u64::from(self.budget_us).saturating_mul(NS_PER_US)
    }
}

/// The outcome of timing one task execution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskRecord {
    /// Which task.
    pub task: TaskId,
    /// Its wall and CPU time, ns.
    pub time: ExecutionTime,
    /// Its CPU time exceeded the budget.
    pub overrun: bool,
    /// Its wall time exceeded the budget, its CPU time did not (never together with
    /// `overrun`).
    pub stall: bool,
    /// Overruns in a row including this one (0 if this one was within budget).
    pub consecutive_overruns: u32,
}

/// A running measurement of one task, from [`BudgetTable::start`].
#[derive(Debug, Clone, Copy)]
#[must_use = "pass the timer to BudgetTable::stop to record the task"]
pub struct TaskTimer {
    task: TaskId,
    timer: ExecutionTimer,
}

impl TaskTimer {
    /// The task being timed.
    #[inline]
    pub fn task(&self) -> TaskId {
        self.task
    }
}

/// Why a task cannot be added to the table.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BudgetAddError {
    /// The table already holds [`MAX_TASKS`] tasks.
    #[error("budget table is full ({MAX_TASKS} tasks); cannot add {0:?}")]
    Full(&'static str),
    /// A task of that name is already in the table.
    #[error("task {0:?} is already in the budget table")]
    Duplicate(&'static str),
    /// The budget is 0 µs.
    #[error("task {0:?}: budget must be > 0 us")]
    ZeroBudget(&'static str),
    /// The histogram bounds of the table are invalid.
    #[error(transparent)]
    Histogram(#[from] HistogramCreateError),
}

/// Why a task execution could not be recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum BudgetRecordError {
    /// The id does not belong to this table.
    #[error("task id {0:?} is not in this budget table")]
    UnknownTask(TaskId),
}

/// Per-task summary for reports (µs). In JSON the wall-time percentiles are flattened beside
/// the counters: `{"name", "budget_us", "count", "p50", ..., "max", "cpu_max_us", "overruns",
/// "stalls", "max_consecutive_overruns", "pass"}`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TaskSummary {
    /// Task name (borrowed from the table when summarised, owned when read back).
    pub name: std::borrow::Cow<'static, str>,
    /// Budget, µs.
    pub budget_us: u32,
    /// Wall-time (response-time) percentiles, µs.
    #[serde(flatten)]
    pub time_us: PercentilesUs,
    /// Largest CPU time of one execution, µs.
    pub cpu_max_us: f64,
    /// Executions whose CPU time exceeded the budget.
    pub overruns: u64,
    /// Executions over budget in wall time only (platform stalls, see [`TaskStats::stalls`]).
    pub stalls: u64,
    /// Longest run of consecutive overruns.
    pub max_consecutive_overruns: u32,
    /// No execution's CPU time exceeded the budget (stalls do not fail a task).
    pub pass: bool,
}

/// Fixed-capacity table of tasks with budgets, histograms and overrun counters.
#[derive(Debug, Clone)]
pub struct BudgetTable {
    bounds: HistogramBounds,
    tasks: heapless::Vec<TaskStats, MAX_TASKS>,
}

impl BudgetTable {
    /// An empty table whose task histograms will use `bounds` (ns).
    pub fn new(bounds: HistogramBounds) -> Self {
        Self {
            bounds,
            tasks: heapless::Vec::new(),
        }
    }

    /// Adds a task with its budget in µs and allocates its histogram. Not for the frame path.
    pub fn add(&mut self, name: &'static str, budget_us: u32) -> Result<TaskId, BudgetAddError> {
        if budget_us == 0 {
            return Err(BudgetAddError::ZeroBudget(name));
        }
        if self.tasks.iter().any(|t| t.name == name) {
            return Err(BudgetAddError::Duplicate(name));
        }
        if self.tasks.is_full() {
            return Err(BudgetAddError::Full(name));
        }
        let id = TaskId(u8::try_from(self.tasks.len()).map_err(|_| BudgetAddError::Full(name))?);
        let stats = TaskStats {
            name,
            budget_us,
            histogram: LatencyHistogram::new(self.bounds)?,
            cpu_max_ns: 0,
            overruns: 0,
            stalls: 0,
            consecutive_overruns: 0,
            max_consecutive_overruns: 0,
            last: ExecutionTime::default(),
        };
        self.tasks
            .push(stats)
            .map_err(|_| BudgetAddError::Full(name))?;
        Ok(id)
    }

    /// Number of tasks.
    #[inline]
    pub fn len(&self) -> usize {
        self.tasks.len()
    }

    /// The table holds no task.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.tasks.is_empty()
    }

    /// The id of the task called `name`.
    pub fn id(&self, name: &str) -> Option<TaskId> {
        self.tasks
            .iter()
            .position(|t| t.name == name)
            .and_then(|i| u8::try_from(i).ok())
            .map(TaskId)
    }

    /// Starts timing `task` now, on both clocks of the calling thread (stop it on the same
    /// thread).
    #[inline]
    pub fn start(&self, task: TaskId) -> TaskTimer {
        TaskTimer {
            task,
            timer: ExecutionTimer::start(),
        }
    }

    /// Stops `timer` and records the execution's wall and CPU time. Frame path: no
    /// allocation.
    #[inline]
    pub fn stop(&mut self, timer: TaskTimer) -> Result<TaskRecord, BudgetRecordError> {
        self.record(timer.task, timer.timer.stop())
    }

    /// Times `f` as an execution of `task` (start, `f`, stop).
    #[inline]
    pub fn time<R>(
        &mut self,
        task: TaskId,
        f: impl FnOnce() -> R,
    ) -> Result<(R, TaskRecord), BudgetRecordError> {
        let t = self.start(task);
        let r = f();
        self.stop(t).map(|rec| (r, rec))
    }

    /// Records one execution of `task` measured as `time` (wall and CPU ns), updating its
    /// histogram (wall time), largest CPU time and overrun (CPU time > budget) and stall
    /// (wall time > budget ≥ CPU time) counters. Frame path: no allocation.
    pub fn record(
        &mut self,
        task: TaskId,
        time: ExecutionTime,
    ) -> Result<TaskRecord, BudgetRecordError> {
        let t = self
            .tasks
            .get_mut(task.index())
            .ok_or(BudgetRecordError::UnknownTask(task))?;
        t.histogram.record(time.wall_ns);
        t.cpu_max_ns = t.cpu_max_ns.max(time.cpu_ns);
        t.last = time;
        let budget_ns = t.budget_ns();
        let overrun = crate::verdict::overran(time.cpu_ns, budget_ns);
        let stall = crate::verdict::stalled(time.wall_ns, time.cpu_ns, budget_ns);
        if stall {
            t.stalls = t.stalls.saturating_add(1);
        }
        if overrun {
            t.overruns = t.overruns.saturating_add(1);
            t.consecutive_overruns = t.consecutive_overruns.saturating_add(1);
            t.max_consecutive_overruns = t.max_consecutive_overruns.max(t.consecutive_overruns);
        } else {
            t.consecutive_overruns = 0;
        }
        Ok(TaskRecord {
            task,
            time,
            overrun,
            stall,
            consecutive_overruns: t.consecutive_overruns,
        })
    }

    /// The stats of `task`.
    #[inline]
    pub fn stats(&self, task: TaskId) -> Option<&TaskStats> {
        self.tasks.get(task.index())
    }

    /// All tasks in table order.
    pub fn iter(&self) -> impl Iterator<Item = (TaskId, &TaskStats)> {
        self.tasks
            .iter()
            .enumerate()
            .map(|(i, t)| (TaskId(i as u8), t))
    }

    /// The first task (in table order) whose CPU time is over budget on at least `k`
    /// consecutive executions, with its current count — the watchdog's "overrun on K frames"
    /// check (stalls do not count). `k == 0` is treated as 1.
    pub fn over_budget_for(&self, k: u32) -> Option<(TaskId, u32)> {
        let k = k.max(1);
        self.iter()
            .find(|(_, t)| t.consecutive_overruns >= k)
            .map(|(id, t)| (id, t.consecutive_overruns))
    }

    /// Total overruns (CPU time over budget) over all tasks.
    pub fn total_overruns(&self) -> u64 {
        self.tasks
            .iter()
            .fold(0u64, |a, t| a.saturating_add(t.overruns))
    }

    /// Total stalls (wall time over budget, CPU time within) over all tasks.
    pub fn total_stalls(&self) -> u64 {
        self.tasks
            .iter()
            .fold(0u64, |a, t| a.saturating_add(t.stalls))
    }

    /// Clears histograms and counters of every task, keeping tasks and budgets (no allocation).
    pub fn reset(&mut self) {
        for t in self.tasks.iter_mut() {
            t.histogram.reset();
            t.cpu_max_ns = 0;
            t.overruns = 0;
            t.stalls = 0;
            t.consecutive_overruns = 0;
            t.max_consecutive_overruns = 0;
            t.last = ExecutionTime::default();
        }
    }

    /// Summary of `task` for reports.
    pub fn summary(&self, task: TaskId) -> Option<TaskSummary> {
        self.stats(task).map(|t| TaskSummary {
            name: std::borrow::Cow::Borrowed(t.name),
            budget_us: t.budget_us,
            time_us: t.histogram.summary(),
            cpu_max_us: t.cpu_max_ns as f64 / NS_PER_US as f64,
            overruns: t.overruns,
            stalls: t.stalls,
            max_consecutive_overruns: t.max_consecutive_overruns,
            pass: t.overruns == 0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cputime::spin_cpu;

    fn table() -> (BudgetTable, TaskId, TaskId) {
        let mut t = BudgetTable::new(HistogramBounds::default());
        let a = t.add("fusion", 100).unwrap();
        let b = t.add("raster", 50).unwrap();
        (t, a, b)
    }

    /// An execution that ran (CPU time = wall time) for `ns`.
    fn ran(ns: u64) -> ExecutionTime {
        ExecutionTime {
            wall_ns: ns,
            cpu_ns: ns,
        }
    }

    #[test]
    fn add_rejects_duplicates_zero_budget_and_overflow() {
        let (mut t, _, _) = table();
        assert_eq!(t.add("fusion", 1), Err(BudgetAddError::Duplicate("fusion")));
        assert_eq!(t.add("x", 0), Err(BudgetAddError::ZeroBudget("x")));
        const NAMES: [&str; 16] = [
            "t0", "t1", "t2", "t3", "t4", "t5", "t6", "t7", "t8", "t9", "t10", "t11", "t12", "t13",
            "t14", "t15",
        ];
        for name in NAMES.iter().take(MAX_TASKS - 2) {
            t.add(name, 1).unwrap();
        }
        assert_eq!(t.len(), MAX_TASKS);
        assert_eq!(t.add("one_more", 1), Err(BudgetAddError::Full("one_more")));
        assert_eq!(t.id("raster").map(TaskId::index), Some(1));
        assert_eq!(t.id("nope"), None);
    }

    #[test]
    fn overruns_and_consecutive_counts() {
        let (mut t, a, b) = table();
        // fusion: budget 100 µs. Pattern: ok, over, over, over, ok, over.
        let pattern = [50_000, 150_000, 100_001, 200_000, 100_000, 300_000];
        let expect_consec = [0, 1, 2, 3, 0, 1];
        for (ns, want) in pattern.into_iter().zip(expect_consec) {
            let r = t.record(a, ran(ns)).unwrap();
            assert_eq!(r.consecutive_overruns, want, "at {ns} ns");
            assert_eq!(r.overrun, want > 0);
            assert!(!r.stall);
        }
        let s = t.stats(a).unwrap();
        assert_eq!(s.overruns, 4);
        assert_eq!(s.stalls, 0);
        assert_eq!(s.max_consecutive_overruns, 3);
        assert_eq!(s.consecutive_overruns, 1);
        assert_eq!(s.histogram.count(), 6);
        assert_eq!(s.cpu_max_ns, 300_000);
        // raster untouched.
        assert_eq!(t.stats(b).unwrap().overruns, 0);
        assert_eq!(t.total_overruns(), 4);
        let sum = t.summary(a).unwrap();
        assert!(!sum.pass);
        assert!(t.summary(b).unwrap().pass);
        let json = serde_json::to_value(&sum).unwrap();
        assert_eq!(json["name"], "fusion");
        assert_eq!(json["budget_us"], 100);
        assert_eq!(json["pass"], false);
        assert_eq!(json["overruns"], 4);
        assert_eq!(json["stalls"], 0);
        assert!((json["max"].as_f64().unwrap() - 300.0).abs() < 0.5);
        assert_eq!(json["cpu_max_us"].as_f64(), Some(300.0));
    }

    #[test]
    fn wall_over_budget_with_cpu_within_is_a_stall_not_an_overrun() {
        let (mut t, a, b) = table();
        // fusion, budget 100 µs: (wall, cpu) → (overrun, stall).
        let cases = [
            ((50_000, 50_000), (false, false)),    // within on both clocks
            ((339_000, 10_000), (false, true)),    // stalled: the platform held it
            ((100_001, 100_000), (false, true)),   // CPU exactly at the budget
            ((150_000, 100_001), (true, false)),   // executed too long
            ((5_000_000, 150_000), (true, false)), // executed too long and stalled
            ((100_000, 100_000), (false, false)),  // at the budget on both
        ];
        for ((wall_ns, cpu_ns), (overrun, stall)) in cases {
            let r = t.record(a, ExecutionTime { wall_ns, cpu_ns }).unwrap();
            assert_eq!((r.overrun, r.stall), (overrun, stall), "{wall_ns}/{cpu_ns}");
            assert_eq!(r.time, ExecutionTime { wall_ns, cpu_ns });
        }
        let s = t.stats(a).unwrap();
        assert_eq!((s.overruns, s.stalls), (2, 2));
        assert_eq!(s.cpu_max_ns, 150_000);
        assert_eq!(
            s.last,
            ExecutionTime {
                wall_ns: 100_000,
                cpu_ns: 100_000
            }
        );
        // The histogram holds the wall times.
        assert_eq!(s.histogram.count(), 6);
        assert!(s.histogram.max_ns() >= 5_000_000);
        // Stalls alone never fail a task nor build up a consecutive count.
        for _ in 0..5 {
            let r = t
                .record(
                    b,
                    ExecutionTime {
                        wall_ns: 1_000_000,
                        cpu_ns: 1_000,
                    },
                )
                .unwrap();
            assert_eq!(r.consecutive_overruns, 0);
        }
        assert_eq!(t.over_budget_for(1), None);
        let sb = t.summary(b).unwrap();
        assert!(sb.pass);
        assert_eq!((sb.overruns, sb.stalls), (0, 5));
        assert!((sb.cpu_max_us - 1.0).abs() < 1e-9);
        assert!(sb.time_us.max >= 999.0);
        assert_eq!(t.total_stalls(), 7);
        assert_eq!(t.total_overruns(), 2);
        t.reset();
        assert_eq!((t.total_stalls(), t.total_overruns()), (0, 0));
        assert_eq!(t.stats(a).unwrap().cpu_max_ns, 0);
    }

    #[test]
    fn watchdog_query_finds_k_consecutive() {
        let (mut t, a, b) = table();
        for _ in 0..2 {
            t.record(a, ran(1_000_000)).unwrap();
        }
        for _ in 0..3 {
            t.record(b, ran(1_000_000)).unwrap();
        }
        assert_eq!(t.over_budget_for(3), Some((b, 3)));
        assert_eq!(t.over_budget_for(2), Some((a, 2)));
        assert_eq!(t.over_budget_for(4), None);
        t.record(b, ran(1)).unwrap();
        assert_eq!(t.over_budget_for(3), None);
        // A stall between overruns breaks the run: the task did not execute too long.
        t.record(
            a,
            ExecutionTime {
                wall_ns: 1_000_000,
                cpu_ns: 1,
            },
        )
        .unwrap();
        t.record(a, ran(1_000_000)).unwrap();
        assert_eq!(t.over_budget_for(2), None);
        t.reset();
        assert_eq!(t.total_overruns(), 0);
        assert_eq!(t.over_budget_for(1), None);
    }

    #[test]
    fn unknown_task_is_an_error_not_a_panic() {
        let (mut t, _, _) = table();
        let other = TaskId(9);
        assert_eq!(
            t.record(other, ran(1)),
            Err(BudgetRecordError::UnknownTask(other))
        );
        assert!(t.stats(other).is_none());
    }

    #[test]
    fn a_sleeping_task_stalls_and_a_spinning_task_overruns() {
        let (mut t, a, _) = table(); // fusion: 100 µs budget
        let (v, rec) = t
            .time(a, || {
                std::thread::sleep(std::time::Duration::from_micros(300));
                7
            })
            .unwrap();
        assert_eq!(v, 7);
        assert!(rec.time.wall_ns >= 300_000, "{rec:?}");
        assert!(rec.time.cpu_ns < 100_000, "sleeping executed {rec:?}");
        assert!(rec.stall && !rec.overrun, "{rec:?}");

        let timer = t.start(a);
        assert_eq!(timer.task(), a);
        spin_cpu(300_000);
        let rec = t.stop(timer).unwrap();
        assert!(rec.time.cpu_ns >= 300_000, "{rec:?}");
        assert!(rec.time.wall_ns + 1_000 >= rec.time.cpu_ns, "{rec:?}");
        assert!(rec.overrun && !rec.stall, "{rec:?}");
        let s = t.stats(a).unwrap();
        assert_eq!((s.overruns, s.stalls, s.consecutive_overruns), (1, 1, 1));
        assert!(s.cpu_max_ns >= 300_000);
    }
}
