//! Yaw estimation on the flight path (paper: "Proposal Details"): the CNN
//! that reads the 3×60×80 raster image and outputs ψd, as an allocation-free
//! forward pass over weights read from disk, and a geometric estimator as
//! cross-check and fallback. No training stack is linked: the candle models,
//! their training and the dataset format are the `tunnel-training` crate.
//!
//! - [`arch`]: layer sizes, variable names, [`arch::ARCH_VERSION`], normalisation.
//! - [`weights`]: safetensors + JSON manifest, checked loading.
//! - [`calibration`]: the monotone odd map from the raw output to ψd.
//! - [`infer`]: [`YawNet`], allocation-free inference.
//! - [`shipped`]: where the shipped weights are installed.
//! - [`kernels`]: its inner loops per [`CodePath`] (portable, AVX2 + FMA, NEON).
//! - [`geometric`]: [`GeometricYaw`], the geometric ψd estimator.
//!
//! ```
//! use tunnel_models::YawNet;
//! use tunnel_tasks::raster::{IMAGE_LEN, Image};
//!
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/weights/yaw_cnn.safetensors");
//! let mut net = YawNet::load(path)?;
//! let image: Box<Image> = Box::new([0.0; IMAGE_LEN]);
//! let psi_d_rad = net.infer(&image);
//! assert!(psi_d_rad.is_finite());
//! # Ok::<(), tunnel_models::weights::WeightsError>(())
//! ```

#![warn(missing_docs)]

pub mod arch;
pub mod calibration;
pub mod geometric;
pub mod infer;
pub mod kernels;
pub mod shipped;
#[doc(hidden)]
pub mod testutil;
pub mod weights;

pub use geometric::{GeometricYaw, YawEstimate};
pub use infer::YawNet;
pub use kernels::CodePath;
