//! Yaw estimation for the tunnel executive (paper: "Proposal Details",
//! "Training of the Network"): the CNN that reads the 3×60×80 raster image
//! and outputs ψd, its training in candle, its weights on disk, an
//! allocation-free forward pass for the frame path, and a geometric estimator
//! as cross-check and fallback.
//!
//! - [`arch`]: layer sizes, variable names, [`arch::ARCH_VERSION`], normalisation.
//! - [`net`]: the candle models (the fast training model of fused custom ops
//!   — sparse conv1, im2col convolutions with their pooling — and the
//!   built-in-conv2d reference).
//! - [`init`], [`rmsprop`], [`train`]: seeded init, RMSProp, the training loop.
//! - [`dataset`]: the sparse on-disk training-set format.
//! - [`weights`]: safetensors + JSON manifest, checked loading.
//! - [`infer`]: [`YawNet`], allocation-free inference.
//! - [`geometric`]: [`GeometricYaw`], the geometric ψd estimator.

pub mod arch;
pub mod dataset;
pub mod geometric;
pub mod infer;
pub mod init;
pub mod net;
pub mod rmsprop;
#[doc(hidden)]
pub mod testutil;
pub mod train;
pub mod weights;

pub use geometric::{GeometricYaw, YawEstimate};
pub use infer::YawNet;
