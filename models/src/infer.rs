//! [`YawNet`]: the allocation-free forward pass for the 60 Hz frame path.
//!
//! Same network and weights as the candle models ([`crate::net`]), computed
//! channels-last over buffers allocated once in [`YawNet::new`]:
//! - conv1 exploits the sparse input: output pixels start at the bias and each
//!   lit input pixel scatters its 3 channels into its 3×3 neighbourhood;
//! - conv2–conv4 gather an im2col matrix from a zero-bordered buffer and
//!   multiply it with the reordered weights using faer (`Par::Seq`: one
//!   thread, no thread pool);
//! - ReLU and the 2×2 max-pool are fused and write straight into the next
//!   layer's zero-bordered input.
//!
//! The input scale of the manifest is folded into conv1's weights and the
//! output is returned in radians.

use std::path::Path;

use faer::{Accum, MatMut, MatRef, Par};
use tunnel_tasks::raster::{IMAGE_HEIGHT, IMAGE_WIDTH, Image};

use crate::arch::{
    CONV_CHANNELS, CONV_INPUT_HW, CONV_NAMES, LINEAR_NAMES, MLP_WIDTHS, Normalisation,
};
use crate::weights::{LoadedWeights, WeightsError, load_weights};

const PLANE: usize = IMAGE_HEIGHT * IMAGE_WIDTH;
const C1: usize = CONV_CHANNELS[1];
/// Width of conv1's zero-bordered output grid.
const W1P: usize = IMAGE_WIDTH + 2;
/// Height of conv1's zero-bordered output grid.
const H1P: usize = IMAGE_HEIGHT + 2;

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

/// One im2col convolution (conv2–conv4) over an `H`×`W`×`CIN` map, with its
/// buffers, all channel-major (one plane per channel) so that faer's
/// column-major product runs its long dimension over pixels.
struct ConvLayer<const CIN: usize, const COUT: usize, const H: usize, const W: usize> {
    /// Zero-bordered input planes, `CIN · (H+2)·(W+2)`.
    pad: Vec<f32>,
    /// im2col matrix, column-major `(H·W, 9·CIN)`, column `c·9 + ky·3 + kx`.
    col: Vec<f32>,
    /// Weights, column-major `(9·CIN, COUT)`: candle's `(COUT, CIN, 3, 3)` as is.
    wmat: Vec<f32>,
    bias: [f32; COUT],
    /// Output planes without bias (pre-ReLU), column-major `(H·W, COUT)`.
    out: Vec<f32>,
}

impl<const CIN: usize, const COUT: usize, const H: usize, const W: usize>
    ConvLayer<CIN, COUT, H, W>
{
    /// From candle-layout weights `(COUT, CIN, 3, 3)` and bias `(COUT,)`.
    fn new(weights: &[f32], bias: &[f32]) -> Option<Self> {
        if weights.len() != COUT * CIN * 9 {
            return None;
        }
        Some(Self {
            pad: vec![0f32; CIN * (H + 2) * (W + 2)],
            col: vec![0f32; H * W * 9 * CIN],
            wmat: weights.to_vec(),
            bias: bias.try_into().ok()?,
            out: vec![0f32; H * W * COUT],
        })
    }

    /// `out = im2col(pad) · wmat` (the bias is added by the consumer).
    #[inline(always)]
    fn run(&mut self) {
        let (hw, k9, pp) = (H * W, 9 * CIN, (H + 2) * (W + 2));
        for (j, colj) in self.col.chunks_exact_mut(hw).enumerate().take(k9) {
            let (c, ky, kx) = (j / 9, (j % 9) / 3, j % 3);
            let plane = &self.pad[c * pp..(c + 1) * pp];
            for (y, dst) in colj.chunks_exact_mut(W).enumerate() {
                let s = (y + ky) * (W + 2) + kx;
                if let Some(src) = plane.get(s..s + W) {
                    dst.copy_from_slice(src);
                }
            }
        }
        let lhs = MatRef::from_column_major_slice(&self.col, hw, k9);
        let rhs = MatRef::from_column_major_slice(&self.wmat, k9, COUT);
        let dst = MatMut::from_column_major_slice_mut(&mut self.out, hw, COUT);
        faer::linalg::matmul::matmul(dst, Accum::Replace, lhs, rhs, 1.0f32, Par::Seq);
    }
}

