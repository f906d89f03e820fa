//! The output board: the executive's command and telemetry as iceoryx2
//! blackboard entries (shared memory, newest value wins).
//!
//! Why not publish–subscribe for outputs: in iceoryx2 0.10 every publisher
//! loan allocates a small reference-counted handle on the heap (measured by
//! `executive/tests/alloc.rs`), which the real-time rules forbid on the frame
//! path. A blackboard entry is loaned, written in place and updated without
//! any allocation, and "newest command wins" is exactly what a flight
//! controller wants. Consumers read the newest value and tell new from old by
//! `seq`; the paired event service (`"{prefix}/command"`) wakes them.
//!
//! The board has one writer, and only the executive creates it: a board that
//! already exists when the executive starts is an error naming the processes
//! attached to it ([`BusError::BoardExists`]); one left behind by dead
//! processes only is cleaned up first. A restarted executive claims the board
//! ([`Bus::claim_output_board`]): it waits a bounded time for the readers of
//! the ended run (a plant, a bridge, a monitor reopening the old board) to let
//! go, and only a board still held after that is an error. Its initial
//! command, a Hover with `seq` 0, announces the run's epoch ([`crate::epoch`]).

use crate::bus::{Bus, BusError};
use crate::{CommandSample, TelemetrySample, Zeroed};
use iceoryx2::node::{NodeDetails, NodeView};
use iceoryx2::port::reader::{EntryHandle, Reader};
use iceoryx2::port::writer::{EntryHandleMut, EntryValueUninit, Writer};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::blackboard::BlackboardCreateError;
use iceoryx2::service::messaging_pattern::MessagingPattern;
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::blackboard::PortFactory;
use std::time::{Duration, Instant};

/// Leaf name of the output board.
pub const OUTPUT_BOARD: &str = "out";
/// Board key of the newest [`CommandSample`].
pub const COMMAND_KEY: u64 = 0;
/// Board key of the newest [`TelemetrySample`].
pub const TELEMETRY_KEY: u64 = 1;
/// Most readers of the board (plant or bridge, loggers, monitors).
const MAX_READERS: usize = 8;
/// How often a claim retries creating a board that is still held.
const CLAIM_RETRY: Duration = Duration::from_millis(10);

/// The executive's side of the board: the only writer.
pub struct OutputWriter<S: Service> {
    command: Option<EntryHandleMut<S, u64, CommandSample>>,
    telemetry: Option<EntryHandleMut<S, u64, TelemetrySample>>,
    _writer: Writer<S, u64>,
    _board: PortFactory<S, u64>,
}

/// One frame's loan of both entries, written in place.
pub struct OutputLoan<S: Service> {
    command: EntryValueUninit<S, u64, CommandSample>,
    telemetry: EntryValueUninit<S, u64, TelemetrySample>,
}

impl<S: Service> OutputLoan<S> {
    /// Both entries (zeroed when loaned), to be filled in place.
    pub fn payloads(&mut self) -> (&mut CommandSample, &mut TelemetrySample) {
        // SAFETY: `OutputWriter::loan` zeroed both values, and all-zero bytes
        // are valid samples (`Zeroed`).
        unsafe {
            (
                self.command.value_mut().assume_init_mut(),
                self.telemetry.value_mut().assume_init_mut(),
            )
        }
    }
}

impl<S: Service> OutputWriter<S> {
    /// Loans both entries for this frame; `None` if a loan is already out.
    pub fn loan(&mut self) -> Option<OutputLoan<S>> {
        let (c, t) = (self.command.take()?, self.telemetry.take()?);
        let mut loan = OutputLoan {
            command: c.loan_uninit(),
            telemetry: t.loan_uninit(),
        };
        CommandSample::zeroed_in_place(loan.command.value_mut());
        TelemetrySample::zeroed_in_place(loan.telemetry.value_mut());
        Some(loan)
    }

