//! The training loop end to end on a small analytic set: raster images of
//! synthetic tunnel scans (the shared raster function) labelled with ψd.

use tunnel_models::arch::Normalisation;
use tunnel_models::dataset::{DatasetWriter, SampleMeta, SparseDataset};
use tunnel_models::testutil::temp_dir;
use tunnel_models::train::{EpochRow, TrainConfig, TrainError, TrainEvent, train, write_csv};
use tunnel_models::weights::{Manifest, save_weights};
use tunnel_models::YawNet;
use tunnel_tasks::PointCloud;
use tunnel_tasks::fusion::Fusion;
use tunnel_tasks::raster::{IMAGE_LEN, raster};
use tunnel_tasks::synthetic::SyntheticTunnel;

/// `n` samples: ψd spread over ±40°, roll/pitch and offsets varied.
fn samples(n: usize) -> Vec<(Vec<f32>, f32)> {
    let mut cloud = PointCloud::new();
    (0..n)
        .map(|i| {
            let f = |k: usize, m: usize| ((i * k) % m) as f64 / m as f64 - 0.5;
            let yaw = (80.0 * f(37, 101)).to_radians();
            let (roll, pitch) = ((30.0 * f(13, 29)).to_radians(), (30.0 * f(7, 31)).to_radians());
            let shape = if i % 2 == 0 { SyntheticTunnel::circle(2.0 + f(3, 7)) } else { SyntheticTunnel::horseshoe(2.5, 1.4) };
            let t = shape.with_offset(f(11, 17), 0.5 * f(5, 13)).with_attitude(yaw, roll, pitch);
            let scan = t.scan();
            Fusion::new(&scan).step(&scan, roll as f32, pitch as f32, &mut cloud).unwrap();
            let mut img = [0.0f32; IMAGE_LEN];
            raster(cloud.points(), roll as f32, pitch as f32, &mut img);
            (img.to_vec(), yaw as f32)
        })
        .collect()
}

#[test]
fn trains_reports_and_exports() {
    let data = samples(320);
    // Through the on-disk format, as `tunnel train` will.
    let dir = temp_dir("train");
    let mut w = DatasetWriter::create(dir.join("part-000.tyaw")).unwrap();
    for (img, label) in &data {
        w.write(&SampleMeta { psi_d_rad: *label, roll_rad: 0.0, pitch_rad: 0.0 }, img).unwrap();
    }
    w.finish().unwrap();
    let ds = SparseDataset::open_dir(&dir).unwrap();

    let cfg = TrainConfig { epochs: 5, batch_size: 32, patience: 10, seed: 3, ..Default::default() };
    let (mut batches, mut epochs) = (0, 0);
    let report = train(&cfg, &ds, &mut |ev| match ev {
        TrainEvent::Batch { total, done, .. } => {
            assert!(done <= total);
            batches += 1;
        }
        TrainEvent::Epoch(_) => epochs += 1,
    })
    .unwrap();
    assert_eq!((report.train_len, report.val_len), (288, 32));
    assert_eq!(report.rows.len(), 5);
    assert_eq!((batches, epochs), (5 * 9, 5));
    let first = report.rows[0];
    let last = report.rows[4];
    eprintln!("{:?}", report.rows);
    // Labels are uniform in ±1 (normalised): predicting 0 gives MSE ≈ 1/3.
    assert!(last.train_loss < 0.8 * first.train_loss, "{first:?} → {last:?}");
    assert!(report.best_val_rmse_deg.is_finite() && report.best_val_rmse_deg < 22.0, "{}", report.best_val_rmse_deg);
    assert!(report.rows.iter().all(|r| r.samples_per_s > 0.0));
    let best = report.rows.iter().map(|r| r.val_loss).fold(f64::INFINITY, f64::min);
    assert_eq!(report.rows[report.best_epoch - 1].val_loss, best);

    // CSV.
    let csv = dir.join("curve.csv");
    write_csv(&csv, &report.rows).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with(EpochRow::CSV_HEADER));
    assert_eq!(text.lines().count(), 6);

    // Export: the kept (best) weights load in YawNet, whose answer on a
    // validation-like image reproduces the reported accuracy scale.
    let path = dir.join("yaw_cnn.safetensors");
    let info = report.training_info(&cfg, None);
    save_weights(&report.varmap, &path, &Manifest::new(cfg.normalisation, info)).unwrap();
    let mut net = YawNet::load(&path).unwrap();
    let mut sse = 0.0;
    for (img, label) in data.iter().take(64) {
        let arr: &[f32; IMAGE_LEN] = img.as_slice().try_into().unwrap();
        sse += f64::from(net.infer(arr) - label).powi(2);
    }
    let rmse_deg = (sse / 64.0).sqrt().to_degrees();
    assert!(rmse_deg < 25.0, "{rmse_deg}");
    assert_eq!(net.normalisation(), &Normalisation::default());
}

#[test]
fn early_stopping_and_bad_settings() {
    let data = samples(40);
    // A huge learning rate makes validation worse after the first epoch.
    let mut cfg = TrainConfig { epochs: 20, batch_size: 8, patience: 2, seed: 1, ..Default::default() };
    cfg.optimizer.lr = 0.5;
    let report = train(&cfg, data.as_slice(), &mut |_| {}).unwrap();
    assert!(report.stopped_early, "{:?}", report.rows);
    assert_eq!(report.rows.len(), report.best_epoch + 2);
    let one = &data[..1];
    assert!(matches!(train(&cfg, one, &mut |_| {}), Err(TrainError::TooFewSamples(1))));
    let zero_batch = TrainConfig { batch_size: 0, ..Default::default() };
    assert!(matches!(train(&zero_batch, data.as_slice(), &mut |_| {}), Err(TrainError::Config(_))));
}
