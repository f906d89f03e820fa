//! The sparse dataset format: round trip, size, and clear errors.

use tunnel_models::testutil::{random_sparse_image, temp_dir};
use tunnel_tasks::raster::{IMAGE_HEIGHT, IMAGE_LEN, IMAGE_WIDTH, raster};
use tunnel_training::dataset::{
    DatasetError, DatasetWriter, FORMAT_VERSION, SampleMeta, SparseDataset, YawSamples,
    encode_record,
};

const PLANE: usize = IMAGE_HEIGHT * IMAGE_WIDTH;

fn meta(i: usize) -> SampleMeta {
    SampleMeta {
        psi_d_rad: 0.01 * i as f32 - 0.3,
        roll_rad: 0.02 * i as f32,
        pitch_rad: -0.01 * i as f32,
    }
}

#[test]
fn round_trip_across_files_within_half_precision() {
    let dir = temp_dir("ds-roundtrip");
    let imgs: Vec<Vec<f32>> = (0..30u64).map(|s| random_sparse_image(s, 720)).collect();
    // Two shards, written out of name order: reading sorts by file name.
    for (name, range) in [("part-001.tyaw", 20..30), ("part-000.tyaw", 0..20)] {
        let mut w = DatasetWriter::create(dir.join(name)).unwrap();
        for i in range.clone() {
            w.write(&meta(i), &imgs[i]).unwrap();
        }
        assert_eq!(w.finish().unwrap(), range.len() as u64);
    }
    std::fs::write(dir.join("notes.txt"), "not a dataset").unwrap();
    let ds = SparseDataset::open_dir(&dir).unwrap();
    assert_eq!(ds.len(), 30);
    let mut out = vec![1.0f32; IMAGE_LEN];
    for (i, img) in imgs.iter().enumerate() {
        let m = ds.decode(i, &mut out).unwrap();
        assert_eq!(m, meta(i));
        for (a, b) in img.iter().zip(&out) {
            assert!((a - b).abs() <= a.abs() * 1e-3, "sample {i}: {a} vs {b}");
            assert_eq!(*a == 0.0, *b == 0.0);
        }
        assert_eq!(ds.sample_into(i, &mut out).unwrap(), meta(i).psi_d_rad);
    }
    assert!(matches!(
        ds.decode(30, &mut out),
        Err(DatasetError::OutOfRange { index: 30, len: 30 })
    ));
}

#[test]
fn raster_images_are_compact() {
    // A real raster image (the shared raster function) of ~720 points on a
    // ring: shared pitch/roll channels, ~4 bytes per lit pixel.
    let pts: Vec<[f32; 3]> = (0..720)
        .map(|k| {
            let a = k as f32 * std::f32::consts::TAU / 720.0;
            [3.0 * a.cos(), 5.0 * a.cos(), 4.0 * a.sin()]
        })
        .collect();
    let mut img = [0.0f32; IMAGE_LEN];
    raster(&pts, 0.1, -0.2, &mut img);
    let lit = (0..PLANE).filter(|&p| img[p] != 0.0).count();
    let mut rec = Vec::new();
    encode_record(&meta(1), &img, &mut rec).unwrap();
    assert!(lit > 60, "{lit}");
    assert_eq!(rec.len(), 15 + 2 * lit + 2 * lit + 2 + 2, "lit {lit}");
    // 120k samples of 720 lit pixels each stay far below 1 GB.
    let per_sample_720 = 15 + 4 * 720 + 4;
    assert!(120_000 * per_sample_720 < 400_000_000);
    // An image whose pitch channel varies is stored per pixel, still exactly.
    let mut varied = img;
    let first = (0..PLANE).find(|&p| img[p] != 0.0).unwrap();
    varied[PLANE + first] = 0.9;
    let mut rec2 = Vec::new();
    encode_record(&meta(1), &varied, &mut rec2).unwrap();
    assert_eq!(rec2.len(), rec.len() + 2 * (lit - 1));
}

#[test]
fn empty_image_round_trips() {
    let dir = temp_dir("ds-empty");
    let path = dir.join("a.tyaw");
    let mut w = DatasetWriter::create(&path).unwrap();
    w.write(&meta(0), &vec![0.0; IMAGE_LEN]).unwrap();
    w.write(&meta(1), &random_sparse_image(1, 50)).unwrap();
    w.finish().unwrap();
    let ds = SparseDataset::open(&path).unwrap();
    let mut out = vec![5.0; IMAGE_LEN];
    ds.decode(0, &mut out).unwrap();
    assert!(out.iter().all(|&v| v == 0.0));
    assert_eq!(ds.meta(1).unwrap(), meta(1));
}

#[test]
fn bad_files_are_clear_errors() {
    let dir = temp_dir("ds-bad");
    // Wrong image length.
    let mut w = DatasetWriter::create(dir.join("x.tyaw")).unwrap();
    assert!(matches!(
        w.write(&meta(0), &[0.0; 10]),
        Err(DatasetError::ImageLength(10))
    ));
    w.write(&meta(0), &random_sparse_image(2, 200)).unwrap();
    w.finish().unwrap();
    // Truncated record.
    let bytes = std::fs::read(dir.join("x.tyaw")).unwrap();
    std::fs::write(dir.join("cut.tyaw"), &bytes[..bytes.len() - 3]).unwrap();
    let e = SparseDataset::open(dir.join("cut.tyaw")).err().unwrap();
    assert!(matches!(e, DatasetError::Corrupt { offset: 8, .. }), "{e}");
    assert!(e.to_string().contains("cut.tyaw"));
    // Bad magic and wrong version.
    std::fs::write(dir.join("magic.tyaw"), b"NOPE\x01\x00\x00\x00").unwrap();
    assert!(matches!(
        SparseDataset::open(dir.join("magic.tyaw")),
        Err(DatasetError::BadMagic { .. })
    ));
    let mut v2 = bytes.clone();
    v2[4] = (FORMAT_VERSION + 1) as u8;
    std::fs::write(dir.join("v2.tyaw"), v2).unwrap();
    let e = SparseDataset::open(dir.join("v2.tyaw")).err().unwrap();
    assert!(matches!(e, DatasetError::Version { found, .. } if found == FORMAT_VERSION + 1));
    // Missing file and empty folder.
    let e = SparseDataset::open(dir.join("missing.tyaw")).err().unwrap();
    assert!(matches!(e, DatasetError::Io { .. }) && e.to_string().contains("missing.tyaw"));
    let empty = temp_dir("ds-bad-empty");
    assert!(matches!(
        SparseDataset::open_dir(&empty),
        Err(DatasetError::Empty(_))
    ));
}
