//! `--record` of the driver processes (`tunnel lidar`, `tunnel bridge`): their wire bytes
//! into MCAP on a thread of their own ([`tunnel_recorder::wire`]).

use anyhow::{Context, Result};
use std::path::Path;
use tunnel_ipc::wire_tap::{WireTap, wire_tap};
use tunnel_recorder::wire::{WIRE_TAP_BYTES, WireInfo, WireRecorder};

/// Starts recording to `path` when given (checked with the other outputs before): the tap
/// to hand the driver, and the recorder.
pub fn start(path: Option<&Path>, info: &WireInfo) -> Result<Option<(WireTap, WireRecorder)>> {
    let Some(path) = path else {
        return Ok(None);
    };
    let (tap, reader) = wire_tap(WIRE_TAP_BYTES);
    let recorder = WireRecorder::start(reader, path, info)
        .with_context(|| format!("recording to {}", path.display()))?;
    Ok(Some((tap, recorder)))
}

/// Closes the recording of `who`, whose tap dropped `dropped` reads and writes, and says
/// what it holds.
pub fn finish(recorder: Option<WireRecorder>, who: &str, dropped: u64) -> Result<()> {
    let Some(r) = recorder else {
        return Ok(());
    };
    let counts = r.finish().context("finishing the wire recording")?;
    eprintln!(
        "{who}: recorded {} reads and writes ({} bytes), {dropped} dropped",
        counts.messages, counts.bytes
    );
    Ok(())
}
