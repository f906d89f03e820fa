//! The training loop: seeded 90/10 split, MSE on the normalised label
//! (ψd / `output_scale_rad`), RMSProp, early stopping on validation loss, one
//! [`EpochRow`] per epoch (CSV) and a progress callback.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use candle_core::{Tensor, Var};
use candle_nn::{Optimizer, VarMap};
use rand::Rng;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use tunnel_tasks::raster::{IMAGE_CHANNELS, IMAGE_HEIGHT, IMAGE_LEN, IMAGE_WIDTH};

use crate::dataset::{DatasetError, YawSamples};
use crate::init::init_varmap;
use crate::net::{ReferenceCnn, YawCnn, batch_chwn, batch_nchw};
use crate::rmsprop::{RmsProp, RmsPropConfig};
use tunnel_models::arch::Normalisation;
use tunnel_models::weights::TrainingInfo;

/// Makes glibc keep freed memory instead of returning it to the kernel
/// (mmap threshold 32 MB, no trimming). Training allocates and frees tens of
/// MB of tensors per step; without this, page faults on fresh pages take
/// about 40 % of the step time here. Process-wide; called by [`train`].
pub fn tune_allocator_for_training() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator parameters; it is thread-safe.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}

/// Which candle model to train (same variables, same result up to rounding).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// [`YawCnn`]: fused candle ops — sparse conv1, im2col gather + matmul (fast).
    Gather,
    /// [`ReferenceCnn`]: candle's built-in conv2d (slow, the reference).
    Conv2d,
}

/// Training settings.
#[derive(Clone, Debug)]
pub struct TrainConfig {
    /// Maximum number of epochs.
    pub epochs: usize,
    /// Samples per optimizer step.
    pub batch_size: usize,
    /// RMSProp settings.
    pub optimizer: RmsPropConfig,
    /// Stop after this many epochs without a better validation loss.
    pub patience: usize,
    /// Seed of the weight init, the split and the shuffling.
    pub seed: u64,
    /// Fraction of samples held out for validation (the paper: 0.1).
    pub val_fraction: f64,
    /// Input/output scaling.
    pub normalisation: Normalisation,
    /// Model to train.
    pub backend: Backend,
    /// Left–right mirror each training sample with probability ½ (see [`mirror_image`]).
    pub mirror: bool,
    /// Learning-rate factor applied after every epoch (1 = constant rate).
    pub lr_decay: f64,
    /// Start from these weights (safetensors + manifest) instead of a seeded
    /// init, to continue a training run; their normalisation must be
    /// `normalisation`. Use the same dataset and `seed` as the run that made
    /// them, so the validation split stays held out.
    pub init_weights: Option<std::path::PathBuf>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            epochs: 30,
            batch_size: 64,
            optimizer: RmsPropConfig::default(),
            patience: 5,
            seed: 1,
            val_fraction: 0.1,
            normalisation: Normalisation::default(),
            backend: Backend::Gather,
            mirror: true,
            lr_decay: 1.0,
            init_weights: None,
        }
    }
}

/// One epoch's figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpochRow {
    /// Epoch number, from 1.
    pub epoch: usize,
    /// Mean training MSE (normalised units) over the epoch.
    pub train_loss: f64,
    /// Validation MSE (normalised units).
    pub val_loss: f64,
    /// Validation RMSE of ψd, degrees.
    pub val_rmse_deg: f64,
    /// Training throughput of the epoch, samples per second.
    pub samples_per_s: f64,
}

impl EpochRow {
    /// CSV header matching [`EpochRow::csv_line`].
    pub const CSV_HEADER: &'static str = "epoch,train_loss,val_loss,val_rmse_deg,samples_per_s";

    /// The row as CSV (no newline).
    pub fn csv_line(&self) -> String {
        format!(
            "{},{:.6e},{:.6e},{:.4},{:.1}",
            self.epoch, self.train_loss, self.val_loss, self.val_rmse_deg, self.samples_per_s
        )
    }
}

/// Writes rows as CSV with header.
pub fn write_csv(path: &Path, rows: &[EpochRow]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "{}", EpochRow::CSV_HEADER)?;
    for r in rows {
        writeln!(f, "{}", r.csv_line())?;
    }
    f.flush()
}

