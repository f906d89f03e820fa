//! Interrupt tracing through tracefs (`tunnel noise --trace-irqs`): which of the probe's charged interruptions the guest kernel
//! itself spent handling interrupts. The kernel's interrupt tracepoints (device IRQs,
//! softirqs and the x86 system vectors: local timer, IPIs) are recorded on the probed CPU
//! through tracefs with the `mono` trace clock, the clock the probe stamps with, and the
//! handlers that ran inside each of the longest charged interruptions are summed. What no
//! handler covers was spent outside the guest kernel's sight (a hypervisor exit on the vCPU's
//! own time, or a host-side stall that was not reported as steal).

use crate::noise::Interruption;
use std::path::{Path, PathBuf};

/// Where tracefs is mounted.
pub const TRACEFS: &str = "/sys/kernel/tracing";

/// Event groups enabled while tracing.
const EVENTS: [&str; 2] = ["events/irq/enable", "events/irq_vectors/enable"];

/// One interrupt handler execution on the traced CPU, ns of `CLOCK_MONOTONIC`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Handler {
    /// What ran: a device IRQ's name, `softirq:<ACTION>` or a system vector (`local_timer`).
    pub name: String,
    /// Entry stamp, ns.
    pub start_ns: u64,
    /// Exit stamp, ns.
    pub end_ns: u64,
}

/// Guest interrupt time inside one interruption.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Attribution {
    /// The interruption.
    #[serde(flatten)]
    pub interruption: Interruption,
    /// Time inside it covered by at least one guest interrupt handler, ns.
    pub guest_irq_ns: u64,
    /// Names of the handlers that ran inside it, in order.
    pub handlers: Vec<String>,
}

/// Why tracing could not start or finish.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// tracefs is not mounted where it is expected.
    #[error("--trace-irqs needs tracefs at {TRACEFS} (as root: mount -t tracefs nodev {TRACEFS})")]
    NotMounted,
    /// A tracefs control file could not be written.
    #[error("writing {value:?} to {path}")]
    Write {
        /// The value written.
        value: String,
        /// The file.
        path: String,
        /// What went wrong.
        source: std::io::Error,
    },
    /// A tracefs file could not be read.
    #[error("reading {path}")]
    Read {
        /// The file.
        path: String,
        /// What went wrong.
        source: std::io::Error,
    },
}

/// Interrupt tracing on one CPU, restored to its previous state on [`IrqTrace::finish`] or drop.
pub struct IrqTrace {
    root: PathBuf,
    cpu: usize,
    saved_clock: String,
    saved_on: String,
    finished: bool,
}

fn write(root: &Path, file: &str, value: &str) -> Result<(), TraceError> {
    let p = root.join(file);
    std::fs::write(&p, value).map_err(|source| TraceError::Write {
        value: value.to_string(),
        path: p.display().to_string(),
        source,
    })
}

fn read(root: &Path, file: &str) -> Result<String, TraceError> {
    let p = root.join(file);
    std::fs::read_to_string(&p).map_err(|source| TraceError::Read {
        path: p.display().to_string(),
        source,
    })
}

impl IrqTrace {
    /// Starts recording interrupt events on `cpu` with the `mono` clock.
    pub fn start(cpu: usize) -> Result<IrqTrace, TraceError> {
        let root = PathBuf::from(TRACEFS);
        if !root.join("trace_clock").exists() {
            return Err(TraceError::NotMounted);
        }
        let clocks = read(&root, "trace_clock")?;
        let saved_clock = clocks
            .split_whitespace()
            .find_map(|c| c.strip_prefix('[').and_then(|c| c.strip_suffix(']')))
            .unwrap_or("local")
            .to_string();
        let saved_on = read(&root, "tracing_on")?.trim().to_string();
        let t = IrqTrace {
            root,
            cpu,
            saved_clock,
            saved_on,
            finished: false,
        };
        write(&t.root, "tracing_on", "0")?;
        write(&t.root, "trace_clock", "mono")?;
        write(&t.root, "trace", "")?;
        for e in EVENTS {
            write(&t.root, e, "1")?;
        }
        write(&t.root, "tracing_on", "1")?;
        Ok(t)
    }

