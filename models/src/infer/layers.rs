//! The layers of [`super::YawNet`]: the direct 3×3 convolution of conv2–conv4 over
//! zero-bordered channels-last grids with its mask of the pixels that can differ from the
//! empty image's, the fused ReLU and 2×2 max-pool, the masks' dilation and pooling, and the
//! dense layers of the MLP. Every loop is bounded by the layer's const shape.

use crate::kernels::{C1, Kernels, TILE_C, TILE_P};
use tunnel_tasks::raster::{IMAGE_HEIGHT, IMAGE_WIDTH};

/// One direct ("implicit im2col") 3×3 convolution (conv2–conv4) over an
/// `H`×`W`×`CIN` map: each register tile of [`TILE_P`] pixels ×
/// [`TILE_C`] output channels runs over the 9·`CIN` taps, broadcasting one
/// input value per pixel and multiply-adding one weight row, so no im2col
/// matrix is ever written (the working set stays in L1/L2).
pub(super) struct ConvLayer<const CIN: usize, const COUT: usize, const H: usize, const W: usize> {
    /// Zero-bordered input, channels-last: cell `(y, x)` of the
    /// `(H+2)`×`(W+2)` grid holds its `CIN` channels at `(y·(W+2) + x)·CIN`.
    pub(super) pad: Vec<f32>,
    /// `pad` for the empty image, computed once by [`YawNet::new`](super::YawNet::new).
    pub(super) empty_pad: Vec<f32>,
    /// Offset of tap `k = c·9 + ky·3 + kx` from an output pixel's top-left
    /// input: `(ky·(W+2) + kx)·CIN + c`.
    pub(super) taps: Vec<usize>,
    /// Weights `[tile][k]`: the [`TILE_C`] output channels of tile `tile`
    /// for tap `k` (candle's `(COUT, CIN, 3, 3)` transposed).
    pub(super) wmat: Vec<[f32; TILE_C]>,
    pub(super) bias: [f32; COUT],
    /// Output without bias (pre-ReLU), channels-last `(H·W, COUT)`.
    pub(super) out: Vec<f32>,
    /// `out` for the empty image, computed once by [`YawNet::new`](super::YawNet::new).
    pub(super) empty_out: Vec<f32>,
    /// Output pixels (row-major `H`×`W`) whose receptive field holds a lit
    /// input pixel, set per image; every other pixel equals `empty_out`.
    pub(super) active: Vec<bool>,
    /// Register-tile positions (`H·W / TILE_P`, row-major) whose `out` may
    /// differ from `empty_out` (computed for the last image).
    pub(super) computed: Vec<bool>,
    /// Interior cells of `pad` (row-major `H`×`W`) that may differ from
    /// `empty_pad` (written for the last image).
    pub(super) written: Vec<bool>,
}

impl<const CIN: usize, const COUT: usize, const H: usize, const W: usize>
    ConvLayer<CIN, COUT, H, W>
{
    /// From candle-layout weights `(COUT, CIN, 3, 3)` and bias `(COUT,)`.
    pub(super) fn new(weights: &[f32], bias: &[f32]) -> Option<Self> {
        let k9 = 9 * CIN;
        if weights.len() != COUT * k9 || !COUT.is_multiple_of(TILE_C) || !W.is_multiple_of(TILE_P) {
            return None;
        }
        let pp = (H + 2) * (W + 2);
        let taps = (0..k9)
            .map(|k| (((k % 9) / 3) * (W + 2) + k % 3) * CIN + k / 9)
            .collect();
        let mut wmat = vec![[0f32; TILE_C]; COUT / TILE_C * k9];
        for (i, row) in wmat.iter_mut().enumerate() {
            let (tile, k) = (i / k9, i % k9);
            for (j, v) in row.iter_mut().enumerate() {
                *v = weights[(tile * TILE_C + j) * k9 + k];
            }
        }
        Some(Self {
            pad: vec![0f32; CIN * pp],
            empty_pad: vec![0f32; CIN * pp],
            taps,
            wmat,
            bias: bias.try_into().ok()?,
            out: vec![0f32; H * W * COUT],
            empty_out: vec![0f32; H * W * COUT],
            active: vec![true; H * W],
            computed: vec![true; H * W / TILE_P],
            written: vec![true; H * W],
        })
    }

    /// Gives the interior cells of `pad` that will not be written for this
    /// image (`now` false: row-major `H`×`W`) the empty image's values,
    /// copying only those written for the last image (the others still hold
    /// them), and remembers `now`.
    #[inline(always)]
    pub(super) fn restore_pad(&mut self, now: &[bool]) {
        for (i, (was, &n)) in self.written.iter_mut().zip(now).enumerate() {
            if *was && !n {
                let at = ((i / W + 1) * (W + 2) + i % W + 1) * CIN;
                if let (Some(d), Some(e)) = (
                    self.pad.get_mut(at..at + CIN),
                    self.empty_pad.get(at..at + CIN),
                ) {
                    d.copy_from_slice(e);
                }
            }
            *was = n;
        }
    }

    /// `out = conv(pad)` without bias (the consumer adds it): every register
    /// tile that holds an `active` pixel is computed, every other one holds
    /// the empty image's output (copied back only where the last image
    /// computed it).
    #[inline(always)]
    pub(super) fn run<K: Kernels>(&mut self) {
        let k9 = 9 * CIN;
        for (t, done) in self.computed.iter_mut().enumerate() {
            let m = t * TILE_P;
            let now = self
                .active
                .get(m..m + TILE_P)
                .is_some_and(|a| a.contains(&true));
            if *done
                && !now
                && let (Some(d), Some(e)) = (
                    self.out.get_mut(m * COUT..(m + TILE_P) * COUT),
                    self.empty_out.get(m * COUT..(m + TILE_P) * COUT),
                )
            {
                d.copy_from_slice(e);
            }
            *done = now;
        }
        for (tile, wt) in self.wmat.chunks_exact(k9).enumerate() {
            for y in 0..H {
                for x0 in (0..W).step_by(TILE_P) {
                    if !self.computed.get((y * W + x0) / TILE_P).is_some_and(|&c| c) {
                        continue;
                    }
                    let base = (y * (W + 2) + x0) * CIN;
                    let Some(acc) = K::conv_tile::<CIN>(&self.pad, base, &self.taps, wt) else {
                        return;
                    };
                    for (p, accp) in acc.iter().enumerate() {
                        let o = (y * W + x0 + p) * COUT + tile * TILE_C;
                        if let Some(dst) = self.out.get_mut(o..o + TILE_C) {
                            dst.copy_from_slice(accp);
                        }
                    }
                }
            }
        }
    }
}

