//! `scan`: an MCAP file's data section walked record by record from its
//! start, each record checked as far as the format allows, so that a file cut
//! short is told from a corrupt one.
//!
//! The MCAP library does the checking: [`mcap::parse_record`] checks an
//! attachment's CRC, [`mcap::read::ChunkReader`] decompresses a chunk and
//! checks its CRC after its last record, and [`mcap::Summary::read`] reads the
//! summary and its indexes. The walk itself only steps over each record's
//! opcode and length, so it knows every record's offset and can step over a
//! bad one: a chunk whose CRC fails is reported and its records are dropped
//! whole, and the walk goes on with the next record. The data-section CRC
//! (the DataEnd record) covers the records outside chunks and attachments,
//! among them the metadata, which has no CRC of its own.
//!
//! A file is *complete* when it ends with its footer and the closing magic; a
//! record that runs past the end of an incomplete file is where a killed writer
//! stopped ([`End::CutShort`]), but in a complete file it is damage.

use mcap::read::ChunkReader;
use mcap::records::{Record, op};
use mcap::{MAGIC, Summary};

/// Opcode and length in front of every record.
const RECORD_PREFIX: usize = 9;

/// How a file ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum End {
    /// Its footer and closing magic are there.
    Complete,
    /// It ends before its summary, at byte `offset`; `mid_record`: inside a
    /// record (a killed writer's last chunk).
    CutShort {
        /// The file's length.
        offset: u64,
        /// The last record is incomplete.
        mid_record: bool,
    },
}

/// A record that fails its check, by offset in the file.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "record", rename_all = "snake_case")]
pub enum Damage {
    /// A chunk fails its CRC or does not decompress; its records are dropped.
    Chunk {
        /// Offset of the chunk record.
        offset: u64,
        /// Messages its message indexes list (0 if they are unknown).
        messages: u64,
        /// Log times of its first and last message, ns (from its header).
        log_time_ns: [u64; 2],
        /// What the check found.
        why: String,
    },
    /// An attachment fails its CRC.
    Attachment {
        /// Offset of the attachment record.
        offset: u64,
        /// Its name, from the summary's index (empty without one).
        name: String,
        /// What the check found.
        why: String,
    },
    /// A record that does not parse, or whose length runs past the end of a
    /// complete file; the walk went on at `resumed_at` (the next chunk the
    /// summary lists) or stopped there.
    Record {
        /// Offset of the record.
        offset: u64,
        /// Its opcode as read.
        opcode: u8,
        /// Where reading went on (`None`: it stopped).
        resumed_at: Option<u64>,
        /// What the check found.
        why: String,
    },
    /// The data section's CRC (DataEnd) fails though every chunk and
    /// attachment passes its own: a record outside them (the metadata, a
    /// schema, a channel, a message index) was altered.
    DataSection {
        /// The CRC the file stores.
        stored: u32,
        /// The CRC of its bytes.
        computed: u32,
    },
    /// The summary section does not read.
    Summary {
        /// What the reader found.
        why: String,
    },
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Chunk {
                offset,
                messages,
                why,
                ..
            } => write!(
                f,
                "the chunk at offset {offset} ({messages} messages) fails its check ({why}): its messages are left out"
            ),
            Self::Attachment { offset, name, why } => {
                write!(
                    f,
                    "the attachment {name:?} at offset {offset} fails its CRC ({why})"
                )
            }
            Self::Record {
                offset,
                opcode,
                resumed_at,
                why,
            } => {
                write!(
                    f,
                    "the record at offset {offset} (opcode {opcode:#04x}): {why}"
                )?;
                match resumed_at {
                    Some(at) => write!(f, "; read on from the next chunk, at offset {at}"),
                    None => write!(f, "; nothing after it was read"),
                }
            }
            Self::DataSection { stored, computed } => write!(
                f,
                "the data section fails its CRC (stored {stored:08x}, computed {computed:08x}) though every chunk and attachment passes its own: a record outside them, such as the metadata, was altered"
            ),
            Self::Summary { why } => write!(f, "the summary section does not read ({why})"),
        }
    }
}

/// What the walk found besides the records it handed on.
#[derive(Debug)]
pub struct Scan {
    /// How the file ends.
    pub end: End,
    /// Records that fail their checks, in file order.
    pub damage: Vec<Damage>,
    /// The summary, when the file is complete and it reads.
    pub summary: Option<Summary>,
}

/// What the walk hands on.
#[derive(Debug)]
pub enum Item<'a> {
    /// A sound record, in file order.
    Record(Record<'a>),
    /// Records were lost here (a damaged chunk or record): what follows is
    /// not continuous with what came before.
    Gap,
}