    /// Stops recording, restores the previous state and returns the handlers seen on the CPU
    /// and how many events the trace buffer lost (overwritten when it filled up: the handlers
    /// of the earliest interruptions are then missing).
    pub fn finish(mut self) -> Result<(Vec<Handler>, u64), TraceError> {
        write(&self.root, "tracing_on", "0")?;
        let dir = format!("per_cpu/cpu{}", self.cpu);
        let text = read(&self.root, &format!("{dir}/trace"))?;
        let lost = lost_events(&read(&self.root, &format!("{dir}/stats"))?);
        self.restore()?;
        Ok((parse(&text), lost))
    }

    fn restore(&mut self) -> Result<(), TraceError> {
        self.finished = true;
        write(&self.root, "tracing_on", "0")?;
        for e in EVENTS {
            write(&self.root, e, "0")?;
        }
        write(&self.root, "trace", "")?;
        write(&self.root, "trace_clock", &self.saved_clock)?;
        write(&self.root, "tracing_on", &self.saved_on)
    }
}

impl Drop for IrqTrace {
    fn drop(&mut self) {
        if !self.finished {
            let _ = self.restore();
        }
    }
}

/// Events a per-CPU `stats` file says were overwritten or dropped.
pub fn lost_events(stats: &str) -> u64 {
    stats
        .lines()
        .filter_map(|l| l.split_once(':'))
        .filter(|(k, _)| matches!(k.trim(), "overrun" | "dropped events"))
        .filter_map(|(_, v)| v.trim().parse::<u64>().ok())
        .sum()
}

/// One parsed trace line: stamp (ns), event name and its fields.
fn line(l: &str) -> Option<(u64, &str, &str)> {
    // "  comm-pid  [001] d.h1.  1234.567890: event: fields"
    let rest = &l[l.find("] ")? + 2..];
    let (head, tail) = rest.split_once(": ")?;
    let stamp = head.split_whitespace().last()?;
    let (event, fields) = tail.split_once(": ").unwrap_or((tail, ""));
    let (s, frac) = stamp.split_once('.')?;
    let frac_ns: u64 = format!("{frac:0<9}").get(..9)?.parse().ok()?;
    Some((
        s.parse::<u64>().ok()? * 1_000_000_000 + frac_ns,
        event,
        fields,
    ))
}

fn field<'a>(fields: &'a str, key: &str) -> Option<&'a str> {
    fields
        .split_whitespace()
        .find_map(|f| f.strip_prefix(key).and_then(|v| v.strip_prefix('=')))
}

/// Pairs the entry and exit events of a per-CPU trace into handler executions. Entries
/// without an exit (the trace ended inside a handler) and exits without an entry are dropped.
pub fn parse(text: &str) -> Vec<Handler> {
    let mut open: Vec<(String, String, u64)> = Vec::new();
    let mut out = Vec::new();
    for (t, event, fields) in text.lines().filter_map(line) {
        let (key, name, entry) = match event {
            "irq_handler_entry" | "irq_handler_exit" => {
                let irq = field(fields, "irq").unwrap_or("?");
                let name = field(fields, "name").unwrap_or(irq);
                (
                    format!("irq{irq}"),
                    name.to_string(),
                    event.ends_with("entry"),
                )
            }
            "softirq_entry" | "softirq_exit" => {
                let action = fields
                    .split_once("[action=")
                    .and_then(|(_, a)| a.strip_suffix(']'))
                    .unwrap_or("?");
                let name = format!("softirq:{action}");
                (name.clone(), name, event.ends_with("entry"))
            }
            e => match (e.strip_suffix("_entry"), e.strip_suffix("_exit")) {
                (Some(v), _) => (v.to_string(), v.to_string(), true),
                (_, Some(v)) => (v.to_string(), v.to_string(), false),
                _ => continue,
            },
        };
        if entry {
            open.push((key, name, t));
        } else if let Some(i) = open.iter().rposition(|(k, _, _)| *k == key) {
            let (_, name, start_ns) = open.remove(i);
            out.push(Handler {
                name,
                start_ns,
                end_ns: t.max(start_ns),
            });
        }
    }
    out.sort_by_key(|h| h.start_ns);
    out
}