/// What the progress callback is told.
#[derive(Clone, Copy, Debug)]
pub enum TrainEvent<'a> {
    /// A training step finished: `done` of `total` batches of `epoch`.
    Batch {
        /// Epoch number, from 1.
        epoch: usize,
        /// Batches done in this epoch.
        done: usize,
        /// Batches per epoch.
        total: usize,
        /// Loss of this batch.
        loss: f64,
    },
    /// An epoch finished and was validated.
    Epoch(&'a EpochRow),
}

/// The result of [`train`].
pub struct TrainReport {
    /// The best weights (lowest validation loss).
    pub varmap: VarMap,
    /// One row per epoch run.
    pub rows: Vec<EpochRow>,
    /// Epoch (from 1) of the kept weights.
    pub best_epoch: usize,
    /// Validation RMSE at that epoch, degrees.
    pub best_val_rmse_deg: f64,
    /// `true` when patience ran out, or the loss stopped being finite,
    /// before `epochs`.
    pub stopped_early: bool,
    /// The epoch whose loss was NaN or infinite (training diverged), which
    /// ended the run; the kept weights are from an earlier, finite epoch.
    pub diverged_at: Option<usize>,
    /// Training / validation sample counts.
    pub train_len: usize,
    /// Validation sample count.
    pub val_len: usize,
    /// Where the initial weights came from (file and its manifest's
    /// method), when the run continued one.
    pub init_note: Option<String>,
}

impl TrainReport {
    /// The manifest's training section for these weights.
    pub fn training_info(&self, cfg: &TrainConfig, dataset_seed: Option<u64>) -> TrainingInfo {
        TrainingInfo {
            dataset_seed,
            dataset_samples: (self.train_len + self.val_len) as u64,
            train_samples: self.train_len as u64,
            val_samples: self.val_len as u64,
            init_seed: cfg.seed,
            epochs_run: self.rows.len() as u32,
            best_epoch: self.best_epoch as u32,
            val_rmse_deg: Some(self.best_val_rmse_deg as f32),
            method: format!(
                "candle {:?} backend, MSE, RMSProp lr={} (×{} per epoch) alpha={} eps={}, batch {}, patience {}, mirror {}{}",
                cfg.backend,
                cfg.optimizer.lr,
                cfg.lr_decay,
                cfg.optimizer.alpha,
                cfg.optimizer.eps,
                cfg.batch_size,
                cfg.patience,
                cfg.mirror,
                self.init_note
                    .as_deref()
                    .map(|n| format!(", continued from {n}"))
                    .unwrap_or_default()
            ),
        }
    }
}

/// Errors of [`train`].
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// A candle operation failed.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
    /// The dataset could not be read.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// Too few samples for a training and a validation set.
    #[error("need at least 2 samples with one for validation, got {0}")]
    TooFewSamples(usize),
    /// A setting is out of range.
    #[error("bad training setting: {0}")]
    Config(&'static str),
    /// The initial weights could not be loaded.
    #[error(transparent)]
    InitWeights(Box<tunnel_models::weights::WeightsError>),
    /// The initial weights were trained with another normalisation.
    #[error("initial weights {0} were trained with another normalisation")]
    InitNormalisation(std::path::PathBuf),
    /// The loss was not finite from the first epoch on: no weights to keep.
    #[error(
        "training diverged: the loss of epoch {0} is not finite and no earlier epoch is (lower --lr, or look for NaN labels); nothing written"
    )]
    Diverged(usize),
}

enum Model {
    Gather(YawCnn),
    Conv2d(ReferenceCnn),
}

impl Model {
    fn forward(&self, images: &[&[f32]], norm: &Normalisation) -> candle_core::Result<Tensor> {
        match self {
            Model::Gather(m) => m.forward(&batch_chwn(images, norm)?),
            Model::Conv2d(m) => m.forward(&batch_nchw(images, norm)?),
        }
    }
}

