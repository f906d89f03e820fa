//! The compact sparse on-disk training set: the simulator writes it
//! ([`DatasetWriter`]), training reads it ([`SparseDataset`]).
//!
//! A file (`*.tyaw`) is an 8-byte header — magic `b"TYAW"`, format version
//! `u16` ([`FORMAT_VERSION`]), `u16` zero — followed by records, all
//! little-endian:
//!
//! | field | type |
//! | --- | --- |
//! | ψd, roll, pitch (rad) | 3 × `f32` |
//! | `n`: pixels with any non-zero channel | `u16` |
//! | `shared`: bit c set ⇔ channel c has one value for all `n` pixels | `u8` |
//! | pixel indices `row·80 + col`, ascending | `n` × `u16` |
//! | per channel: one `f16` if shared, else `n` × `f16` | |
//!
//! With ~720 lit pixels and the pitch/roll channels shared, a record is about
//! 2.9 kB, so 120k samples take about 350 MB. Values are stored as IEEE half
//! floats (relative error ≤ 2⁻¹¹); every other pixel is zero.
//!
//! ```
//! use tunnel_training::dataset::{DatasetWriter, SampleMeta, SparseDataset, YawSamples};
//! use tunnel_tasks::raster::IMAGE_LEN;
//! let dir = std::env::temp_dir().join(format!("tyaw-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("part-000.tyaw");
//! let mut image = vec![0.0f32; IMAGE_LEN];
//! image[5] = 0.5;
//! let meta = SampleMeta { psi_d_rad: 0.1, roll_rad: 0.0, pitch_rad: 0.0 };
//! let mut w = DatasetWriter::create(&path).unwrap();
//! w.write(&meta, &image).unwrap();
//! assert_eq!(w.finish().unwrap(), 1);
//! let ds = SparseDataset::open_dir(&dir).unwrap();
//! let mut out = vec![0.0f32; IMAGE_LEN];
//! assert_eq!(ds.sample_into(0, &mut out).unwrap(), 0.1);
//! assert_eq!(out[5], 0.5);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use half::f16;
use tunnel_tasks::raster::{IMAGE_CHANNELS, IMAGE_HEIGHT, IMAGE_LEN, IMAGE_WIDTH};

/// First four bytes of every dataset file.
pub const MAGIC: [u8; 4] = *b"TYAW";
/// Version of the record layout described in the module docs.
pub const FORMAT_VERSION: u16 = 1;
/// File-name extension of dataset files.
pub const EXTENSION: &str = "tyaw";

const PLANE: usize = IMAGE_HEIGHT * IMAGE_WIDTH;
const HEADER_LEN: usize = 8;
const FIXED_LEN: usize = 15;

/// The ground truth stored with each image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleMeta {
    /// Yaw of the body relative to the tunnel axis tangent (label), rad.
    pub psi_d_rad: f32,
    /// Roll of the body, rad.
    pub roll_rad: f32,
    /// Pitch of the body, rad.
    pub pitch_rad: f32,
}

/// Errors of dataset writing and reading.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file could not be created, read or written.
    #[error("dataset file {path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file does not start with the dataset magic.
    #[error("{path} is not a yaw dataset file (bad magic)")]
    BadMagic {
        /// The file.
        path: PathBuf,
    },
    /// The file has a format version this code does not read.
    #[error("{path}: dataset format version {found}, expected {FORMAT_VERSION}")]
    Version {
        /// The file.
        path: PathBuf,
        /// Version found in the header.
        found: u16,
    },
    /// A record is cut short or has a pixel index outside the image.
    #[error("{path}: corrupt record at byte {offset}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Byte offset of the record.
        offset: usize,
    },
    /// An image passed to the writer or reader has the wrong length.
    #[error("image has {0} values, expected {IMAGE_LEN}")]
    ImageLength(usize),
    /// A sample index past the end of the dataset.
    #[error("sample {index} out of range (dataset has {len})")]
    OutOfRange {
        /// Requested index.
        index: usize,
        /// Number of samples.
        len: usize,
    },
    /// A folder holds no dataset file.
    #[error("no *.{EXTENSION} files in {0}")]
    Empty(PathBuf),
}

