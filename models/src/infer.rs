//! [`YawNet`]: the allocation-free forward pass for the 60 Hz frame path.
//!
//! Same network and weights as the candle models of the training crate, computed
//! channels-last over buffers allocated once in [`YawNet::new`]:
//! - conv1 exploits the sparse input: output pixels start at the bias and each
//!   lit input pixel scatters its 3 channels into its 3×3 neighbourhood;
//! - conv2–conv4 are direct convolutions over zero-bordered channels-last grids:
//!   register tiles of 5 pixels × 16 output channels accumulate the 9·CIN
//!   taps with (fused, on AVX2 and NEON) multiply-adds (no im2col matrix, a working set that stays
//!   in cache even when the frame loop leaves the core idle between frames);
//! - ReLU and the 2×2 max-pool are fused and write straight into the next
//!   layer's zero-bordered input;
//! - only what the lit pixels can reach is computed: `new` runs the network
//!   once densely on the empty image and keeps every layer's input and
//!   output; per image, a mask of the pixels whose receptive field holds a lit
//!   pixel is propagated through the layers (3×3 dilation per convolution,
//!   any-of-four per pool) and only the register tiles holding a marked pixel
//!   are computed; every other value is the empty image's, which is bit for
//!   bit what the dense computation gives it (borders included).
//!   [`YawNet::infer_dense`] computes everything: the worst case, and the
//!   reference the tests hold the partial computation to.
//!
//! The input scale of the manifest is folded into conv1's weights and the
//! output is returned in radians, through the manifest's output calibration
//! ([`crate::calibration`]; [`YawNet::infer_raw`] skips it). The inner loops (a register tile, a pooled
//! pixel, a lit pixel's scatter) are those of the [`CodePath`] in use
//! ([`crate::kernels`]): portable, AVX2 + FMA, or NEON.

mod layers;

use layers::{ConvLayer, Dense, dilate_mask, pool_mask, relu_pool_conv1, relu_pool_planes};
use std::path::Path;

use tunnel_tasks::raster::{IMAGE_HEIGHT, IMAGE_WIDTH, Image};

use crate::arch::{
    CONV_CHANNELS, CONV_INPUT_HW, CONV_NAMES, LINEAR_NAMES, MLP_WIDTHS, Normalisation,
};
use crate::calibration::OutputMap;
use crate::kernels::{C1, C4, CodePath, Kernels, Portable};
use crate::weights::{LoadedWeights, WeightsError, load_weights};

const PLANE: usize = IMAGE_HEIGHT * IMAGE_WIDTH;

// The const shapes of conv2–conv4 below must follow the architecture.
const _: () = assert!(
    CONV_INPUT_HW[1].0 == 30
        && CONV_INPUT_HW[1].1 == 40
        && CONV_INPUT_HW[2].0 == 15
        && CONV_INPUT_HW[2].1 == 20
        && CONV_INPUT_HW[3].0 == 7
        && CONV_INPUT_HW[3].1 == 10
        && CONV_CHANNELS[2] == 16
        && CONV_CHANNELS[3] == 32
        && CONV_CHANNELS[4] == 64
        && C1 == 8
);

/// The allocation-free yaw CNN (see the module docs).
pub struct YawNet {
    /// conv1 weights `[k][c][o]`, input scale folded in.
    w1: [[[f32; C1]; 3]; 9],
    b1: [f32; C1],
    /// conv1 output (pre-ReLU), channels-last 60×80: pixel (y, x) at `y·80 + x`.
    out1: Vec<[f32; C1]>,
    /// Indices of this image's lit pixels (capacity: every pixel).
    lit_px: Vec<u16>,
    /// This image has a non-finite pixel (the result is NaN).
    non_finite: bool,
    /// Pooled conv1 pixels (30×40) that can differ from the empty image's.
    lit2: Vec<bool>,
    /// conv3 input pixels (15×20) that can differ from the empty image's.
    lit3: Vec<bool>,
    /// conv4 input pixels (7×10) that can differ from the empty image's.
    lit4: Vec<bool>,
    conv2: ConvLayer<8, 16, 30, 40>,
    conv3: ConvLayer<16, 32, 15, 20>,
    conv4: ConvLayer<32, 64, 7, 10>,
    dense: [Dense; 4],
    /// Ping-pong activations of the MLP.
    act: [[f32; 64]; 2],
    output_scale_rad: f32,
    /// The manifest's output calibration (identity without one).
    output_map: OutputMap,
    normalisation: Normalisation,
    /// The code path of the forward pass (available on this CPU).
    path: CodePath,
}

