//! The end of a file: its summary, trusted only when the footer's CRC of it
//! holds, and what follows the data section — the summary's records, the
//! footer, the closing magic, and nothing after it.

use super::{Damage, End, RECORD_PREFIX, Scan, record_at};
use mcap::records::op;
use mcap::{MAGIC, Summary};

/// The footer record's length: opcode, length and its three fields.
const FOOTER_RECORD: usize = RECORD_PREFIX + 20;

/// The summary of a file that ends with its footer and closing magic, if the
/// footer's CRC of it holds (or is 0: not written), and where it begins;
/// otherwise the damage is noted and `None` returned.
pub(super) fn trusted_summary(bytes: &[u8], damage: &mut Vec<Damage>) -> Option<(Summary, u64)> {
    let footer = mcap::read::footer(bytes).ok()?;
    let footer_at = bytes.len() - MAGIC.len() - FOOTER_RECORD;
    let start = match footer.summary_start {
        0 => footer_at,
        s => usize::try_from(s).unwrap_or(usize::MAX),
    };
    if footer.summary_crc != 0 {
        // The CRC covers the summary and the footer up to the CRC itself.
        let computed = bytes
            .get(start..footer_at + FOOTER_RECORD - 4)
            .filter(|_| start >= MAGIC.len())
            .map(crc32fast::hash);
        if computed != Some(footer.summary_crc) {
            damage.push(Damage::SummaryCrc {
                stored: footer.summary_crc,
                computed: computed.unwrap_or(0),
            });
            return None;
        }
    }
    match Summary::read(bytes) {
        Ok(summary) => summary.map(|s| (s, start as u64)),
        Err(e) => {
            damage.push(Damage::Summary { why: e.to_string() });
            None
        }
    }
}

impl Scan {
    /// Checks what follows the data section, from `from`: the summary's
    /// records up to the footer, the closing magic after it and nothing more.
    /// `data_end`: the offset of the DataEnd record, if the walk found one;
    /// `complete`: the file ends with a footer and the closing magic.
    pub(super) fn check_ending(
        &mut self,
        bytes: &[u8],
        from: usize,
        data_end: Option<usize>,
        complete: bool,
    ) {
        let mut pos = from;
        let footer = loop {
            match record_at(bytes.get(pos..).unwrap_or_default()) {
                Some((op::FOOTER, body)) => break Some((pos, pos + RECORD_PREFIX + body.len())),
                Some((_, body)) => pos += RECORD_PREFIX + body.len(),
                None => break None,
            }
        };
        let len = bytes.len();
        let Some((footer_at, after)) = footer else {
            return self.no_footer(len, pos, data_end.unwrap_or(from), complete);
        };
        if data_end.is_none() {
            self.ending(
                footer_at,
                format!(
                    "the footer at offset {footer_at} comes with no DataEnd record before it: the data section's end is damaged"
                ),
            );
        }
        let magic = &bytes[after..len.min(after + MAGIC.len())];
        if magic.len() < MAGIC.len() && MAGIC.starts_with(magic) {
            self.truncated_after_written(
                len,
                format!("inside its closing magic (at offset {after})"),
            );
        } else if magic != MAGIC {
            self.ending(
                after,
                format!("the closing magic at offset {after} is damaged"),
            );
        } else if len > after + MAGIC.len() {
            let extra = after + MAGIC.len();
            let second = if bytes[extra..].starts_with(MAGIC) {
                ": a second MCAP file begins there"
            } else {
                ""
            };
            self.ending(
                extra,
                format!(
                    "data after the footer at offset {extra} ({} bytes){second}",
                    len - extra
                ),
            );
        }
    }

    /// No whole footer follows the data section: a file cut after its
    /// writer finished (it holds its DataEnd, at `data_end`), or, in a file
    /// that ends with a footer, a summary whose records do not lead to it.
    fn no_footer(&mut self, len: usize, pos: usize, data_end: usize, complete: bool) {
        if complete {
            if !self.damage_of_summary() {
                self.ending(
                    pos,
                    format!("the summary's record at offset {pos} does not lead to the footer"),
                );
            }
            return;
        }
        self.truncated_after_written(
            len,
            format!(
                "before its footer and closing magic (its DataEnd record at offset {data_end} is there: its writer finished)"
            ),
        );
    }

    /// A file of `len` bytes cut after its writer finished it, `where_` it
    /// ends: cut short, and damage (a killed writer leaves no such file).
    fn truncated_after_written(&mut self, len: usize, where_: String) {
        self.end = End::CutShort {
            offset: len as u64,
            mid_record: true,
        };
        self.ending(
            len,
            format!("the file was truncated after it was written: it ends at byte {len}, {where_}"),
        );
    }

    fn damage_of_summary(&self) -> bool {
        self.damage
            .iter()
            .any(|d| matches!(d, Damage::SummaryCrc { .. } | Damage::Summary { .. }))
    }

    fn ending(&mut self, offset: usize, why: String) {
        self.damage.push(Damage::Ending {
            offset: offset as u64,
            why,
        });
    }
}