/// Mirrors a raster image left–right in place (y → −y, so column c → 79 − c,
/// and roll → −roll, so a lit pixel's channel 2 value v → 1 − v, which is
/// exact for `tunnel_tasks::raster::encode_angle`); the mirrored sample's
/// label is −ψd. The LiDAR mounts are symmetric about the body x–z plane, so
/// this is a valid augmentation (issue 4).
pub fn mirror_image(image: &mut [f32]) {
    let plane = IMAGE_HEIGHT * IMAGE_WIDTH;
    for c in 0..IMAGE_CHANNELS {
        for row in image[c * plane..(c + 1) * plane].chunks_exact_mut(IMAGE_WIDTH) {
            row.reverse();
        }
    }
    for v in image[2 * plane..3 * plane]
        .iter_mut()
        .filter(|v| **v != 0.0)
    {
        *v = 1.0 - *v;
    }
}

/// Loads the images and normalised labels of `idx` into `buf`.
fn load_batch(
    data: &(impl YawSamples + ?Sized),
    idx: &[usize],
    buf: &mut [Vec<f32>],
    norm: &Normalisation,
) -> Result<Vec<f32>, DatasetError> {
    let mut labels = Vec::with_capacity(idx.len());
    for (&i, img) in idx.iter().zip(buf.iter_mut()) {
        labels.push(data.sample_into(i, img)? / norm.output_scale_rad);
    }
    Ok(labels)
}

/// Mean squared error of `model` on `idx` (normalised units).
fn evaluate(
    model: &Model,
    data: &(impl YawSamples + ?Sized),
    idx: &[usize],
    batch: usize,
    buf: &mut [Vec<f32>],
    norm: &Normalisation,
) -> Result<f64, TrainError> {
    let mut sse = 0.0;
    for chunk in idx.chunks(batch) {
        let labels = load_batch(data, chunk, buf, norm)?;
        let imgs: Vec<&[f32]> = buf[..chunk.len()].iter().map(|v| v.as_slice()).collect();
        let out: Vec<f32> = model.forward(&imgs, norm)?.to_vec1()?;
        sse += out
            .iter()
            .zip(&labels)
            .map(|(o, l)| ((o - l) as f64).powi(2))
            .sum::<f64>();
    }
    Ok(sse / idx.len().max(1) as f64)
}

/// One optimizer step on a batch; returns the batch loss.
pub fn train_step(
    model_forward: impl FnOnce() -> candle_core::Result<Tensor>,
    labels: &Tensor,
    opt: &mut RmsProp,
) -> candle_core::Result<f64> {
    let loss = candle_nn::loss::mse(&model_forward()?, labels)?;
    opt.backward_step(&loss)?;
    loss.to_scalar::<f32>().map(f64::from)
}

