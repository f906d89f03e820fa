//! `tunnel train`: train the yaw CNN on dataset folders written by
//! `tunnel dataset` and save the weights (safetensors + JSON manifest), the
//! per-epoch curves (CSV) and a plot of them (SVG).
//!
//! ```text
//! tunnel train --data ds/ --epochs 30 --out models/weights/yaw_cnn.safetensors
//! tunnel train --data ds/ --data networks/ --epochs 30 --out w.safetensors   # both sets
//! ```

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use tunnel_models::weights::Manifest;
use tunnel_training::curves::plot_curves;
use tunnel_training::dataset::{SparseDataset, YawSamples};
use tunnel_training::generate::DatasetInfo;
use tunnel_training::save::save_weights;
use tunnel_training::train::{Backend, TrainConfig, TrainEvent, train, write_csv};

/// Model implementation of `--backend`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendArg {
    /// fused candle ops: sparse conv1, im2col gather + matmul (fast).
    Gather,
    /// candle's built-in conv2d (the slow reference).
    Conv2d,
}

/// Arguments of `tunnel train`.
#[derive(Debug, Clone, clap::Args)]
pub struct TrainArgs {
    /// Dataset folder (`*.tyaw` files); repeat it to train on several as one set.
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Maximum number of epochs.
    #[arg(long, default_value_t = 30)]
    pub epochs: usize,
    /// Output weights file (`.safetensors`; the manifest goes beside it as `.json`).
    #[arg(long)]
    pub out: PathBuf,
    /// Samples per optimizer step.
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// RMSProp learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Epochs without a better validation loss before stopping.
    #[arg(long, default_value_t = 5)]
    pub patience: usize,
    /// Seed of the weight init, the 90/10 split and the shuffling.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Seed the dataset was generated with, recorded in the manifest (default:
    /// the seed in the datasets' `dataset.json`, when they agree).
    #[arg(long)]
    pub dataset_seed: Option<u64>,
    /// Training curves CSV (default: beside `--out`, `.csv`).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Training curves plot SVG (default: beside `--out`, `.svg`).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Model implementation.
    #[arg(long, value_enum, default_value_t = BackendArg::Gather)]
    pub backend: BackendArg,
    /// Do not mirror training samples left–right (augmentation, on by default).
    #[arg(long)]
    pub no_mirror: bool,
    /// Multiply the learning rate by this after every epoch (1 = constant).
    #[arg(long, default_value_t = 1.0)]
    pub lr_decay: f64,
    /// Continue from these weights instead of a seeded init (same --data and
    /// --seed as the run that made them, so validation stays held out).
    #[arg(long)]
    pub init: Option<PathBuf>,
}

/// Checks the outputs before any training: the weights file is a
/// `.safetensors` (its manifest is written beside it as `.json`, so any other
/// name would be overwritten by it), in a folder that exists, and no output
/// is a folder.
fn check_outputs(args: &TrainArgs) -> Result<()> {
    if args.out.extension().is_none_or(|e| e != "safetensors") {
        bail!(
            "--out {}: the weights file must end in .safetensors (its manifest is written beside it as .json)",
            args.out.display()
        );
    }
    super::outputs::check_files(&[
        ("--out", Some(args.out.as_path())),
        ("--csv", args.csv.as_deref()),
        ("--plot", args.plot.as_deref()),
    ])
}

