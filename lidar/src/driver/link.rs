//! The TCP connection to one sensor: a preallocated read buffer feeding the
//! reply parser, and request/reply exchanges for the set-up commands. With a wire tap
//! every read and write is handed to the recorder as the socket took it.

use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use super::DriverError;
use crate::params::InfoLines;
use crate::scip::{Command, Event, ParseError, Reply, ReplyParser};
use tunnel_ipc::wire_tap::{Direction, WireTap};
use tunnel_timing::now_ns;

/// Bytes read per call; a full UST-10LX MD scan is ≈ 3.4 kB.
pub const READ_BUFFER: usize = 16 * 1024;

pub(crate) struct Link {
    stream: TcpStream,
    buf: Box<[u8; READ_BUFFER]>,
    head: usize,
    tail: usize,
    tap: Option<WireTap>,
}

/// What a request returned: the reply and, for VV/PP/II, its lines.
pub(crate) struct Answer {
    pub reply: Reply,
    pub lines: InfoLines,
}

impl Link {
    /// The connected socket, set up for the link.
    pub(crate) fn open(
        addr: &std::net::SocketAddr,
        timeout: Duration,
        read_timeout: Duration,
    ) -> Result<TcpStream, DriverError> {
        let stream = TcpStream::connect_timeout(addr, timeout)?;
        stream.set_nodelay(true)?;
        stream.set_read_timeout(Some(read_timeout.max(Duration::from_millis(1))))?;
        stream.set_write_timeout(Some(timeout))?;
        Ok(stream)
    }

    /// A link on `stream`, handing its bytes to `tap` when given.
    pub(crate) fn new(stream: TcpStream, tap: Option<WireTap>) -> Link {
        Link {
            stream,
            buf: Box::new([0; READ_BUFFER]),
            head: 0,
            tail: 0,
            tap,
        }
    }

    /// The link's wire tap.
    pub(crate) fn tap(&self) -> Option<&WireTap> {
        self.tap.as_ref()
    }

    /// Closes the link; its wire tap, for the next one.
    pub(crate) fn into_tap(self) -> Option<WireTap> {
        self.tap
    }

    pub(crate) fn send(&mut self, cmd: &Command) -> Result<(), DriverError> {
        self.stream.write_all(cmd.as_bytes())?;
        if let Some(tap) = self.tap.as_mut() {
            tap.record(Direction::Tx, now_ns(), cmd.as_bytes());
        }
        Ok(())
    }

    /// Reads once (up to the read timeout) into the free part of the buffer;
    /// Ok(false) on a timeout.
    pub(crate) fn fill(&mut self) -> Result<bool, DriverError> {
        if self.head >= self.tail {
            self.head = 0;
            self.tail = 0;
        }
        let Some(free) = self.buf.get_mut(self.tail..) else {
            return Ok(true);
        };
        if free.is_empty() {
            return Ok(true);
        }
        match self.stream.read(free) {
            Ok(0) => Err(DriverError::Closed),
            Ok(n) => {
                if let (Some(tap), Some(read)) = (self.tap.as_mut(), free.get(..n)) {
                    tap.record(Direction::Rx, now_ns(), read);
                }
                self.tail += n;
                Ok(true)
            }
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                ) =>
            {
                Ok(false)
            }
            Err(e) => Err(e.into()),
        }
    }

    /// The next event of the buffered bytes, if they complete one.
    pub(crate) fn next_event<'p>(&mut self, parser: &'p mut ReplyParser) -> Option<Event<'p>> {
        let pending = self.buf.get(self.head..self.tail)?;
        if pending.is_empty() {
            return None;
        }
        let (n, ev) = parser.feed(pending);
        self.head += n;
        ev
    }

    /// Sends `cmd` and waits until `deadline` for the reply whose echo is the
    /// command's, skipping anything else (stale scans, other replies);
    /// malformed input on the way is counted in `errors`.
    pub(crate) fn request(
        &mut self,
        parser: &mut ReplyParser,
        cmd: &Command,
        timeout: Duration,
        errors: &mut u64,
    ) -> Result<Answer, DriverError> {
        self.send(cmd)?;
        let deadline = Instant::now() + timeout;
        let mut lines = InfoLines::default();
        loop {
            while let Some(ev) = self.next_event(parser) {
                match ev {
                    Event::Info { key, value, .. } => lines.push(key, value),
                    Event::Reply(r) if r.echo() == cmd.echo() => {
                        return Ok(Answer { reply: *r, lines });
                    }
                    Event::Reply(_) | Event::Scan(_) => lines.lines.clear(),
                    Event::Error(e) => {
                        note(e, errors);
                        lines.lines.clear();
                    }
                }
            }
            if Instant::now() >= deadline {
                return Err(DriverError::Timeout {
                    command: command_name(cmd),
                });
            }
            self.fill()?;
        }
    }
}

fn note(e: ParseError, errors: &mut u64) {
    tracing::debug!("SCIP input dropped while waiting for a reply: {e}");
    *errors += 1;
}

/// The command symbol, for messages.
pub(crate) fn command_name(cmd: &Command) -> &'static str {
    match cmd.echo().get(..2) {
        Some(b"QT") => "QT",
        Some(b"RS") => "RS",
        Some(b"VV") => "VV",
        Some(b"PP") => "PP",
        Some(b"II") => "II",
        Some(b"TM") => "TM",
        Some(b"MD") => "MD",
        Some(b"BM") => "BM",
        _ => "command",
    }
}