/// Trains a freshly initialised network (seed `cfg.seed`) on `data`.
pub fn train(
    cfg: &TrainConfig,
    data: &(impl YawSamples + ?Sized),
    progress: &mut dyn FnMut(TrainEvent),
) -> Result<TrainReport, TrainError> {
    tune_allocator_for_training();
    if cfg.batch_size == 0 {
        return Err(TrainError::Config("batch_size (--batch) must be > 0"));
    }
    if !(cfg.val_fraction > 0.0 && cfg.val_fraction < 1.0) {
        return Err(TrainError::Config("val_fraction must be in (0, 1)"));
    }
    if !(cfg.lr_decay > 0.0 && cfg.lr_decay <= 1.0) {
        return Err(TrainError::Config(
            "lr_decay (--lr-decay) must be in (0, 1]",
        ));
    }
    if !(cfg.optimizer.lr > 0.0 && cfg.optimizer.lr <= 1.0) {
        return Err(TrainError::Config(
            "the learning rate (--lr) must be in (0, 1]",
        ));
    }
    let n = data.len();
    let val_len = ((n as f64 * cfg.val_fraction).round() as usize).max(1);
    if n < 2 || val_len >= n {
        return Err(TrainError::TooFewSamples(n));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut rng);
    let (val_idx, train_idx) = order.split_at(val_len);
    let (val_idx, mut train_idx) = (val_idx.to_vec(), train_idx.to_vec());

    let (vm, init_note) = match &cfg.init_weights {
        None => (init_varmap(cfg.seed)?, None),
        Some(path) => {
            let boxed = |e| TrainError::InitWeights(Box::new(e));
            let loaded = tunnel_models::weights::load_weights(path).map_err(boxed)?;
            if loaded.manifest.normalisation != cfg.normalisation {
                return Err(TrainError::InitNormalisation(path.clone()));
            }
            let note = format!(
                "{} ({}; {} epochs)",
                path.display(),
                loaded.manifest.training.method,
                loaded.manifest.training.epochs_run
            );
            (crate::save::to_varmap(&loaded)?, Some(note))
        }
    };
    let model = match cfg.backend {
        Backend::Gather => Model::Gather(YawCnn::new(&vm)?),
        Backend::Conv2d => Model::Conv2d(ReferenceCnn::new(&vm)?),
    };
    let vars: Vec<Var> = vm.all_vars();
    let mut opt = RmsProp::new(vars.clone(), cfg.optimizer)?;
    let norm = cfg.normalisation;
    let mut buf: Vec<Vec<f32>> = (0..cfg.batch_size).map(|_| vec![0f32; IMAGE_LEN]).collect();

    let mut rows = Vec::new();
    let mut best: Option<(f64, usize, Vec<Tensor>)> = None;
    let mut since_best = 0;
    let mut diverged_at = None;
    let total = train_idx.len().div_ceil(cfg.batch_size);
    for epoch in 1..=cfg.epochs {
        train_idx.shuffle(&mut rng);
        let t0 = Instant::now();
        let mut loss_sum = 0.0;
        for (done, chunk) in train_idx.chunks(cfg.batch_size).enumerate() {
            let mut labels = load_batch(data, chunk, &mut buf, &norm)?;
            if cfg.mirror {
                for (img, label) in buf.iter_mut().zip(labels.iter_mut()) {
                    if rng.random::<bool>() {
                        mirror_image(img);
                        *label = -*label;
                    }
                }
            }
            let labels = Tensor::from_vec(labels, chunk.len(), &candle_core::Device::Cpu)?;
            let imgs: Vec<&[f32]> = buf[..chunk.len()].iter().map(|v| v.as_slice()).collect();
            let loss = train_step(|| model.forward(&imgs, &norm), &labels, &mut opt)?;
            loss_sum += loss * chunk.len() as f64;
            progress(TrainEvent::Batch {
                epoch,
                done: done + 1,
                total,
                loss,
            });
        }
        let secs = t0.elapsed().as_secs_f64();
        let val_loss = evaluate(&model, data, &val_idx, cfg.batch_size, &mut buf, &norm)?;
        let row = EpochRow {
            epoch,
            train_loss: loss_sum / train_idx.len() as f64,
            val_loss,
            val_rmse_deg: val_loss.sqrt() * f64::from(norm.output_scale_rad).to_degrees(),
            samples_per_s: train_idx.len() as f64 / secs.max(1e-9),
        };
        progress(TrainEvent::Epoch(&row));
        let finite = row.train_loss.is_finite() && val_loss.is_finite();
        rows.push(row);
        if !finite {
            diverged_at = Some(epoch);
            break;
        }
        opt.set_learning_rate(opt.learning_rate() * cfg.lr_decay);
        if best.as_ref().is_none_or(|(b, _, _)| val_loss < *b) {
            let snapshot = vars
                .iter()
                .map(|v| v.as_tensor().copy())
                .collect::<candle_core::Result<_>>()?;
            best = Some((val_loss, epoch, snapshot));
            since_best = 0;
        } else {
            since_best += 1;
            if since_best >= cfg.patience {
                break;
            }
        }
    }
    let stopped_early = rows.len() < cfg.epochs;
    let (best_val, best_epoch) = match best {
        Some((loss, epoch, snapshot)) => {
            for (v, t) in vars.iter().zip(&snapshot) {
                v.set(t)?;
            }
            (loss, epoch)
        }
        None => {
            return Err(diverged_at.map_or(
                TrainError::Config("epochs (--epochs) must be > 0"),
                TrainError::Diverged,
            ));
        }
    };
    Ok(TrainReport {
        varmap: vm,
        rows,
        best_epoch,
        best_val_rmse_deg: best_val.sqrt() * f64::from(norm.output_scale_rad).to_degrees(),
        stopped_early,
        diverged_at,
        train_len: train_idx.len(),
        val_len,
        init_note,
    })
}
