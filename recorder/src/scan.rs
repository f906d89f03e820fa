//! `scan`: an MCAP file's data section walked record by record from its
//! start, each record checked as far as the format allows, so that a file cut
//! short is told from a corrupt one.
//!
//! The MCAP library does the checking: [`mcap::parse_record`] checks an
//! attachment's CRC, its linear reader decompresses a chunk within a bounded
//! size and checks its CRC before any record is parsed ([`chunk`]), and
//! [`mcap::Summary::read`] reads the summary once the footer's CRC of it holds
//! ([`ending`]). The walk itself only steps over each record's opcode and
//! length, so it knows every record's offset and can step over a bad one: a
//! chunk that fails its check is reported and its records are dropped whole,
//! and the walk goes on with the next record; where a damaged length or opcode
//! loses its place, it goes on at the next record the summary lists. The
//! data-section CRC (the DataEnd record) covers the records outside chunks and
//! attachments, among them the metadata, which has no CRC of its own.
//!
//! A file is *complete* when it ends with its footer and the closing magic; a
//! record that runs past the end of an incomplete file is where a killed writer
//! stopped ([`End::CutShort`]), but in a complete file it is damage, and so is
//! a file cut after its writer finished, a damaged closing magic, or data after
//! the footer.

mod chunk;
mod damage;
mod ending;

pub use damage::{Damage, Resume, ResumeAt};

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