/// Bias + ReLU + 2×2 max-pool (floor) of channel planes `h`×`w` into the
/// interior of zero-bordered planes `(h/2+2)`×`(w/2+2)`
/// (max(x) + b = max(x + b), so the bias is added once per pooled value).
#[inline(always)]
fn relu_pool_planes(src: &[f32], bias: &[f32], h: usize, w: usize, dst: &mut [f32]) {
    let (ho, wo) = (h / 2, w / 2);
    let dp = (ho + 2) * (wo + 2);
    for ((s, d), &bc) in src
        .chunks_exact(h * w)
        .zip(dst.chunks_exact_mut(dp))
        .zip(bias)
    {
        for y in 0..ho {
            let (Some(a), Some(b), Some(o)) = (
                s.get(2 * y * w..2 * y * w + 2 * wo),
                s.get((2 * y + 1) * w..(2 * y + 1) * w + 2 * wo),
                d.get_mut((y + 1) * (wo + 2) + 1..(y + 1) * (wo + 2) + 1 + wo),
            ) else {
                return;
            };
            for ((o, a), b) in o.iter_mut().zip(a.chunks_exact(2)).zip(b.chunks_exact(2)) {
                *o = (a[0].max(a[1]).max(b[0].max(b[1])) + bc).max(0.0);
            }
        }
    }
}

/// ReLU + 2×2 max-pool of conv1's channels-last grid (pixel (y, x) at
/// `(y+1)·82 + x+1`) into conv2's zero-bordered channel planes (32×42).
#[inline(always)]
fn relu_pool_conv1(src: &[[f32; C1]], dst: &mut [f32]) {
    let (ho, wo) = (IMAGE_HEIGHT / 2, IMAGE_WIDTH / 2);
    let dp = (ho + 2) * (wo + 2);
    for y in 0..ho {
        let r0 = (2 * y + 1) * W1P + 1;
        let (Some(a), Some(b)) = (
            src.get(r0..r0 + 2 * wo),
            src.get(r0 + W1P..r0 + W1P + 2 * wo),
        ) else {
            return;
        };
        for (x, (a, b)) in a.chunks_exact(2).zip(b.chunks_exact(2)).enumerate() {
            let mut m = [0f32; C1];
            for ch in 0..C1 {
                m[ch] = a[0][ch].max(a[1][ch]).max(b[0][ch].max(b[1][ch])).max(0.0);
            }
            let at = (y + 1) * (wo + 2) + x + 1;
            for (ch, v) in m.into_iter().enumerate() {
                if let Some(d) = dst.get_mut(ch * dp + at) {
                    *d = v;
                }
            }
        }
    }
}

/// Whether the element-wise loops may use AVX2 + FMA.
fn cpu_has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// A dense layer `out = W·in + b`, weights row-major `(out, in)`.
struct Dense {
    w: Vec<f32>,
    b: Vec<f32>,
    fin: usize,
}

impl Dense {
    #[inline(always)]
    fn run(&self, input: &[f32], out: &mut [f32], relu: bool) {
        for (o, (dst, row)) in out
            .iter_mut()
            .zip(self.w.chunks_exact(self.fin))
            .enumerate()
        {
            let s: f32 = row.iter().zip(input).map(|(a, b)| a * b).sum::<f32>() + self.b[o];
            *dst = if relu { s.max(0.0) } else { s };
        }
    }
}