/// Bias + ReLU + 2×2 max-pool (floor) of a channels-last `h`×`w`×`cout` map
/// into the interior of a channels-last zero-bordered
/// `(h/2+2)`×`(w/2+2)`×`cout` grid, for the pooled pixels marked in `mask`
/// (`h/2`×`w/2`) only (max(x) + b = max(x + b), so the bias is added once
/// per pooled value).
#[inline(always)]
pub(super) fn relu_pool_planes<K: Kernels>(
    src: &[f32],
    bias: &[f32],
    (h, w): (usize, usize),
    mask: &[bool],
    dst: &mut [f32],
) {
    let cout = bias.len();
    let (ho, wo) = (h / 2, w / 2);
    for (i, _) in mask.iter().enumerate().take(ho * wo).filter(|(_, m)| **m) {
        let (y, x) = (i / wo, i % wo);
        let i00 = (2 * y * w + 2 * x) * cout;
        let i10 = i00 + w * cout;
        let (Some(a0), Some(a1), Some(b0), Some(b1)) = (
            src.get(i00..i00 + cout),
            src.get(i00 + cout..i00 + 2 * cout),
            src.get(i10..i10 + cout),
            src.get(i10 + cout..i10 + 2 * cout),
        ) else {
            return;
        };
        let at = ((y + 1) * (wo + 2) + x + 1) * cout;
        let Some(d) = dst.get_mut(at..at + cout) else {
            return;
        };
        K::pool_bias_relu(d, [a0, a1, b0, b1], bias);
    }
}

/// ReLU + 2×2 max-pool of conv1's channels-last 60×80 map into conv2's
/// zero-bordered channels-last 32×42×8 grid, for the pooled pixels marked in
/// `mask` (30×40) only.
#[inline(always)]
pub(super) fn relu_pool_conv1<K: Kernels>(src: &[[f32; C1]], mask: &[bool], dst: &mut [f32]) {
    let (ho, wo) = (IMAGE_HEIGHT / 2, IMAGE_WIDTH / 2);
    for (i, _) in mask.iter().enumerate().take(ho * wo).filter(|(_, m)| **m) {
        let (y, x) = (i / wo, i % wo);
        let r0 = 2 * y * IMAGE_WIDTH + 2 * x;
        let r1 = r0 + IMAGE_WIDTH;
        let at = ((y + 1) * (wo + 2) + x + 1) * C1;
        let (Some(a), Some(b), Some(d)) = (
            src.get(r0..r0 + 2),
            src.get(r1..r1 + 2),
            dst.get_mut(at..at + C1),
        ) else {
            return;
        };
        K::pool_relu(d, [&a[0], &a[1], &b[0], &b[1]]);
    }
}

/// `dst` marks every pixel of an `h`×`w` mask with a marked pixel of `src`
/// in its 3×3 neighbourhood (the pixels a 3×3 convolution can change).
pub(super) fn dilate_mask(src: &[bool], h: usize, w: usize, dst: &mut [bool]) {
    for y in 0..h {
        for x in 0..w {
            let (x0, x1) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let any = (y.saturating_sub(1)..=(y + 1).min(h - 1)).any(|r| {
                src.get(r * w + x0..=r * w + x1)
                    .is_some_and(|row| row.contains(&true))
            });
            if let Some(d) = dst.get_mut(y * w + x) {
                *d = any;
            }
        }
    }
}

/// `dst` (`h/2`×`w/2`) marks every 2×2 block of the `h`×`w` mask `src` that
/// holds a marked pixel (the pooled values that can change).
pub(super) fn pool_mask(src: &[bool], h: usize, w: usize, dst: &mut [bool]) {
    let (ho, wo) = (h / 2, w / 2);
    for y in 0..ho {
        for x in 0..wo {
            let i = 2 * y * w + 2 * x;
            let any = [i, i + 1, i + w, i + w + 1]
                .into_iter()
                .any(|j| src.get(j).copied().unwrap_or(true));
            if let Some(d) = dst.get_mut(y * wo + x) {
                *d = any;
            }
        }
    }
}

/// A dense layer `out = W·in + b`, weights row-major `(out, in)`.
pub(super) struct Dense {
    pub(super) w: Vec<f32>,
    pub(super) b: Vec<f32>,
    pub(super) fin: usize,
}

impl Dense {
    #[inline(always)]
    pub(super) fn run(&self, input: &[f32], out: &mut [f32], relu: bool) {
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