    /// Makes the loaned values visible: telemetry first, then the command,
    /// so a reader woken by the command finds that frame's telemetry.
    pub fn publish(&mut self, loan: OutputLoan<S>) {
        // SAFETY: `loan` zeroed both values, so they are initialised whether
        // or not the caller wrote them.
        unsafe {
            self.telemetry = Some(loan.telemetry.assume_init_and_update());
            self.command = Some(loan.command.assume_init_and_update());
        }
    }

    /// Writes `command` as the newest command (the telemetry entry keeps the
    /// last frame's): a loan, the write and [`OutputWriter::publish_command`]
    /// in one call. False when a loan is already out.
    pub fn write_command(&mut self, command: &CommandSample) -> bool {
        let Some(mut loan) = self.loan() else {
            return false;
        };
        *loan.payloads().0 = *command;
        self.publish_command(loan);
        true
    }

    /// Makes only the loaned command visible; the telemetry entry keeps the
    /// last frame's (for an output that is not a frame, such as a lock-step
    /// wait without a scan).
    pub fn publish_command(&mut self, loan: OutputLoan<S>) {
        self.telemetry = Some(loan.telemetry.discard());
        // SAFETY: `loan` zeroed the command, so it is initialised whether or
        // not the caller wrote it.
        unsafe {
            self.command = Some(loan.command.assume_init_and_update());
        }
    }
}

/// A consumer's side of the board.
pub struct OutputReader<S: Service> {
    command: EntryHandle<S, u64, CommandSample>,
    telemetry: EntryHandle<S, u64, TelemetrySample>,
    _reader: Reader<S, u64>,
    _board: PortFactory<S, u64>,
}

impl<S: Service> OutputReader<S> {
    /// The newest command (seq 0 and Hover before the first frame).
    pub fn command(&self) -> CommandSample {
        *self.command.get()
    }

    /// The epoch of the newest command: the run that wrote it (announced by
    /// the board's initial Hover before the first frame).
    pub fn epoch(&self) -> u64 {
        self.command.get().epoch
    }

    /// True once the board has no writer: its executive stopped, or died and
    /// iceoryx2's dead-node cleanup (run here) has freed its slot.
    pub fn writer_gone(&self) -> bool {
        self._board.try_cleanup_dead_nodes();
        self._board.dynamic_config().number_of_writers() == 0
    }

    /// The newest telemetry (seq 0 before the first frame).
    pub fn telemetry(&self) -> TelemetrySample {
        *self.telemetry.get()
    }
}

fn describe(details: &Option<NodeDetails>, state: &str) -> String {
    match details {
        Some(d) => format!(
            "{} (pid {}, {state})",
            d.name().as_str(),
            d.process_id().value()
        ),
        None => format!("a node without details ({state})"),
    }
}

fn port_err(port: &'static str, service: &str, e: impl core::fmt::Debug) -> BusError {
    BusError::Port {
        port,
        service: service.to_string(),
        detail: format!("{e:?}"),
    }
}

impl<S: Service> Bus<S> {
    /// Creates the output board and its only writer (the executive of run
    /// `epoch`, announced in the board's initial Hover).
    pub fn create_output_board(&self, epoch: u64) -> Result<OutputWriter<S>, BusError> {
        let (full, sn) = self.service(OUTPUT_BOARD)?;
        let board = match self.try_create_board(&sn, epoch) {
            Err(BlackboardCreateError::AlreadyExists) => {
                let (holders, alive) = self.board_holders(&sn);
                if alive > 0 {
                    return Err(BusError::BoardExists {
                        service: full,
                        holders,
                    });
                }
                // Left behind by dead processes only: clean up, then retry.
                self.node().try_cleanup_dead_nodes();
                self.try_create_board(&sn, epoch)
            }
            other => other,
        }
        .map_err(|e| BusError::Service {
            service: full.clone(),
            detail: format!("{e:?}"),
        })?;
        let writer = board
            .writer_builder()
            .create()
            .map_err(|e| port_err("writer", &full, e))?;
        let command = writer
            .entry::<CommandSample>(&COMMAND_KEY)
            .map_err(|e| port_err("command entry", &full, e))?;
        let telemetry = writer
            .entry::<TelemetrySample>(&TELEMETRY_KEY)
            .map_err(|e| port_err("telemetry entry", &full, e))?;
        Ok(OutputWriter {
            command: Some(command),
            telemetry: Some(telemetry),
            _writer: writer,
            _board: board,
        })
    }

