//! The training loop end to end on a small analytic set: raster images of
//! synthetic tunnel scans (the shared raster function) labelled with ψd.

use tunnel_models::YawNet;
use tunnel_models::arch::Normalisation;
use tunnel_models::testutil::temp_dir;
use tunnel_models::weights::Manifest;
use tunnel_tasks::PointCloud;
use tunnel_tasks::fusion::Fusion;
use tunnel_tasks::raster::{IMAGE_LEN, raster};
use tunnel_tasks::synthetic::SyntheticTunnel;
use tunnel_training::dataset::{DatasetWriter, SampleMeta, SparseDataset};
use tunnel_training::save::save_weights;
use tunnel_training::train::{EpochRow, TrainConfig, TrainError, TrainEvent, train, write_csv};

/// `n` samples: ψd spread over ±40°, roll/pitch and offsets varied.
fn samples(n: usize) -> Vec<(Vec<f32>, f32)> {
    let mut cloud = PointCloud::new();
    (0..n)
        .map(|i| {
            let f = |k: usize, m: usize| ((i * k) % m) as f64 / m as f64 - 0.5;
            let yaw = (80.0 * f(37, 101)).to_radians();
            let (roll, pitch) = (
                (30.0 * f(13, 29)).to_radians(),
                (30.0 * f(7, 31)).to_radians(),
            );
            let shape = if i % 2 == 0 {
                SyntheticTunnel::circle(2.0 + f(3, 7))
            } else {
                SyntheticTunnel::horseshoe(2.5, 1.4)
            };
            let t = shape
                .with_offset(f(11, 17), 0.5 * f(5, 13))
                .with_attitude(yaw, roll, pitch);
            let scan = t.scan();
            Fusion::new(&scan)
                .step(&scan, roll as f32, pitch as f32, &mut cloud)
                .unwrap();
            let mut img = [0.0f32; IMAGE_LEN];
            raster(cloud.points(), roll as f32, pitch as f32, &mut img);
            (img.to_vec(), yaw as f32)
        })
        .collect()
}

/// `n` random sparse images whose label grows with the number of lit pixels:
/// quick to learn, so a few epochs show whether the loop trains at all.
fn easy_samples(n: usize) -> Vec<(Vec<f32>, f32)> {
    (0..n)
        .map(|i| {
            let k = 100 + (i * 37) % 600;
            let label = ((k as f32 - 400.0) / 300.0) * 40f32.to_radians();
            (
                tunnel_models::testutil::random_sparse_image(i as u64, k),
                label,
            )
        })
        .collect()
}

#[test]
fn trains_reports_and_exports() {
    let data = easy_samples(320);
    // Through the on-disk format, as `tunnel train` will.
    let dir = temp_dir("train");
    let mut w = DatasetWriter::create(dir.join("part-000.tyaw")).unwrap();
    for (img, label) in &data {
        w.write(
            &SampleMeta {
                psi_d_rad: *label,
                roll_rad: 0.0,
                pitch_rad: 0.0,
            },
            img,
        )
        .unwrap();
    }
    w.finish().unwrap();
    let ds = SparseDataset::open_dir(&dir).unwrap();

    let mut cfg = TrainConfig {
        epochs: 6,
        batch_size: 16,
        patience: 10,
        seed: 3,
        // These labels are not mirror-symmetric: no mirroring.
        mirror: false,
        ..Default::default()
    };
    cfg.optimizer.lr = 3e-3;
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
    assert_eq!(report.rows.len(), 6);
    assert_eq!((batches, epochs), (6 * 18, 6));
    let first = report.rows[0];
    let last = report.rows[5];
    eprintln!("{:?}", report.rows);
    // Labels are spread over ±1 (normalised): predicting a constant gives MSE ≈ 1/3.
    assert!(
        last.train_loss < 0.5 * first.train_loss,
        "{first:?} → {last:?}"
    );
    assert!(
        report.best_val_rmse_deg < 15.0,
        "{}",
        report.best_val_rmse_deg
    );
    assert!(report.rows.iter().all(|r| r.samples_per_s > 0.0));
    let best = report
        .rows
        .iter()
        .map(|r| r.val_loss)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(report.rows[report.best_epoch - 1].val_loss, best);

    // CSV.
    let csv = dir.join("curve.csv");
    write_csv(&csv, &report.rows).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with(EpochRow::CSV_HEADER));
    assert_eq!(text.lines().count(), 7);

    // Export: the kept (best) weights load in YawNet and reach the reported
    // accuracy scale on the data.
    let path = dir.join("yaw_cnn.safetensors");
    let info = report.training_info(&cfg, None);
    save_weights(
        &report.varmap,
        &path,
        &Manifest::new(cfg.normalisation, info),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(&path).unwrap().permissions().mode();
    assert_eq!(mode & 0o044, 0o044, "weights readable by all: {mode:o}");
    let mut net = YawNet::load(&path).unwrap();
    let mut sse = 0.0;
    for (img, label) in data.iter().take(64) {
        let arr: &[f32; IMAGE_LEN] = img.as_slice().try_into().unwrap();
        sse += f64::from(net.infer(arr) - label).powi(2);
    }
    let rmse_deg = (sse / 64.0).sqrt().to_degrees();
    assert!(
        rmse_deg < 1.5 * report.best_val_rmse_deg + 1.0,
        "{rmse_deg} vs {}",
        report.best_val_rmse_deg
    );
    assert_eq!(net.normalisation(), &Normalisation::default());
}

