//! The bridge's raw wire bytes for the recorder (`tunnel bridge --record F.mcap`). With a
//! wire tap every message goes out as the bridge serialises it (MAVLink 2, its own
//! sequence numbers), sent as those exact bytes and handed to the tap. On a `udpout:`
//! link the bridge also reads the datagrams itself: each is handed to the tap as it came
//! off the socket, then parsed (MAVLink 1 and 2) by the `mavlink` crate's frame reader.
//! On TCP and serial links the `mavlink` crate owns the reading, so only what the bridge
//! writes is recorded.

use mavlink::dialects::common::MavMessage;
use mavlink::error::MessageReadError;
use mavlink::{MAVLinkMessageRaw, MAVLinkV2MessageRaw, MavConnection, MavHeader, MavlinkReader};
use std::cell::RefCell;
use std::io::Read;
use std::net::UdpSocket;
use std::rc::Rc;
use tunnel_ipc::wire_tap::{Direction, WireTap};
use tunnel_timing::now_ns;

/// The tap, and the link's socket when the bridge reads it itself.
struct Tapped {
    tap: WireTap,
    socket: Option<UdpSocket>,
}

/// What the frame reader reads from: the socket's datagrams, each handed to the tap.
struct Datagrams(Rc<RefCell<Tapped>>);

impl Read for Datagrams {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let mut t = self.0.borrow_mut();
        let Some(socket) = t.socket.as_ref() else {
            return Err(std::io::ErrorKind::WouldBlock.into());
        };
        let n = socket.recv(buf)?;
        if let Some(bytes) = buf.get(..n) {
            t.tap.record(Direction::Rx, now_ns(), bytes);
        }
        Ok(n)
    }
}

/// The recorded link.
pub(super) struct Wire {
    tapped: Rc<RefCell<Tapped>>,
    reader: Option<MavlinkReader<Datagrams>>,
    sequence: u8,
}

impl Wire {
    /// Records into `tap`; reads `socket` itself when given (set non-blocking).
    pub(super) fn new(tap: WireTap, socket: Option<UdpSocket>) -> std::io::Result<Self> {
        if let Some(s) = &socket {
            s.set_nonblocking(true)?;
        }
        let reads = socket.is_some();
        let tapped = Rc::new(RefCell::new(Tapped { tap, socket }));
        let reader = reads.then(|| MavlinkReader::new(Datagrams(Rc::clone(&tapped))));
        Ok(Self {
            tapped,
            reader,
            sequence: 0,
        })
    }

    /// The next message read off the socket; `None` when the bridge does not read this
    /// link itself.
    pub(super) fn try_recv(&mut self) -> Option<Result<(MavHeader, MavMessage), MessageReadError>> {
        self.reader
            .as_mut()
            .map(MavlinkReader::read_any_message::<MavMessage>)
    }

    /// Serialises `msg` under `header` with the next sequence number, sends those bytes
    /// (on the socket, or through `conn`) and hands them to the tap.
    pub(super) fn send(
        &mut self,
        conn: &mavlink::Connection<MavMessage>,
        header: MavHeader,
        msg: &MavMessage,
    ) -> bool {
        let mut raw = MAVLinkV2MessageRaw::new();
        raw.serialize_message(
            MavHeader {
                sequence: self.sequence,
                ..header
            },
            msg,
        );
        self.sequence = self.sequence.wrapping_add(1);
        let mut t = self.tapped.borrow_mut();
        let sent = match t.socket.as_ref() {
            Some(s) => s.send(raw.raw_bytes()).is_ok(),
            None => conn.send_raw(&MAVLinkMessageRaw::V2(raw)).is_ok(),
        };
        if sent {
            t.tap.record(Direction::Tx, now_ns(), raw.raw_bytes());
        }
        sent
    }

    /// Reads and writes the tap had no room for.
    pub(super) fn dropped(&self) -> u64 {
        self.tapped.borrow().tap.dropped()
    }
}