/// Appends one encoded record for `image` (CHW, [`IMAGE_LEN`] values) to
/// `out`; lets the simulator encode in parallel and write in order with
/// [`DatasetWriter::write_record`].
pub fn encode_record(
    meta: &SampleMeta,
    image: &[f32],
    out: &mut Vec<u8>,
) -> Result<(), DatasetError> {
    if image.len() != IMAGE_LEN {
        return Err(DatasetError::ImageLength(image.len()));
    }
    let lit: Vec<u16> = (0..PLANE)
        .filter(|&p| (0..IMAGE_CHANNELS).any(|c| image[c * PLANE + p] != 0.0))
        .map(|p| p as u16)
        .collect();
    let mut shared = 0u8;
    for c in 0..IMAGE_CHANNELS {
        let first = lit
            .first()
            .map(|&p| f16::from_f32(image[c * PLANE + p as usize]));
        if let Some(first) = first
            && lit
                .iter()
                .all(|&p| f16::from_f32(image[c * PLANE + p as usize]).to_bits() == first.to_bits())
        {
            shared |= 1 << c;
        }
    }
    for v in [meta.psi_d_rad, meta.roll_rad, meta.pitch_rad] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&(lit.len() as u16).to_le_bytes());
    out.push(shared);
    for &p in &lit {
        out.extend_from_slice(&p.to_le_bytes());
    }
    for c in 0..IMAGE_CHANNELS {
        let n = if shared & (1 << c) != 0 { 1 } else { lit.len() };
        for &p in &lit[..n] {
            out.extend_from_slice(&f16::from_f32(image[c * PLANE + p as usize]).to_le_bytes());
        }
    }
    Ok(())
}

/// Streams records into one dataset file.
pub struct DatasetWriter {
    path: PathBuf,
    out: BufWriter<File>,
    count: u64,
    scratch: Vec<u8>,
}

impl DatasetWriter {
    /// Creates (truncates) `path` and writes the header.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, DatasetError> {
        let path = path.as_ref().to_path_buf();
        let io = |source| DatasetError::Io {
            path: path.clone(),
            source,
        };
        let mut out = BufWriter::new(File::create(&path).map_err(io)?);
        out.write_all(&MAGIC).map_err(io)?;
        out.write_all(&FORMAT_VERSION.to_le_bytes()).map_err(io)?;
        out.write_all(&[0, 0]).map_err(io)?;
        Ok(Self {
            path,
            out,
            count: 0,
            scratch: Vec::with_capacity(8192),
        })
    }

    /// Encodes and appends one sample.
    pub fn write(&mut self, meta: &SampleMeta, image: &[f32]) -> Result<(), DatasetError> {
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        let r = encode_record(meta, image, &mut buf).and_then(|()| self.write_record(&buf));
        self.scratch = buf;
        r
    }

    /// Appends records already made by [`encode_record`] (one or several).
    pub fn write_record(&mut self, record: &[u8]) -> Result<(), DatasetError> {
        self.out
            .write_all(record)
            .map_err(|source| DatasetError::Io {
                path: self.path.clone(),
                source,
            })?;
        self.count += 1;
        Ok(())
    }

    /// Flushes the file; returns the number of `write`/`write_record` calls.
    pub fn finish(mut self) -> Result<u64, DatasetError> {
        self.out.flush().map_err(|source| DatasetError::Io {
            path: self.path.clone(),
            source,
        })?;
        Ok(self.count)
    }
}

/// A source of labelled images for training.
pub trait YawSamples: Sync {
    /// Number of samples.
    fn len(&self) -> usize;
    /// `true` when there is no sample.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Writes image `i` (CHW, zeros included) into `out` and returns its
    /// label ψd in radians.
    fn sample_into(&self, i: usize, out: &mut [f32]) -> Result<f32, DatasetError>;
}

/// In-memory samples: `(image CHW, ψd rad)` pairs.
impl YawSamples for [(Vec<f32>, f32)] {
    fn len(&self) -> usize {
        <[_]>::len(self)
    }
    fn sample_into(&self, i: usize, out: &mut [f32]) -> Result<f32, DatasetError> {
        let (img, label) = self.get(i).ok_or(DatasetError::OutOfRange {
            index: i,
            len: <[_]>::len(self),
        })?;
        if img.len() != out.len() {
            return Err(DatasetError::ImageLength(img.len()));
        }
        out.copy_from_slice(img);
        Ok(*label)
    }
}

/// Dataset files loaded into memory, records indexed.
pub struct SparseDataset {
    files: Vec<(PathBuf, Vec<u8>)>,
    /// (file, byte offset) of every record.
    records: Vec<(u32, u32)>,
}

fn rd_u16(b: &[u8], o: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(o..o + 2)?.try_into().ok()?))
}

fn rd_f32(b: &[u8], o: usize) -> Option<f32> {
    Some(f32::from_le_bytes(b.get(o..o + 4)?.try_into().ok()?))
}

/// Length of the record at `o`, or `None` when cut short.
fn record_len(b: &[u8], o: usize) -> Option<usize> {
    let n = rd_u16(b, o + 12)? as usize;
    let shared = *b.get(o + 14)?;
    let values: usize = (0..IMAGE_CHANNELS)
        .map(|c| if shared & (1 << c) != 0 { 1 } else { n })
        .sum();
    let len = FIXED_LEN + 2 * n + 2 * if n == 0 { 0 } else { values };
    (o + len <= b.len()).then_some(len)
}

