//! Training of the yaw CNN (paper: "Training of the Network"): the candle
//! models and their fused ops, seeded init, RMSProp, the training loop, the
//! on-disk dataset format, weight saving, the training set made in the
//! simulator, and the evaluation of the estimators along a tunnel. The flight
//! path (architecture, allocation-free inference, geometric estimator,
//! weights loader) is `tunnel_models`, which has no candle in it.
//!
//! - [`net`]: the candle models (the fast training model of fused custom ops
//!   — sparse conv1, im2col convolutions with their pooling — and the
//!   built-in-conv2d reference).
//! - [`init`], [`rmsprop`], [`train`]: seeded init, RMSProp, the training
//!   loop; [`curves`]: its loss chart.
//! - [`dataset`]: the sparse on-disk training-set format.
//! - [`save`]: weights from a `VarMap` to disk and back.
//! - [`yaw_samples`], [`generate`]: labelled images made in the simulator,
//!   and a dataset of them.
//! - [`eval_yaw`]: CNN and geometric estimator against the truth along a
//!   tunnel, with its chart.
//! - [`calibrate_yaw`]: the CNN's output calibration, fitted on poses of the
//!   training generator.
//!
//! ```no_run
//! use tunnel_training::dataset::SparseDataset;
//! use tunnel_training::train::{TrainConfig, train};
//!
//! let data = SparseDataset::open_dir("ds")?;
//! let cfg = TrainConfig::default();
//! let report = train(&cfg, &data, &mut |_| {})?;
//! println!("kept epoch {}", report.best_epoch);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

pub mod calibrate_yaw;
pub mod curves;
pub mod dataset;
pub mod eval_yaw;
pub mod generate;
pub mod init;
pub mod net;
pub mod network_samples;
pub mod rmsprop;
pub mod save;
pub mod train;
pub mod yaw_samples;