/// The guest interrupt time inside each interruption: the union of the handler executions
/// overlapping it (nested handlers count once), clipped to it.
pub fn attribute(interruptions: &[Interruption], handlers: &[Handler]) -> Vec<Attribution> {
    interruptions
        .iter()
        .map(|i| {
            let (lo, hi) = (i.start_ns, i.start_ns.saturating_add(i.wall_ns));
            let mut covered = 0u64;
            let mut reach = lo;
            let mut names = Vec::new();
            for h in handlers.iter().filter(|h| h.end_ns > lo && h.start_ns < hi) {
                let (s, e) = (h.start_ns.max(reach), h.end_ns.min(hi));
                if e > s {
                    covered += e - s;
                    reach = e;
                }
                names.push(h.name.clone());
            }
            Attribution {
                interruption: *i,
                guest_irq_ns: covered,
                handlers: names,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{Handler, attribute, lost_events, parse};
    use crate::noise::Interruption;

    const TRACE: &str = "\
# tracer: nop
#
          <idle>-0       [001] d.h1.   100.000010: irq_handler_entry: irq=36 name=virtio1-req.0
          <idle>-0       [001] d.h1.   100.000012: irq_handler_exit: irq=36 ret=handled
    tunnel-noise-77      [001] d.h..   100.000100: local_timer_entry: vector=236
    tunnel-noise-77      [001] d.h..   100.000105: local_timer_exit: vector=236
    tunnel-noise-77      [001] ..s1.   100.000106: softirq_entry: vec=1 [action=TIMER]
    tunnel-noise-77      [001] d.H1.   100.000108: irq_handler_entry: irq=38 name=virtio2-input.0
    tunnel-noise-77      [001] d.H1.   100.000110: irq_handler_exit: irq=38 ret=handled
    tunnel-noise-77      [001] ..s1.   100.000120: softirq_exit: vec=1 [action=TIMER]
    tunnel-noise-77      [001] d.h..   100.000900: reschedule_entry: vector=253
";

    #[test]
    fn entries_and_exits_pair_by_kind_and_nest() {
        let h = parse(TRACE);
        let got: Vec<(&str, u64, u64)> = h
            .iter()
            .map(|h| (h.name.as_str(), h.start_ns, h.end_ns))
            .collect();
        assert_eq!(
            got,
            [
                ("virtio1-req.0", 100_000_010_000, 100_000_012_000),
                ("local_timer", 100_000_100_000, 100_000_105_000),
                ("softirq:TIMER", 100_000_106_000, 100_000_120_000),
                ("virtio2-input.0", 100_000_108_000, 100_000_110_000),
            ],
            "the reschedule entry has no exit and is dropped"
        );
    }

    #[test]
    fn guest_time_is_the_union_of_handlers_clipped_to_the_interruption() {
        let h = parse(TRACE);
        let at = |start_us: u64, wall_us: u64| Interruption {
            start_ns: 100_000_000_000 + start_us * 1000,
            wall_ns: wall_us * 1000,
            charged_ns: wall_us * 1000,
        };
        let a = attribute(&[at(90, 40), at(0, 11), at(200, 300)], &h);
        // 90–130 µs: timer 100–105, softirq 106–120 with a nested IRQ counted once.
        assert_eq!(a[0].guest_irq_ns, 19_000);
        assert_eq!(
            a[0].handlers,
            ["local_timer", "softirq:TIMER", "virtio2-input.0"]
        );
        // 0–11 µs: the first IRQ from 10 µs, clipped at 11.
        assert_eq!(a[1].guest_irq_ns, 1_000);
        // Nothing ran inside 200–500 µs.
        assert_eq!(a[2].guest_irq_ns, 0);
        assert!(a[2].handlers.is_empty());
        for x in &a {
            assert!(x.guest_irq_ns <= x.interruption.wall_ns);
        }
    }

    #[test]
    fn lost_events_count_overruns_and_drops() {
        let stats = "entries: 12\noverrun: 3\ncommit overrun: 0\nbytes: 9\ndropped events: 2\nread events: 0\n";
        assert_eq!(lost_events(stats), 5);
        assert_eq!(lost_events("entries: 4\noverrun: 0\n"), 0);
    }

    #[test]
    fn malformed_lines_are_skipped() {
        let h =
            parse("garbage\n[001] x: y\n  a-1 [000] .... 12.5: softirq_exit: vec=1 [action=X]\n");
        assert_eq!(h, Vec::<Handler>::new());
    }
}