/// Walks `bytes` (which begin with the MCAP magic), handing each sound
/// record to `take` in file order, the records of a chunk once the whole chunk
/// passed its CRC, and a [`Item::Gap`] where records were lost; stops at the
/// data section's end.
pub fn scan<E>(bytes: &[u8], mut take: impl FnMut(Item<'_>) -> Result<(), E>) -> Result<Scan, E> {
    let complete = mcap::read::footer(bytes).is_ok();
    let mut s = Scan {
        end: End::Complete,
        damage: Vec::new(),
        summary: None,
    };
    if complete {
        match Summary::read(bytes) {
            Ok(summary) => s.summary = summary,
            Err(e) => s.damage.push(Damage::Summary { why: e.to_string() }),
        }
    }
    let mut pos = MAGIC.len();
    let mut gaps = 0;
    while pos < bytes.len() {
        if s.gaps() > gaps {
            gaps = s.gaps();
            take(Item::Gap)?;
        }
        let rest = &bytes[pos..];
        let Some((opcode, body)) = record_at(rest) else {
            if !complete {
                s.end = End::CutShort {
                    offset: bytes.len() as u64,
                    mid_record: true,
                };
                return Ok(s);
            }
            let opcode = rest[0];
            pos = match s.resume_after(pos as u64, opcode, "its length runs past the file's end") {
                Some(at) => at as usize,
                None => return Ok(s),
            };
            continue;
        };
        let next = pos + RECORD_PREFIX + body.len();
        match opcode {
            op::FOOTER => return Ok(s),
            op::DATA_END => {
                s.check_data_section(&bytes[..pos], body);
                if complete {
                    return Ok(s);
                }
            }
            op::CHUNK => s.chunk(pos as u64, body, &mut take)?,
            op::MESSAGE_INDEX => s.count_lost(body),
            _ => match mcap::parse_record(opcode, body) {
                Ok(rec) => take(Item::Record(rec))?,
                Err(e @ mcap::McapError::BadAttachmentCrc { .. }) => {
                    let name = s.attachment_name(pos as u64);
                    s.damage.push(Damage::Attachment {
                        offset: pos as u64,
                        name,
                        why: e.to_string(),
                    });
                }
                Err(e) => {
                    s.damage.push(Damage::Record {
                        offset: pos as u64,
                        opcode,
                        resumed_at: Some(next as u64),
                        why: e.to_string(),
                    });
                }
            },
        }
        pos = next;
    }
    if !complete {
        s.end = End::CutShort {
            offset: bytes.len() as u64,
            mid_record: false,
        };
    }
    Ok(s)
}

/// The opcode and body of the record at the start of `rest`, if it is whole.
fn record_at(rest: &[u8]) -> Option<(u8, &[u8])> {
    let prefix = rest.get(..RECORD_PREFIX)?;
    let len = u64::from_le_bytes(prefix[1..].try_into().ok()?);
    let len = usize::try_from(len).ok()?;
    let end = RECORD_PREFIX.checked_add(len)?;
    Some((prefix[0], rest.get(RECORD_PREFIX..end)?))
}

impl Scan {
    /// The records of the chunk at `offset` (its record body `body`), handed
    /// on only if the whole chunk decompresses and passes its CRC.
    fn chunk<E>(
        &mut self,
        offset: u64,
        body: &[u8],
        take: &mut impl FnMut(Item<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        let (header, inner) = match mcap::parse_record(op::CHUNK, body) {
            Ok(Record::Chunk { header, data }) => (header, data),
            Ok(_) => unreachable!("a chunk's opcode parses as a chunk"),
            Err(e) => {
                self.damage.push(Damage::Record {
                    offset,
                    opcode: op::CHUNK,
                    resumed_at: Some(offset + (RECORD_PREFIX + body.len()) as u64),
                    why: e.to_string(),
                });
                return Ok(());
            }
        };
        let span = [header.message_start_time, header.message_end_time];
        let records: Result<Vec<_>, _> =
            ChunkReader::new(header, &inner).and_then(Iterator::collect);
        match records {
            Ok(records) => {
                for r in records {
                    take(Item::Record(r))?;
                }
            }
            Err(e) => {
                self.damage.push(Damage::Chunk {
                    offset,
                    messages: 0,
                    log_time_ns: span,
                    why: e.to_string(),
                });
            }
        }
        Ok(())
    }

    /// A message index after a damaged chunk: counts the messages lost with it.
    fn count_lost(&mut self, body: &[u8]) {
        if let Some(Damage::Chunk { messages, .. }) = self.damage.last_mut()
            && let Ok(Record::MessageIndex(index)) = mcap::parse_record(op::MESSAGE_INDEX, body)
        {
            *messages += index.records.len() as u64;
        }
    }

    /// Compares the DataEnd record `body` with the CRC of `data`, only when
    /// nothing else was found (it cannot tell where the damage is).
    fn check_data_section(&mut self, data: &[u8], body: &[u8]) {
        let Ok(Record::DataEnd(end)) = mcap::parse_record(op::DATA_END, body) else {
            return;
        };
        if end.data_section_crc == 0 || !self.damage.is_empty() {
            return;
        }
        let computed = crc32fast::hash(data);
        if computed != end.data_section_crc {
            self.damage.push(Damage::DataSection {
                stored: end.data_section_crc,
                computed,
            });
        }
    }

    /// Notes the damaged record at `offset`; where the walk goes on: the next
    /// chunk the summary lists after it.
    fn resume_after(&mut self, offset: u64, opcode: u8, why: &str) -> Option<u64> {
        let resumed_at = self.summary.as_ref().and_then(|s| {
            s.chunk_indexes
                .iter()
                .map(|c| c.chunk_start_offset)
                .filter(|&o| o > offset)
                .min()
        });
        self.damage.push(Damage::Record {
            offset,
            opcode,
            resumed_at,
            why: why.to_string(),
        });
        resumed_at
    }

    /// Damaged chunks and records so far: places where records were lost.
    fn gaps(&self) -> usize {
        self.damage
            .iter()
            .filter(|d| matches!(d, Damage::Chunk { .. } | Damage::Record { .. }))
            .count()
    }

    /// The name the summary's attachment index gives the attachment at `offset`.
    fn attachment_name(&self, offset: u64) -> String {
        self.summary
            .iter()
            .flat_map(|s| &s.attachment_indexes)
            .find(|a| a.offset == offset)
            .map(|a| a.name.clone())
            .unwrap_or_default()
    }
}