#[test]
fn trains_on_raster_images_of_synthetic_tunnels() {
    // The real input: loss goes down (slowly — the yaw cue is subtle; the
    // paper trained 400 epochs on 120k samples).
    let data = samples(160);
    let lit = data
        .iter()
        .map(|(img, _)| img[..4800].iter().filter(|&&v| v != 0.0).count())
        .min()
        .unwrap();
    assert!(lit > 30, "{lit}");
    let mut cfg = TrainConfig {
        epochs: 3,
        batch_size: 16,
        patience: 10,
        seed: 5,
        ..Default::default()
    };
    cfg.optimizer.lr = 3e-3;
    let report = train(&cfg, data.as_slice(), &mut |_| {}).unwrap();
    assert!(
        report
            .rows
            .iter()
            .all(|r| r.train_loss.is_finite() && r.val_loss.is_finite())
    );
    assert!(
        report.rows[2].train_loss < report.rows[0].train_loss,
        "{:?}",
        report.rows
    );
}

#[test]
fn early_stopping_and_bad_settings() {
    let data = samples(40);
    let mut cfg = TrainConfig {
        epochs: 20,
        batch_size: 8,
        patience: 2,
        seed: 1,
        ..Default::default()
    };
    // With a learning rate too small to move an f32 weight the validation
    // loss never improves after epoch 1: training stops after `patience` more.
    cfg.optimizer.lr = 1e-30;
    let report = train(&cfg, data.as_slice(), &mut |_| {}).unwrap();
    assert!(report.stopped_early, "{:?}", report.rows);
    assert_eq!((report.best_epoch, report.rows.len()), (1, 3));
    let one = &data[..1];
    assert!(matches!(
        train(&cfg, one, &mut |_| {}),
        Err(TrainError::TooFewSamples(1))
    ));
    let zero_batch = TrainConfig {
        batch_size: 0,
        ..Default::default()
    };
    assert!(matches!(
        train(&zero_batch, data.as_slice(), &mut |_| {}),
        Err(TrainError::Config(_))
    ));
    for lr in [f64::NAN, f64::INFINITY, -1e-3, 0.0, 2.0] {
        let mut bad = cfg.clone();
        bad.optimizer.lr = lr;
        let e = train(&bad, data.as_slice(), &mut |_| {}).err();
        assert!(
            matches!(&e, Some(TrainError::Config(m)) if m.contains("--lr")),
            "lr {lr}: {e:?}"
        );
    }
}

#[test]
fn a_loss_that_is_not_finite_from_the_first_epoch_writes_nothing() {
    // One NaN label makes every epoch's loss NaN: nothing to keep.
    let mut data = samples(40);
    data[0].1 = f32::NAN;
    let cfg = TrainConfig {
        epochs: 3,
        batch_size: 8,
        seed: 1,
        ..Default::default()
    };
    let e = train(&cfg, data.as_slice(), &mut |_| {}).err();
    assert!(matches!(e, Some(TrainError::Diverged(1))), "{e:?}");
}