/// [`YawNet::set_code_path`]: this CPU cannot run the path.
#[derive(Debug, thiserror::Error)]
#[error("the {} code path is not available on this CPU", .0.name())]
pub struct UnavailablePath(pub CodePath);

impl YawNet {
    /// Loads `path` (safetensors + manifest beside it) and builds the network.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, WeightsError> {
        Self::new(&load_weights(path)?)
    }

    /// Builds the network from checked weights; allocates every buffer and
    /// runs one warm-up inference, so later [`YawNet::infer`] calls never allocate.
    pub fn new(weights: &LoadedWeights) -> Result<Self, WeightsError> {
        let norm = weights.manifest.normalisation;
        let bad = |name: &str| WeightsError::MissingTensor {
            path: weights.path.clone(),
            name: name.into(),
        };
        let w = weights.values("c1.weight")?;
        let b1: [f32; C1] = weights
            .values("c1.bias")?
            .try_into()
            .map_err(|_| bad("c1.bias"))?;
        if w.len() != C1 * 27 {
            return Err(bad("c1.weight"));
        }
        let mut w1 = [[[0f32; C1]; 3]; 9];
        for (k, wk) in w1.iter_mut().enumerate() {
            for (c, wkc) in wk.iter_mut().enumerate() {
                for (o, v) in wkc.iter_mut().enumerate() {
                    *v = w[(o * 3 + c) * 9 + k] * norm.input_scale[c];
                }
            }
        }
        let conv = |i: usize| -> Result<(Vec<f32>, Vec<f32>), WeightsError> {
            Ok((
                weights.values(&format!("{}.weight", CONV_NAMES[i]))?,
                weights.values(&format!("{}.bias", CONV_NAMES[i]))?,
            ))
        };
        let (w2, b2) = conv(1)?;
        let (w3, b3) = conv(2)?;
        let (w4, b4) = conv(3)?;
        let mut dense = Vec::with_capacity(4);
        for (i, name) in LINEAR_NAMES.iter().enumerate() {
            dense.push(Dense {
                w: weights.values(&format!("{name}.weight"))?,
                b: weights.values(&format!("{name}.bias"))?,
                fin: MLP_WIDTHS[i],
            });
        }
        let mut net = Self {
            w1,
            b1,
            out1: vec![[0f32; C1]; PLANE],
            lit_px: Vec::with_capacity(PLANE),
            non_finite: false,
            lit2: vec![false; 30 * 40],
            lit3: vec![false; 15 * 20],
            lit4: vec![false; 7 * 10],
            conv2: ConvLayer::new(&w2, &b2).ok_or_else(|| bad("c2"))?,
            conv3: ConvLayer::new(&w3, &b3).ok_or_else(|| bad("c3"))?,
            conv4: ConvLayer::new(&w4, &b4).ok_or_else(|| bad("c4"))?,
            dense: dense.try_into().map_err(|_| bad("l1..l4"))?,
            act: [[0.0; 64]; 2],
            output_scale_rad: norm.output_scale_rad,
            output_map: match &weights.manifest.calibration {
                Some(cal) => OutputMap::new(cal).map_err(|source| WeightsError::Calibration {
                    path: crate::weights::manifest_path(&weights.path),
                    source,
                })?,
                None => OutputMap::IDENTITY,
            },
            normalisation: norm,
            path: CodePath::detect(),
        };
        net.calibrate();
        net.warm_up();
        Ok(net)
    }

    /// Computes every convolution densely on the empty image and keeps its
    /// outputs: pixels whose receptive field holds no lit input pixel take
    /// these values in every later inference (bit for bit what a dense
    /// computation gives them, borders included).
    fn calibrate(&mut self) {
        let empty = [0.0f32; tunnel_tasks::raster::IMAGE_LEN];
        self.dispatch(&empty, true);
        self.conv2.empty_pad.copy_from_slice(&self.conv2.pad);
        self.conv3.empty_pad.copy_from_slice(&self.conv3.pad);
        self.conv4.empty_pad.copy_from_slice(&self.conv4.pad);
        self.conv2.empty_out.copy_from_slice(&self.conv2.out);
        self.conv3.empty_out.copy_from_slice(&self.conv3.out);
        self.conv4.empty_out.copy_from_slice(&self.conv4.out);
    }

    /// Runs one inference on an empty image, touching every buffer so that the
    /// first frame neither faults pages in nor runs on cold caches. Call it on
    /// the thread that will run [`YawNet::infer`], before the first frame
    /// (`new` already calls it once).
    pub fn warm_up(&mut self) {
        let warm = [0.0f32; tunnel_tasks::raster::IMAGE_LEN];
        self.infer(&warm);
    }

    /// The code path the forward pass runs on ([`CodePath::detect`] unless
    /// set).
    pub fn code_path(&self) -> CodePath {
        self.path
    }

    /// Runs the forward pass on `path` from now on (calibrated and warmed
    /// up again on it); for benchmarks and tests that compare the paths.
    pub fn set_code_path(&mut self, path: CodePath) -> Result<(), UnavailablePath> {
        if !path.available() {
            return Err(UnavailablePath(path));
        }
        self.path = path;
        self.calibrate();
        self.warm_up();
        Ok(())
    }

    /// The normalisation the weights were trained with.
    pub fn normalisation(&self) -> &Normalisation {
        &self.normalisation
    }

    /// ψd in radians for one raster image. Never allocates (once the thread
    /// is warmed up, see [`YawNet::warm_up`]) and never panics; a
    /// non-finite input pixel gives NaN (the caller's health
    /// check rejects it).
    pub fn infer(&mut self, image: &Image) -> f32 {
        let raw = self.dispatch(image, false);
        self.output_map.apply(raw)
    }

    /// [`YawNet::infer`] without the output calibration: the network's own
    /// ψd, `output · output_scale_rad` (what the calibration is fitted to,
    /// and what the candle models compute). Never allocates.
    pub fn infer_raw(&mut self, image: &Image) -> f32 {
        self.dispatch(image, false)
    }

    /// The output calibration [`YawNet::infer`] applies.
    pub fn output_map(&self) -> &OutputMap {
        &self.output_map
    }

    /// [`YawNet::infer`] computing every output pixel, however few input
    /// pixels are lit: the worst-case execution time of the forward pass
    /// (benchmarks) and the reference the partial computation must equal bit
    /// for bit (tests). Never allocates.
    pub fn infer_dense(&mut self, image: &Image) -> f32 {
        let raw = self.dispatch(image, true);
        self.output_map.apply(raw)
    }

    /// The forward pass on the best code path for this CPU; `dense` computes
    /// every output pixel (calibration) instead of only those the lit pixels
    /// reach.
    fn dispatch(&mut self, image: &Image, dense: bool) -> f32 {
        match self.path {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `path` is only ever an available one: the CPU has AVX2 and FMA.
            CodePath::Avx2Fma => unsafe { self.infer_avx2(image, dense) },
            #[cfg(all(target_arch = "aarch64", target_feature = "neon"))]
            CodePath::Neon => self.infer_body::<crate::kernels::Neon>(image, dense),
            _ => self.infer_body::<Portable>(image, dense),
        }
    }

    /// [`YawNet::infer`] compiled for AVX2 + FMA (the convolution tiles
    /// become 8-lane fused multiply-adds).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn infer_avx2(&mut self, image: &Image, dense: bool) -> f32 {
        self.infer_body::<crate::kernels::Fused>(image, dense)
    }

    #[inline(always)]
    fn infer_body<K: Kernels>(&mut self, image: &Image, dense: bool) -> f32 {
        self.conv1_sparse::<K>(image, dense);
        self.conv2.restore_pad(&self.lit2);
        relu_pool_conv1::<K>(&self.out1, &self.lit2, &mut self.conv2.pad);
        dilate_mask(&self.lit2, 30, 40, &mut self.conv2.active);
        self.conv2.run::<K>();
        pool_mask(&self.conv2.active, 30, 40, &mut self.lit3);
        self.conv3.restore_pad(&self.lit3);
        relu_pool_planes::<K>(
            &self.conv2.out,
            &self.conv2.bias,
            (30, 40),
            &self.lit3,
            &mut self.conv3.pad,
        );
        dilate_mask(&self.lit3, 15, 20, &mut self.conv3.active);
        self.conv3.run::<K>();
        pool_mask(&self.conv3.active, 15, 20, &mut self.lit4);
        self.conv4.restore_pad(&self.lit4);
        relu_pool_planes::<K>(
            &self.conv3.out,
            &self.conv3.bias,
            (15, 20),
            &self.lit4,
            &mut self.conv4.pad,
        );
        dilate_mask(&self.lit4, 7, 10, &mut self.conv4.active);
        self.conv4.run::<K>();
        // ReLU + global average pool of conv4 (channels-last).
        let mut feat = [0f32; C4];
        const P4: usize = CONV_INPUT_HW[3].0 * CONV_INPUT_HW[3].1;
        for px in self.conv4.out.as_chunks::<C4>().0.iter().take(P4) {
            K::bias_relu_add(&mut feat, px, &self.conv4.bias);
        }
        let inv = 1.0 / P4 as f32;
        let [a, b] = &mut self.act;
        for (d, f) in a.iter_mut().zip(feat) {
            *d = f * inv;
        }
        self.dense[0].run(a, &mut b[..MLP_WIDTHS[1]], true);
        self.dense[1].run(&b[..MLP_WIDTHS[1]], &mut a[..MLP_WIDTHS[2]], true);
        self.dense[2].run(&a[..MLP_WIDTHS[2]], &mut b[..MLP_WIDTHS[3]], true);
        self.dense[3].run(&b[..MLP_WIDTHS[3]], &mut a[..1], false);
        if self.non_finite {
            // Max-pool and ReLU would drop a NaN: say so explicitly.
            return f32::NAN;
        }
        a[0] * self.output_scale_rad
    }

    /// conv1 over the sparse input into `out1` (pre-ReLU), touching only
    /// what the lit pixels reach: marks in `lit2` every pooled pixel a lit
    /// pixel's 3×3 neighbourhood reaches (all of them when `dense`), resets
    /// the conv1 outputs of those to the bias, then adds each lit pixel's
    /// contribution to its 3×3 neighbourhood. A non-finite pixel counts as
    /// lit and sets `non_finite`.
    #[inline(always)]
    fn conv1_sparse<K: Kernels>(&mut self, image: &Image, dense: bool) {
        let (ch0, rest) = image.split_at(PLANE);
        let (ch1, ch2) = rest.split_at(PLANE);
        self.lit2.fill(dense);
        self.lit_px.clear();
        self.non_finite = false;
        // Eight pixels at a time: most of the image is empty.
        for (j, ((a, b), c)) in ch0
            .as_chunks::<8>()
            .0
            .iter()
            .zip(ch1.as_chunks::<8>().0)
            .zip(ch2.as_chunks::<8>().0)
            .enumerate()
        {
            if !K::any_nonzero(a, b, c) {
                continue;
            }
            for (i, ((&x, &y), &z)) in a.iter().zip(b).zip(c).enumerate() {
                if x == 0.0 && y == 0.0 && z == 0.0 {
                    continue;
                }
                let p = j * 8 + i;
                self.non_finite |= !(x.is_finite() && y.is_finite() && z.is_finite());
                // `lit_px` has room for every pixel of the image.
                if self.lit_px.len() < self.lit_px.capacity() {
                    self.lit_px.push(p as u16);
                }
                let (iy, ix) = (p / IMAGE_WIDTH, p % IMAGE_WIDTH);
                // conv1 outputs rows iy−1..=iy+1, columns ix−1..=ix+1 → pooled /2.
                let (c0, c1) = (ix.saturating_sub(1) / 2, (ix + 1).min(IMAGE_WIDTH - 1) / 2);
                for py in iy.saturating_sub(1) / 2..=(iy + 1).min(IMAGE_HEIGHT - 1) / 2 {
                    if let Some(row) = self.lit2.get_mut(py * 40 + c0..=py * 40 + c1) {
                        row.fill(true);
                    }
                }
            }
        }
        for (i, _) in self.lit2.iter().enumerate().filter(|(_, m)| **m) {
            let r0 = 2 * (i / 40) * IMAGE_WIDTH + 2 * (i % 40);
            for r in [r0, r0 + IMAGE_WIDTH] {
                if let Some(px) = self.out1.get_mut(r..r + 2) {
                    px.fill(self.b1);
                }
            }
        }
        for &p in &self.lit_px {
            let p = usize::from(p);
            let (iy, ix) = (p / IMAGE_WIDTH, p % IMAGE_WIDTH);
            let (Some(&x0), Some(&x1), Some(&x2)) = (ch0.get(p), ch1.get(p), ch2.get(p)) else {
                continue;
            };
            for (k, wk) in self.w1.iter().enumerate() {
                // Input (iy, ix) feeds output (iy+1−ky, ix+1−kx) through tap (ky, kx).
                let (Some(oy), Some(ox)) = (
                    (iy + 1).checked_sub(k / 3).filter(|&v| v < IMAGE_HEIGHT),
                    (ix + 1).checked_sub(k % 3).filter(|&v| v < IMAGE_WIDTH),
                ) else {
                    continue;
                };
                if let Some(dst) = self.out1.get_mut(oy * IMAGE_WIDTH + ox) {
                    K::scatter(dst, wk, [x0, x1, x2]);
                }
            }
        }
    }
}