/// Runs `tunnel train`.
pub fn run(args: &TrainArgs) -> Result<()> {
    if args.epochs == 0 {
        bail!("--epochs must be at least 1");
    }
    check_outputs(args)?;
    let dirs: Vec<&Path> = args.data.iter().map(PathBuf::as_path).collect();
    let ds = SparseDataset::open_dirs(&dirs)
        .with_context(|| format!("reading dataset {}", data_list(&args.data)))?;
    let infos = dirs
        .iter()
        .map(|d| DatasetInfo::read(d))
        .collect::<Result<Vec<_>, _>>()?;
    let dataset_seed = dataset_seed(args.dataset_seed, &dirs, &infos)?;
    let mut cfg = TrainConfig {
        epochs: args.epochs,
        batch_size: args.batch,
        patience: args.patience,
        seed: args.seed,
        backend: match args.backend {
            BackendArg::Gather => Backend::Gather,
            BackendArg::Conv2d => Backend::Conv2d,
        },
        mirror: !args.no_mirror,
        lr_decay: args.lr_decay,
        init_weights: args.init.clone(),
        ..Default::default()
    };
    cfg.optimizer.lr = args.lr;
    eprintln!(
        "{} samples ({:.0} MB) from {}",
        ds.len(),
        ds.byte_len() as f64 / 1e6,
        data_list(&args.data)
    );
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("epoch {prefix} [{bar:40}] {pos}/{len} {msg} ({eta})")
            .context("progress template")?
            .progress_chars("=> "),
    );
    let report = train(&cfg, &ds, &mut |ev| match ev {
        TrainEvent::Batch {
            epoch,
            done,
            total,
            loss,
        } => {
            if done == 1 {
                bar.reset();
                bar.set_length(total as u64);
                bar.set_prefix(format!("{epoch}/{}", cfg.epochs));
            }
            bar.set_position(done as u64);
            if done % 20 == 0 {
                bar.set_message(format!("loss {loss:.4}"));
            }
        }
        // `suspend`, not `println`: the epoch lines must reach stderr also
        // when it is not a terminal (the bar is hidden then).
        TrainEvent::Epoch(row) => bar.suspend(|| {
            eprintln!(
                "epoch {:>3}: train {:.5}  val {:.5}  val RMSE {:.2}°  {:.0} samples/s",
                row.epoch, row.train_loss, row.val_loss, row.val_rmse_deg, row.samples_per_s
            )
        }),
    })?;
    bar.finish_and_clear();

    let mut info = report.training_info(&cfg, dataset_seed);
    info.method
        .push_str(&format!("; data {}", data_note(&dirs, &infos)));
    save_weights(
        &report.varmap,
        &args.out,
        &Manifest::new(cfg.normalisation, info),
    )
    .with_context(|| format!("saving {}", args.out.display()))?;
    let csv = args
        .csv
        .clone()
        .unwrap_or_else(|| args.out.with_extension("csv"));
    write_csv(&csv, &report.rows).with_context(|| format!("writing {}", csv.display()))?;
    let svg = args
        .plot
        .clone()
        .unwrap_or_else(|| args.out.with_extension("svg"));
    plot_curves(&svg, &report.rows).with_context(|| format!("writing {}", svg.display()))?;
    eprintln!(
        "kept epoch {} of {} (val RMSE {:.2}°{}); wrote {}, {}, {}",
        report.best_epoch,
        report.rows.len(),
        report.best_val_rmse_deg,
        match (report.diverged_at, report.stopped_early) {
            (Some(e), _) => format!(", stopped: the loss of epoch {e} is not finite"),
            (None, true) => ", stopped early".into(),
            (None, false) => String::new(),
        },
        args.out.display(),
        csv.display(),
        svg.display()
    );
    Ok(())
}

/// The folders of `--data`, comma-separated.
fn data_list(dirs: &[PathBuf]) -> String {
    let names: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
    names.join(", ")
}

/// The seed the manifest records: `--dataset-seed`, checked against every folder's
/// `dataset.json`, or the seed they all share.
fn dataset_seed(
    given: Option<u64>,
    dirs: &[&Path],
    infos: &[Option<DatasetInfo>],
) -> Result<Option<u64>> {
    for (dir, info) in dirs.iter().zip(infos) {
        if let (Some(given), Some(info)) = (given, info)
            && given != info.seed
        {
            bail!(
                "--dataset-seed {given} contradicts {}: made with seed {}",
                DatasetInfo::path(dir).display(),
                info.seed
            );
        }
    }
    let seeds: Vec<u64> = infos.iter().flatten().map(|i| i.seed).collect();
    let shared = seeds.first().filter(|s| seeds.iter().all(|x| x == *s));
    Ok(given.or(shared.copied()))
}

/// What each folder is, for the manifest's method: `dir (kind, seed S, N samples)`.
fn data_note(dirs: &[&Path], infos: &[Option<DatasetInfo>]) -> String {
    let notes: Vec<String> = dirs
        .iter()
        .zip(infos)
        .map(|(d, info)| match info {
            Some(i) => format!(
                "{} ({}, seed {}, {} samples)",
                d.display(),
                i.kind.name(),
                i.seed,
                i.samples
            ),
            None => format!("{} (no dataset.json)", d.display()),
        })
        .collect();
    notes.join(", ")
}