/// Mirroring a raster image equals the raster of the mirrored pose
/// (−ψd, −roll, −lateral offset): the augmentation is valid.
#[test]
fn mirrored_image_is_the_mirrored_pose() {
    use tunnel_training::train::mirror_image;
    let raster_of = |yaw: f64, roll: f64, oy: f64| {
        let pitch = 0.12;
        let t = SyntheticTunnel::horseshoe(2.5, 1.4)
            .with_offset(oy, 0.2)
            .with_attitude(yaw, roll, pitch);
        let scan = t.scan();
        let mut cloud = PointCloud::new();
        Fusion::new(&scan)
            .step(&scan, roll as f32, pitch as f32, &mut cloud)
            .unwrap();
        let mut img = [0.0f32; IMAGE_LEN];
        raster(cloud.points(), roll as f32, pitch as f32, &mut img);
        img
    };
    let mut a = raster_of(0.35, 0.2, 0.6);
    let b = raster_of(-0.35, -0.2, -0.6);
    mirror_image(&mut a);
    let lit = b[..4800].iter().filter(|&&v| v != 0.0).count();
    let differ = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| (*x - *y).abs() > 1e-5)
        .count();
    assert!(lit > 100, "{lit}");
    // Pixel-boundary ties may round differently; almost all must agree.
    assert!(differ * 20 < lit, "{differ} of {lit} lit pixels differ");
    // Mirroring twice is the identity.
    let mut c = a;
    mirror_image(&mut c);
    mirror_image(&mut c);
    assert_eq!(c, a);
}

/// `init_weights` continues a run: with a zero learning rate the first
/// epoch validates exactly the saved weights; the manifest says where they
/// came from; a missing file or another normalisation is a clear error.
#[test]
fn continues_from_saved_weights() {
    let data = samples(48);
    let dir = temp_dir("train-continue");
    let mut cfg = TrainConfig {
        epochs: 2,
        batch_size: 8,
        patience: 10,
        seed: 2,
        lr_decay: 0.5,
        ..Default::default()
    };
    cfg.optimizer.lr = 3e-3;
    let first = train(&cfg, data.as_slice(), &mut |_| {}).unwrap();
    let path = dir.join("first.safetensors");
    let info = first.training_info(&cfg, None);
    save_weights(
        &first.varmap,
        &path,
        &Manifest::new(cfg.normalisation, info),
    )
    .unwrap();

    let mut cont = TrainConfig {
        epochs: 1,
        init_weights: Some(path.clone()),
        ..cfg.clone()
    };
    cont.optimizer.lr = 1e-30; // too small to move an f32 weight: the weights as saved
    let again = train(&cont, data.as_slice(), &mut |_| {}).unwrap();
    let kept = first.rows[first.best_epoch - 1].val_loss;
    assert!(
        (again.rows[0].val_loss - kept).abs() <= 1e-6 * kept.max(1e-9),
        "{} vs {kept}",
        again.rows[0].val_loss
    );
    let method = again.training_info(&cont, None).method;
    assert!(
        method.contains("continued from") && method.contains("first.safetensors"),
        "{method}"
    );
    assert!(method.contains("×0.5 per epoch"), "{method}");

    let missing = TrainConfig {
        init_weights: Some(dir.join("nope.safetensors")),
        ..cont.clone()
    };
    let err = train(&missing, data.as_slice(), &mut |_| {}).err().unwrap();
    assert!(matches!(err, TrainError::InitWeights(_)), "{err}");
    assert!(err.to_string().contains("nope"), "{err}");

    let mut other = cont.clone();
    other.normalisation.output_scale_rad *= 2.0;
    assert!(matches!(
        train(&other, data.as_slice(), &mut |_| {}),
        Err(TrainError::InitNormalisation(_))
    ));
    let bad_decay = TrainConfig {
        lr_decay: 0.0,
        ..cfg
    };
    assert!(matches!(
        train(&bad_decay, data.as_slice(), &mut |_| {}),
        Err(TrainError::Config(_))
    ));
}