/// The allocation-free yaw CNN (see the module docs).
pub struct YawNet {
    /// conv1 weights `[k][c][o]`, input scale folded in.
    w1: [[[f32; C1]; 3]; 9],
    b1: [f32; C1],
    /// conv1 output (pre-ReLU) on a 62×82 grid: pixel (y, x) at `(y+1)·82 + x+1`.
    out1: Vec<[f32; C1]>,
    conv2: ConvLayer<8, 16, 30, 40>,
    conv3: ConvLayer<16, 32, 15, 20>,
    conv4: ConvLayer<32, 64, 7, 10>,
    dense: [Dense; 4],
    /// Ping-pong activations of the MLP.
    act: [[f32; 64]; 2],
    output_scale_rad: f32,
    normalisation: Normalisation,
    /// The CPU has AVX2 and FMA (checked once in `new`).
    avx2: bool,
}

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
            out1: vec![[0f32; C1]; H1P * W1P],
            conv2: ConvLayer::new(&w2, &b2).ok_or_else(|| bad("c2"))?,
            conv3: ConvLayer::new(&w3, &b3).ok_or_else(|| bad("c3"))?,
            conv4: ConvLayer::new(&w4, &b4).ok_or_else(|| bad("c4"))?,
            dense: dense.try_into().map_err(|_| bad("l1..l4"))?,
            act: [[0.0; 64]; 2],
            output_scale_rad: norm.output_scale_rad,
            normalisation: norm,
            avx2: cpu_has_avx2_fma(),
        };
        net.warm_up();
        Ok(net)
    }

    /// Runs one inference on an empty image. Call it once on the thread that
    /// will run [`YawNet::infer`], before the first frame: faer's matrix
    /// product allocates a per-thread packing buffer on a thread's first use
    /// (`new` already warms up the constructing thread).
    pub fn warm_up(&mut self) {
        let warm = [0.0f32; tunnel_tasks::raster::IMAGE_LEN];
        self.infer(&warm);
    }

    /// The normalisation the weights were trained with.
    pub fn normalisation(&self) -> &Normalisation {
        &self.normalisation
    }

    /// ψd in radians for one raster image. Never allocates (once the thread
    /// is warmed up, see [`YawNet::warm_up`]) and never panics; a
    /// non-finite input pixel gives a non-finite result (the caller's health
    /// check rejects it).
    pub fn infer(&mut self, image: &Image) -> f32 {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only when the CPU reports AVX2 and FMA.
            return unsafe { self.infer_avx2(image) };
        }
        self.infer_body(image)
    }

    /// [`YawNet::infer`] compiled for AVX2 + FMA (the element-wise loops;
    /// faer picks its own kernels at run time either way).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn infer_avx2(&mut self, image: &Image) -> f32 {
        self.infer_body(image)
    }

    #[inline(always)]
    fn infer_body(&mut self, image: &Image) -> f32 {
        self.conv1_sparse(image);
        relu_pool_conv1(&self.out1, &mut self.conv2.pad);
        self.conv2.run();
        relu_pool_planes(
            &self.conv2.out,
            &self.conv2.bias,
            30,
            40,
            &mut self.conv3.pad,
        );
        self.conv3.run();
        relu_pool_planes(
            &self.conv3.out,
            &self.conv3.bias,
            15,
            20,
            &mut self.conv4.pad,
        );
        self.conv4.run();
        // ReLU + global average pool of conv4.
        let mut feat = [0f32; 64];
        const P4: usize = CONV_INPUT_HW[3].0 * CONV_INPUT_HW[3].1;
        for ((f, plane), &bc) in feat
            .iter_mut()
            .zip(self.conv4.out.chunks_exact(P4))
            .zip(&self.conv4.bias)
        {
            *f = plane.iter().map(|v| (v + bc).max(0.0)).sum::<f32>();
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
        a[0] * self.output_scale_rad
    }

    /// conv1 over the sparse input into `out1` (pre-ReLU): every pixel starts
    /// at the bias, each lit input pixel adds its contribution to its 3×3
    /// neighbourhood (the grid's border absorbs the out-of-image part).
    #[inline(always)]
    fn conv1_sparse(&mut self, image: &Image) {
        self.out1.fill(self.b1);
        let (ch0, rest) = image.split_at(PLANE);
        let (ch1, ch2) = rest.split_at(PLANE);
        for (p, ((&x0, &x1), &x2)) in ch0.iter().zip(ch1).zip(ch2).enumerate() {
            if x0 == 0.0 && x1 == 0.0 && x2 == 0.0 {
                continue;
            }
            let (iy, ix) = (p / IMAGE_WIDTH, p % IMAGE_WIDTH);
            for (k, wk) in self.w1.iter().enumerate() {
                // Output (iy+1−ky, ix+1−kx) sits at grid (iy+2−ky, ix+2−kx).
                let g = (iy + 2 - k / 3) * W1P + ix + 2 - k % 3;
                if let Some(dst) = self.out1.get_mut(g) {
                    let mut acc = *dst;
                    for (((a, w0), w1), w2) in acc.iter_mut().zip(&wk[0]).zip(&wk[1]).zip(&wk[2]) {
                        *a += w0 * x0 + w1 * x1 + w2 * x2;
                    }
                    *dst = acc;
                }
            }
        }
    }
}