    /// As [`Bus::create_output_board`], retrying for up to `wait` while the
    /// board is still held ([`BusError::BoardExists`]): the readers of an
    /// ended run let go of it once they see its `STOPPED`, but a reader may
    /// be reopening the old board at the moment the new run starts.
    pub fn claim_output_board(
        &self,
        epoch: u64,
        wait: Duration,
    ) -> Result<OutputWriter<S>, BusError> {
        let start = Instant::now();
        loop {
            match self.create_output_board(epoch) {
                Err(BusError::BoardExists { .. }) if start.elapsed() < wait => {
                    std::thread::sleep(CLAIM_RETRY);
                }
                other => return other,
            }
        }
    }

    fn try_create_board(
        &self,
        sn: &ServiceName,
        epoch: u64,
    ) -> Result<PortFactory<S, u64>, BlackboardCreateError> {
        self.node()
            .service_builder(sn)
            .blackboard_creator::<u64>()
            .max_readers(MAX_READERS)
            .add::<CommandSample>(
                COMMAND_KEY,
                CommandSample::hover(0, 0, [0, 0], 0).with_epoch(epoch),
            )
            .add::<TelemetrySample>(TELEMETRY_KEY, TelemetrySample::zeroed())
            .create()
    }

    /// The nodes attached to the board `sn`, as `name (pid N, alive|dead)`
    /// joined by `, `, and how many of them are alive.
    fn board_holders(&self, sn: &ServiceName) -> (String, usize) {
        let details = <S as iceoryx2::service::Service>::details(
            sn,
            self.node().config(),
            MessagingPattern::Blackboard,
        );
        let nodes = match details {
            Ok(Some(d)) => d.dynamic_details.map(|d| d.nodes).unwrap_or_default(),
            Ok(None) => Vec::new(),
            Err(e) => return (format!("unknown: {e:?}"), 1),
        };
        let mut alive = 0;
        let names: Vec<String> = nodes
            .iter()
            .map(|n| match n {
                NodeState::Alive(v) => {
                    alive += 1;
                    describe(v.details(), "alive")
                }
                NodeState::Dead(v) => describe(v.details(), "dead"),
                NodeState::Inaccessible(id) => {
                    alive += 1;
                    format!("{id:?} (inaccessible to this user)")
                }
                NodeState::Undefined(id) => {
                    alive += 1;
                    format!("{id:?} (undefined)")
                }
            })
            .collect();
        let text = if names.is_empty() {
            "no node".to_string()
        } else {
            names.join(", ")
        };
        (text, alive)
    }

    /// Opens the output board of a running executive (an error until it has
    /// created it).
    pub fn open_output_board(&self) -> Result<OutputReader<S>, BusError> {
        let (full, sn) = self.service(OUTPUT_BOARD)?;
        let board = self
            .node()
            .service_builder(&sn)
            .blackboard_opener::<u64>()
            .open()
            .map_err(|e| BusError::Service {
                service: full.clone(),
                detail: format!("{e:?}"),
            })?;
        let reader = board
            .reader_builder()
            .create()
            .map_err(|e| port_err("reader", &full, e))?;
        let command = reader
            .entry::<CommandSample>(&COMMAND_KEY)
            .map_err(|e| port_err("command entry", &full, e))?;
        let telemetry = reader
            .entry::<TelemetrySample>(&TELEMETRY_KEY)
            .map_err(|e| port_err("telemetry entry", &full, e))?;
        Ok(OutputReader {
            command,
            telemetry,
            _reader: reader,
            _board: board,
        })
    }
}