/// What the walk found besides the records it handed on.
#[derive(Debug)]
pub struct Scan {
    /// How the file ends.
    pub end: End,
    /// Records that fail their checks, in file order.
    pub damage: Vec<Damage>,
    /// The summary, when the file is complete, the footer's CRC of it holds
    /// and it reads.
    pub summary: Option<Summary>,
    /// Where that summary begins.
    summary_start: Option<u64>,
    /// The last record was a damaged chunk or one of its message indexes.
    lost_chunk: bool,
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

/// Where the walk of the data section stopped.
enum Stop {
    /// At its DataEnd record (at `at`); the summary begins at `next`.
    DataEnd { at: usize, next: usize },
    /// At a footer record, with no DataEnd before it.
    Footer(usize),
    /// At the file's end, or where it lost its place with nothing to go on at.
    Done,
}

/// Walks `bytes` (which begin with the MCAP magic), handing each sound
/// record to `take` in file order, the records of a chunk once the whole chunk
/// passed its CRC, and a [`Item::Gap`] where records were lost; then checks
/// the file's ending.
pub fn scan<E>(bytes: &[u8], mut take: impl FnMut(Item<'_>) -> Result<(), E>) -> Result<Scan, E> {
    let complete = mcap::read::footer(bytes).is_ok();
    let mut s = Scan {
        end: End::Complete,
        damage: Vec::new(),
        summary: None,
        summary_start: None,
        lost_chunk: false,
    };
    if let Some((summary, start)) = ending::trusted_summary(bytes, &mut s.damage) {
        (s.summary, s.summary_start) = (Some(summary), Some(start));
    }
    match s.walk(bytes, complete, &mut take)? {
        Stop::DataEnd { at, next } => s.check_ending(bytes, next, Some(at), complete),
        Stop::Footer(at) => s.check_ending(bytes, at, None, complete),
        Stop::Done => {}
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
    /// The data section, record by record, up to its DataEnd.
    fn walk<E>(
        &mut self,
        bytes: &[u8],
        complete: bool,
        take: &mut impl FnMut(Item<'_>) -> Result<(), E>,
    ) -> Result<Stop, E> {
        let len = bytes.len();
        let mut pos = MAGIC.len();
        let mut prev = None;
        let mut gaps = 0;
        loop {
            if self.gaps() > gaps {
                gaps = self.gaps();
                take(Item::Gap)?;
            }
            let rest = &bytes[pos..];
            if rest.starts_with(MAGIC) {
                let why =
                    format!("a second MCAP file begins at offset {pos}, inside the data section");
                self.damage.push(Damage::Ending {
                    offset: pos as u64,
                    why,
                });
                return Ok(Stop::Done);
            }
            let Some((opcode, body)) = record_at(rest) else {
                if !complete {
                    let mid_record = !rest.is_empty();
                    self.end = End::CutShort {
                        offset: len as u64,
                        mid_record,
                    };
                    return Ok(Stop::Done);
                }
                let opcode = rest.first().copied().unwrap_or(0);
                let why = match self.misplaced(pos, pos, opcode, prev) {
                    Some(before @ Misplaced::Before(_)) => before,
                    _ => Misplaced::Here("its length runs past the file's end".into()),
                };
                match self.blame(pos, opcode, prev, why) {
                    Some(at) => (pos, prev) = (at, None),
                    None => return Ok(Stop::Done),
                }
                continue;
            };
            let next = pos + RECORD_PREFIX + body.len();
            if opcode != op::DATA_END && self.summary_start == Some(next as u64) {
                let why = format!(
                    "its opcode reads {opcode:#04x}, damaged: the DataEnd record belongs here, where the summary begins"
                );
                self.damage.push(Damage::Record {
                    offset: pos as u64,
                    opcode: op::DATA_END,
                    why,
                    resumed_at: Some(Resume {
                        offset: next as u64,
                        at: ResumeAt::NextRecord,
                    }),
                });
                return Ok(Stop::DataEnd { at: pos, next });
            }
            let Some(why) = self.misplaced(pos, next, opcode, prev) else {
                self.lost_chunk &= opcode == op::MESSAGE_INDEX;
                match opcode {
                    op::FOOTER => return Ok(Stop::Footer(pos)),
                    op::DATA_END => {
                        self.check_data_section(&bytes[..pos], body);
                        return Ok(Stop::DataEnd { at: pos, next });
                    }
                    _ => self.record(pos, &bytes[pos..next], take)?,
                }
                (pos, prev) = (next, Some((pos, opcode)));
                continue;
            };
            match self.blame(pos, opcode, prev, why) {
                Some(at) => (pos, prev) = (at, None),
                None => return Ok(Stop::Done),
            }
        }
    }

    /// Notes where the walk lost its place at `pos` (opcode `opcode` there,
    /// `prev` before it): the record `why` names; where it goes on.
    fn blame(
        &mut self,
        pos: usize,
        opcode: u8,
        prev: Option<(usize, u8)>,
        why: Misplaced,
    ) -> Option<usize> {
        let (at, blamed) = match why {
            Misplaced::Here(_) => (pos, self.listed_opcode(pos).unwrap_or(opcode)),
            Misplaced::Before(_) => prev.unwrap_or((pos, opcode)),
        };
        // A parse failure of the record blamed is said again, better.
        if let Some(Damage::Record { offset, .. }) = self.damage.last()
            && *offset == at as u64
        {
            self.damage.pop();
        }
        self.lost(at, blamed, why.into_text(), pos)
    }

    /// Hands on the record `record` at `offset` (a chunk's records once the
    /// chunk passes its check), or notes its damage.
    fn record<E>(
        &mut self,
        offset: usize,
        record: &[u8],
        take: &mut impl FnMut(Item<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        let (opcode, body) = (record[0], &record[RECORD_PREFIX..]);
        match opcode {
            op::CHUNK => return self.chunk(offset as u64, record, take),
            op::MESSAGE_INDEX => self.count_lost(body),
            _ => match mcap::parse_record(opcode, body) {
                Ok(rec) => take(Item::Record(rec))?,
                Err(e @ mcap::McapError::BadAttachmentCrc { .. }) => {
                    let name = self.attachment_name(offset as u64);
                    self.damage.push(Damage::Attachment {
                        offset: offset as u64,
                        name,
                        why: e.to_string(),
                    });
                }
                Err(e) => self.damage.push(Damage::Record {
                    offset: offset as u64,
                    opcode,
                    why: format!("it does not parse ({e})"),
                    resumed_at: Some(Resume {
                        offset: (offset + record.len()) as u64,
                        at: ResumeAt::NextRecord,
                    }),
                }),
            },
        }
        Ok(())
    }

    /// The records of the chunk `record` at `offset`, handed on only if the
    /// whole chunk decompresses and passes its CRC.
    fn chunk<E>(
        &mut self,
        offset: u64,
        record: &[u8],
        take: &mut impl FnMut(Item<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        let time = |at: usize| {
            let b = record.get(RECORD_PREFIX + at..RECORD_PREFIX + at + 8);
            b.map_or(0, |b| u64::from_le_bytes(b.try_into().unwrap_or_default()))
        };
        let mut listed = self.summary.iter().flat_map(|s| &s.chunk_indexes);
        let limit = listed
            .find(|c| c.chunk_start_offset == offset)
            .map_or(chunk::CHUNK_LIMIT, |c| {
                usize::try_from(c.uncompressed_size).unwrap_or(usize::MAX)
            });
        match chunk::records(record, limit) {
            Ok(records) => {
                for r in records {
                    take(Item::Record(r))?;
                }
            }
            Err(e) => {
                self.damage.push(Damage::Chunk {
                    offset,
                    messages: 0,
                    log_time_ns: [time(0), time(8)],
                    why: e.to_string(),
                });
                self.lost_chunk = true;
            }
        }
        Ok(())
    }

    /// A message index right after a damaged chunk: counts the messages
    /// lost with it.
    fn count_lost(&mut self, body: &[u8]) {
        if !self.lost_chunk {
            return;
        }
        if let Some(Damage::Chunk { messages, .. }) = self.damage.last_mut()
            && let Ok(Record::MessageIndex(index)) = mcap::parse_record(op::MESSAGE_INDEX, body)
        {
            *messages += index.records.len() as u64;
        }
    }

    /// Compares the DataEnd record `body` with the CRC of `data`, only when
    /// nothing in the data section was found damaged (it cannot tell where
    /// the damage is).
    fn check_data_section(&mut self, data: &[u8], body: &[u8]) {
        let Ok(Record::DataEnd(end)) = mcap::parse_record(op::DATA_END, body) else {
            return;
        };
        let in_data = |d: &Damage| !matches!(d, Damage::SummaryCrc { .. } | Damage::Summary { .. });
        if end.data_section_crc == 0 || self.damage.iter().any(in_data) {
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

    /// Whether the record at `pos` (opcode `opcode`, ending at `next`) is
    /// out of place: an opcode no data section holds, a record the summary
    /// does not list where it lists that kind, or one that runs over a
    /// record the summary lists; `prev` is the record before it.
    fn misplaced(
        &self,
        pos: usize,
        next: usize,
        opcode: u8,
        prev: Option<(usize, u8)>,
    ) -> Option<Misplaced> {
        let listed_here = self.listed().find(|(o, _)| *o == pos as u64);
        let fits = match opcode {
            op::HEADER => pos == MAGIC.len(),
            op::SCHEMA | op::CHANNEL | op::MESSAGE | op::MESSAGE_INDEX => true,
            op::DATA_END | op::FOOTER => true,
            op::CHUNK | op::ATTACHMENT | op::METADATA => {
                let kind = ResumeAt::of(opcode);
                listed_here.is_some_and(|(_, k)| k == kind)
                    || !self.listed().any(|(_, k)| k == kind)
            }
            _ => false,
        };
        if !fits {
            if prev.is_some() && listed_here.is_none() {
                return Some(Misplaced::Before(format!(
                    "its length is damaged: it ends at offset {pos}, where no record begins (opcode {opcode:#04x} there)"
                )));
            }
            let why = match listed_here {
                Some((_, kind)) => format!("the summary lists a {} here", kind.name()),
                None => "a file's first record is its header".into(),
            };
            return Some(Misplaced::Here(format!(
                "its opcode reads {opcode:#04x}, damaged: {why}"
            )));
        }
        let over = self
            .listed()
            .filter(|(o, _)| *o > pos as u64 && *o < next as u64)
            .min_by_key(|(o, _)| *o)?;
        Some(Misplaced::Here(format!(
            "its length ({}) is damaged: it runs over the {} the summary lists at offset {}",
            next - pos - RECORD_PREFIX,
            over.1.name(),
            over.0
        )))
    }

    /// Notes the record at `at` where the walk lost its place; where it goes
    /// on: the next record the summary lists after `after`.
    fn lost(&mut self, at: usize, opcode: u8, why: String, after: usize) -> Option<usize> {
        let resumed_at = self
            .listed()
            .filter(|(o, _)| *o > after as u64)
            .min_by_key(|(o, _)| *o)
            .map(|(offset, at)| Resume { offset, at });
        self.damage.push(Damage::Record {
            offset: at as u64,
            opcode,
            why,
            resumed_at,
        });
        resumed_at.map(|r| r.offset as usize)
    }

    /// The records the (trusted) summary lists: chunks, attachments,
    /// metadata, by offset.
    fn listed(&self) -> impl Iterator<Item = (u64, ResumeAt)> + '_ {
        self.summary.iter().flat_map(|s| {
            let chunks = s
                .chunk_indexes
                .iter()
                .map(|c| (c.chunk_start_offset, ResumeAt::Chunk));
            let attachments = s
                .attachment_indexes
                .iter()
                .map(|a| (a.offset, ResumeAt::Attachment));
            let metadata = s
                .metadata_indexes
                .iter()
                .map(|m| (m.offset, ResumeAt::Metadata));
            chunks.chain(attachments).chain(metadata)
        })
    }

    /// The opcode of the record the summary lists at `pos`.
    fn listed_opcode(&self, pos: usize) -> Option<u8> {
        let (_, kind) = self.listed().find(|(o, _)| *o == pos as u64)?;
        Some(kind.opcode())
    }

    /// Damaged records so far where messages may have been lost.
    fn gaps(&self) -> usize {
        self.damage.iter().filter(|d| d.is_gap()).count()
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

/// Why a record is out of place.
enum Misplaced {
    /// Its own opcode or length is damaged.
    Here(String),
    /// It is no record: the length of the one before it is damaged.
    Before(String),
}

impl Misplaced {
    fn into_text(self) -> String {
        match self {
            Self::Here(s) | Self::Before(s) => s,
        }
    }
}
