//! What a record that fails its check is called in a report.

use mcap::records::op;

/// A record that fails its check, by offset in the file.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "record", rename_all = "snake_case")]
pub enum Damage {
    /// A chunk fails its CRC, does not decompress or its header does not
    /// parse; its records are dropped.
    Chunk {
        /// Offset of the chunk record.
        offset: u64,
        /// Messages its own message indexes list (0 if they are unknown).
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
    /// A record that does not parse, or where the walk lost its place (its
    /// length or opcode is damaged); the walk went on at `resumed_at` or
    /// stopped there.
    Record {
        /// Offset of the record.
        offset: u64,
        /// Its opcode as read.
        opcode: u8,
        /// What the check found.
        why: String,
        /// Where reading went on (`None`: it stopped).
        resumed_at: Option<Resume>,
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
    /// The summary section (with the footer up to its CRC) fails the CRC the
    /// footer stores: its counts and index are not used.
    SummaryCrc {
        /// The CRC the footer stores.
        stored: u32,
        /// The CRC of its bytes.
        computed: u32,
    },
    /// The summary section does not read.
    Summary {
        /// What the reader found.
        why: String,
    },
    /// The file does not end as a finished recording does: cut after its
    /// writer finished, its closing magic damaged, data after its footer.
    Ending {
        /// Where in the file.
        offset: u64,
        /// What was found.
        why: String,
    },
}

/// Where the walk went on after a damaged record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Resume {
    /// Offset it went on at.
    pub offset: u64,
    /// What is there.
    pub at: ResumeAt,
}

/// What the walk went on at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ResumeAt {
    /// The record after the damaged one (its length held).
    NextRecord,
    /// The next chunk the summary lists.
    Chunk,
    /// The next attachment the summary lists.
    Attachment,
    /// The next metadata record the summary lists.
    Metadata,
}

impl Damage {
    /// Messages may have been lost with it: what follows is not continuous
    /// with what came before.
    pub fn is_gap(&self) -> bool {
        match self {
            Self::Chunk { .. } => true,
            Self::Record { opcode, .. } => {
                matches!(*opcode, op::CHUNK | op::MESSAGE | op::SCHEMA | op::CHANNEL)
            }
            _ => false,
        }
    }
}

/// What a record of opcode `opcode` is called.
fn record_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::ATTACHMENT => "attachment",
        op::METADATA => "metadata",
        op::DATA_END => "DataEnd",
        op::FOOTER => "footer",
        _ => "unknown",
    }
}

impl std::fmt::Display for Resume {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match self.at {
            ResumeAt::NextRecord => "the next record",
            ResumeAt::Chunk => "the next chunk the summary lists",
            ResumeAt::Attachment => "the next attachment the summary lists",
            ResumeAt::Metadata => "the next metadata record the summary lists",
        };
        write!(f, "read on at {what}, at offset {}", self.offset)
    }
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
            Self::Attachment { offset, name, why } => write!(
                f,
                "the attachment {name:?} at offset {offset} fails its CRC ({why})"
            ),
            Self::Record {
                offset,
                opcode,
                why,
                resumed_at,
            } => {
                match record_name(*opcode) {
                    "unknown" => write!(
                        f,
                        "the record at offset {offset} (opcode {opcode:#04x}): {why}"
                    )?,
                    name => write!(f, "the {name} record at offset {offset}: {why}")?,
                }
                match resumed_at {
                    Some(r) => write!(f, "; {r}"),
                    None => write!(f, "; nothing after it was read"),
                }
            }
            Self::DataSection { stored, computed } => write!(
                f,
                "the data section fails its CRC (stored {stored:08x}, computed {computed:08x}) though every chunk and attachment passes its own: a record outside them, such as the metadata, was altered"
            ),
            Self::SummaryCrc { stored, computed } => write!(
                f,
                "the summary fails its CRC (stored {stored:08x}, computed {computed:08x}): its counts and index are not used"
            ),
            Self::Summary { why } => write!(f, "the summary section does not read ({why})"),
            Self::Ending { why, .. } => f.write_str(why),
        }
    }
}

impl ResumeAt {
    /// The kind of record a listed record of opcode `opcode` is.
    pub(crate) fn of(opcode: u8) -> Self {
        match opcode {
            op::CHUNK => Self::Chunk,
            op::ATTACHMENT => Self::Attachment,
            op::METADATA => Self::Metadata,
            _ => Self::NextRecord,
        }
    }

    /// The opcode of a record of this kind.
    pub(crate) fn opcode(self) -> u8 {
        match self {
            Self::Chunk => op::CHUNK,
            Self::Attachment => op::ATTACHMENT,
            Self::Metadata => op::METADATA,
            Self::NextRecord => 0,
        }
    }

    /// What a listed record of this kind is called.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Self::Chunk => "chunk",
            Self::Attachment => "attachment",
            Self::Metadata => "metadata record",
            Self::NextRecord => "record",
        }
    }
}