/// The `*.tyaw` files of `dir` in file-name order; an error if it has none.
pub(crate) fn tyaw_files(dir: &Path) -> Result<Vec<PathBuf>, DatasetError> {
    let io = |source| DatasetError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == EXTENSION))
        .collect();
    if paths.is_empty() {
        return Err(DatasetError::Empty(dir.to_path_buf()));
    }
    paths.sort();
    Ok(paths)
}

impl SparseDataset {
    /// Loads one dataset file.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, DatasetError> {
        let mut ds = Self {
            files: Vec::new(),
            records: Vec::new(),
        };
        ds.add_file(path.as_ref())?;
        Ok(ds)
    }

    /// Loads every `*.tyaw` file of `dir`, in file-name order.
    pub fn open_dir(dir: impl AsRef<Path>) -> Result<Self, DatasetError> {
        Self::open_dirs(&[dir.as_ref()])
    }

    /// Loads every `*.tyaw` file of each of `dirs`, folder by folder, each in file-name
    /// order (one dataset of all their samples).
    pub fn open_dirs(dirs: &[&Path]) -> Result<Self, DatasetError> {
        let mut ds = Self {
            files: Vec::new(),
            records: Vec::new(),
        };
        for dir in dirs {
            for p in tyaw_files(dir)? {
                ds.add_file(&p)?;
            }
        }
        Ok(ds)
    }

    fn add_file(&mut self, path: &Path) -> Result<(), DatasetError> {
        let bytes = std::fs::read(path).map_err(|source| DatasetError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        if bytes.len() < HEADER_LEN || bytes[..4] != MAGIC {
            return Err(DatasetError::BadMagic {
                path: path.to_path_buf(),
            });
        }
        let version = rd_u16(&bytes, 4).unwrap_or(0);
        if version != FORMAT_VERSION {
            return Err(DatasetError::Version {
                path: path.to_path_buf(),
                found: version,
            });
        }
        let file = self.files.len() as u32;
        let mut o = HEADER_LEN;
        while o < bytes.len() {
            let len = record_len(&bytes, o).ok_or(DatasetError::Corrupt {
                path: path.to_path_buf(),
                offset: o,
            })?;
            self.records.push((file, o as u32));
            o += len;
        }
        self.files.push((path.to_path_buf(), bytes));
        Ok(())
    }

    /// Ground truth of sample `i`.
    pub fn meta(&self, i: usize) -> Result<SampleMeta, DatasetError> {
        let (b, o, _) = self.record(i)?;
        Ok(SampleMeta {
            psi_d_rad: rd_f32(b, o).unwrap_or(f32::NAN),
            roll_rad: rd_f32(b, o + 4).unwrap_or(f32::NAN),
            pitch_rad: rd_f32(b, o + 8).unwrap_or(f32::NAN),
        })
    }

    fn record(&self, i: usize) -> Result<(&[u8], usize, &Path), DatasetError> {
        let &(f, o) = self.records.get(i).ok_or(DatasetError::OutOfRange {
            index: i,
            len: self.records.len(),
        })?;
        let (path, bytes) = &self.files[f as usize];
        Ok((bytes, o as usize, path))
    }

    /// Decodes sample `i` into `out` (CHW, [`IMAGE_LEN`] values, zeros
    /// included) and returns its ground truth.
    pub fn decode(&self, i: usize, out: &mut [f32]) -> Result<SampleMeta, DatasetError> {
        if out.len() != IMAGE_LEN {
            return Err(DatasetError::ImageLength(out.len()));
        }
        let meta = self.meta(i)?;
        let (b, o, path) = self.record(i)?;
        let corrupt = || DatasetError::Corrupt {
            path: path.to_path_buf(),
            offset: o,
        };
        out.fill(0.0);
        let n = rd_u16(b, o + 12).ok_or_else(corrupt)? as usize;
        let shared = b[o + 14];
        let idx0 = o + FIXED_LEN;
        let mut v = idx0 + 2 * n;
        for c in 0..IMAGE_CHANNELS {
            let is_shared = shared & (1 << c) != 0;
            for k in 0..n {
                let p = rd_u16(b, idx0 + 2 * k).ok_or_else(corrupt)? as usize;
                if p >= PLANE {
                    return Err(corrupt());
                }
                let at = if is_shared { v } else { v + 2 * k };
                let val = f16::from_bits(rd_u16(b, at).ok_or_else(corrupt)?);
                out[c * PLANE + p] = val.to_f32();
            }
            if n > 0 {
                v += if is_shared { 2 } else { 2 * n };
            }
        }
        Ok(meta)
    }

    /// Total bytes of records and headers held in memory.
    pub fn byte_len(&self) -> usize {
        self.files.iter().map(|(_, b)| b.len()).sum()
    }
}

impl YawSamples for SparseDataset {
    fn len(&self) -> usize {
        self.records.len()
    }
    fn sample_into(&self, i: usize, out: &mut [f32]) -> Result<f32, DatasetError> {
        Ok(self.decode(i, out)?.psi_d_rad)
    }
}
