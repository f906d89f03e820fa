//! The first convolution, its ReLU and its 2×2 max-pool as one candle op that
//! works on the lit pixels only.
//!
//! The network image is sparse (a few hundred lit pixels of 4800), so each
//! sample's 3×3 convolution is a scatter: every lit pixel adds its three
//! channel values times the tap's weights (8-wide vectors, one lane per
//! output channel) to the nine output pixels it reaches, over an output
//! initialised to the bias. The output is max-pooled and rectified per
//! sample, channels-last, and transposed once into the batch-innermost rows
//! the next gather reads. The forward keeps each sample's lit pixels and
//! the winning source of every pooled value for the backward, which routes
//! each pooled gradient to that source (none where the maximum was not
//! positive, as `PoolRelu` does) and accumulates the weight gradient over
//! the lit pixels again. The input image gets no gradient.
//!
//! Samples are processed in fixed groups of [`GROUP`] on rayon's pool and the
//! group sums are added in order, so the result does not depend on the
//! number of threads.

use std::sync::Mutex;

use candle_core::{CpuStorage, Layout, Result, Shape, Tensor};
use rayon::prelude::*;

use super::{f32_slice, simd};

/// Input channels of the op.
pub(super) const CIN: usize = 3;

/// Output channels of the op (one AVX vector per output pixel).
pub(super) const COUT: usize = 8;

/// Samples per parallel work item.
const GROUP: usize = 16;

/// "No source": the pooled value was clamped to 0 by the ReLU.
const NONE: u8 = u8::MAX;

/// One output pixel's channels.
type Lane = [f32; COUT];

/// A lit input pixel: index `y·w + x` and its channel values.
#[derive(Clone, Copy)]
struct Lit {
    p: u32,
    v: [f32; CIN],
}

/// What the forward keeps for the backward.
struct Saved {
    /// Lit pixels per sample.
    lit: Vec<Vec<Lit>>,
    /// Per sample and pooled output (`o·pooled + pp`): the winning source
    /// (0–3, `PoolRelu`'s order) or [`NONE`].
    arg: Vec<u8>,
}

/// conv1 → ReLU∘max-pool over batch-innermost rows: inputs `x (CIN·h·w + 2,
/// B)` (rows `c·h·w + p`; the two trailing rows are ignored) and `w_ext
/// (COUT, 9·CIN + 1)` (weights `c·9 + ky·3 + kx`, then the bias); output
/// `(COUT·(h/2)·(w/2) + 2, B)`, rows `o·(h/2)·(w/2) + pooled pixel`, then a
/// zero and a one row (padding and bias rows of the next gather).
pub(super) struct Conv1PoolRelu {
    /// Input height, pixels.
    pub h: usize,
    /// Input width, pixels.
    pub w: usize,
    saved: Mutex<Option<Saved>>,
}

/// `w_ext` rearranged: per tap `k`, per input channel, the output lanes.
struct Taps {
    w: [[Lane; CIN]; 9],
    bias: Lane,
}

impl Conv1PoolRelu {
    /// The op for an `h`×`w` image.
    pub fn new(h: usize, w: usize) -> Self {
        Self {
            h,
            w,
            saved: Mutex::new(None),
        }
    }

    fn plane(&self) -> usize {
        self.h * self.w
    }

    fn pooled(&self) -> usize {
        (self.h / 2) * (self.w / 2)
    }

    const K9: usize = 9 * CIN + 1;

    /// The lit pixels of samples `j0..j0 + n` of `x (rows, b)`, pixel order.
    fn lit(&self, x: &[f32], b: usize, j0: usize, n: usize) -> Vec<Vec<Lit>> {
        let plane = self.plane();
        let mut lists: Vec<Vec<Lit>> = vec![Vec::with_capacity(1024); n];
        for p in 0..plane {
            let rows: [&[f32]; CIN] =
                std::array::from_fn(|c| &x[(c * plane + p) * b + j0..(c * plane + p) * b + j0 + n]);
            for (i, list) in lists.iter_mut().enumerate() {
                let v = rows.map(|r| r[i]);
                if v.iter().any(|&v| v != 0.0) {
                    list.push(Lit { p: p as u32, v });
                }
            }
        }
        lists
    }

    fn taps(wt: &[f32]) -> Taps {
        let k9 = Self::K9;
        Taps {
            w: std::array::from_fn(|k| {
                std::array::from_fn(|c| std::array::from_fn(|o| wt[o * k9 + c * 9 + k]))
            }),
            bias: std::array::from_fn(|o| wt[o * k9 + k9 - 1]),
        }
    }

    /// Calls `f(k, q)` for the output pixels `q` that input pixel `p`
    /// reaches through tap `k = ky·3 + kx`.
    #[inline(always)]
    fn reach(&self, p: usize, mut f: impl FnMut(usize, usize)) {
        let (yp, xp) = (p / self.w, p % self.w);
        for ky in 0..3 {
            // Output row yq reads input row yq + ky − 1.
            let Some(yq) = (yp + 1).checked_sub(ky).filter(|&y| y < self.h) else {
                continue;
            };
            for kx in 0..3 {
                let Some(xq) = (xp + 1).checked_sub(kx).filter(|&x| x < self.w) else {
                    continue;
                };
                f(ky * 3 + kx, yq * self.w + xq);
            }
        }
    }

    /// One sample's convolution, channels last, into `conv` (`h·w` lanes).
    #[inline(always)]
    fn convolve(&self, lit: &[Lit], taps: &Taps, conv: &mut [Lane]) {
        conv.fill(taps.bias);
        for px in lit {
            self.reach(px.p as usize, |k, q| {
                let (d, w) = (&mut conv[q], &taps.w[k]);
                for o in 0..COUT {
                    d[o] += px.v[0] * w[0][o] + px.v[1] * w[1][o] + px.v[2] * w[2][o];
                }
            });
        }
    }

    /// The four source pixels of pooled pixel `pp`, in `PoolRelu`'s order.
    #[inline(always)]
    fn sources(&self, pp: usize) -> [usize; 4] {
        let wo = self.w / 2;
        let q = 2 * (pp / wo) * self.w + 2 * (pp % wo);
        [q, q + 1, q + self.w, q + self.w + 1]
    }

    /// Max-pool + ReLU of one sample's `conv` into `dst` (`o·pooled + pp`),
    /// recording the winning source of each value in `arg`.
    #[inline(always)]
    fn pool(&self, conv: &[Lane], dst: &mut [f32], arg: &mut [u8]) {
        let pooled = self.pooled();
        for pp in 0..pooled {
            let s = self.sources(pp);
            let mut best = conv[s[0]];
            let mut from = [0u8; COUT];
            for (i, &q) in s.iter().enumerate().skip(1) {
                let c = &conv[q];
                for o in 0..COUT {
                    if c[o] > best[o] {
                        best[o] = c[o];
                        from[o] = i as u8;
                    }
                }
            }
            for o in 0..COUT {
                let positive = best[o] > 0.0;
                dst[o * pooled + pp] = if positive { best[o] } else { 0.0 };
                arg[o * pooled + pp] = if positive { from[o] } else { NONE };
            }
        }
    }
}

/// `src` (`rows × cols`, row-major) transposed into a new `cols × rows`
/// buffer with `extra` zeroed rows appended.
fn transpose(src: &[f32], rows: usize, cols: usize, extra: usize) -> Vec<f32> {
    const BLOCK: usize = 16;
    let mut out = vec![0f32; (cols + extra) * rows];
    out[..cols * rows]
        .par_chunks_mut(BLOCK * rows)
        .enumerate()
        .for_each(|(blk, dst)| {
            let c0 = blk * BLOCK;
            let n = dst.len() / rows;
            for r in 0..rows {
                let s = &src[r * cols + c0..r * cols + c0 + n];
                for (i, &v) in s.iter().enumerate() {
                    dst[i * rows + r] = v;
                }
            }
        });
    out
}

impl candle_core::CustomOp2 for Conv1PoolRelu {
    fn name(&self) -> &'static str {
        "conv1-pool-relu"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (rows, b) = l1.shape().dims2()?;
        if rows < CIN * self.plane() || l2.shape().dims2()? != (COUT, Self::K9) {
            candle_core::bail!(
                "conv1-pool-relu: bad shapes {:?} {:?}",
                l1.shape(),
                l2.shape()
            );
        }
        let (x, wt) = (f32_slice(s1, l1)?, f32_slice(s2, l2)?);
        let taps = Self::taps(wt);
        let n_out = COUT * self.pooled();
        let mut local = vec![0f32; b * n_out];
        let mut arg = vec![NONE; b * n_out];
        let lit: Vec<Vec<Vec<Lit>>> = local
            .par_chunks_mut(GROUP * n_out)
            .zip(arg.par_chunks_mut(GROUP * n_out))
            .enumerate()
            .map(|(gi, (dst, arg))| {
                let lit = self.lit(x, b, gi * GROUP, dst.len() / n_out);
                let mut conv = vec![[0f32; COUT]; self.plane()];
                simd(|| {
                    for ((dst, arg), lit) in dst
                        .chunks_exact_mut(n_out)
                        .zip(arg.chunks_exact_mut(n_out))
                        .zip(&lit)
                    {
                        self.convolve(lit, &taps, &mut conv);
                        self.pool(&conv, dst, arg);
                    }
                });
                lit
            })
            .collect();
        if let Ok(mut slot) = self.saved.lock() {
            *slot = Some(Saved {
                lit: lit.into_iter().flatten().collect(),
                arg,
            });
        }
        let mut out = transpose(&local, b, n_out, 2);
        out[(n_out + 1) * b..].fill(1.0);
        Ok((CpuStorage::F32(out), (n_out + 2, b).into()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let b = x.dim(1)?;
        let n_out = COUT * self.pooled();
        let g: Vec<f32> = grad.flatten_all()?.to_vec1()?;
        if g.len() < n_out * b {
            candle_core::bail!("conv1-pool-relu: gradient of {} values", g.len());
        }
        let saved = match self.saved.lock().ok().and_then(|mut s| s.take()) {
            Some(s) if s.lit.len() == b && s.arg.len() == b * n_out => s,
            _ => candle_core::bail!("conv1-pool-relu: backward without its forward"),
        };
        let g = transpose(&g[..n_out * b], n_out, b, 0);
        let pooled = self.pooled();
        let groups: Vec<([[Lane; CIN]; 9], Lane)> = g
            .par_chunks(GROUP * n_out)
            .zip(saved.arg.par_chunks(GROUP * n_out))
            .zip(saved.lit.par_chunks(GROUP))
            .map(|((g, arg), lit)| {
                let mut gconv = vec![[0f32; COUT]; self.plane()];
                let mut dtaps = [[[0f32; COUT]; CIN]; 9];
                let mut dbias = [0f32; COUT];
                simd(|| {
                    for ((g, arg), lit) in
                        g.chunks_exact(n_out).zip(arg.chunks_exact(n_out)).zip(lit)
                    {
                        gconv.fill([0.0; COUT]);
                        for pp in 0..pooled {
                            let s = self.sources(pp);
                            for o in 0..COUT {
                                let i = o * pooled + pp;
                                if let Some(&q) = s.get(usize::from(arg[i])) {
                                    gconv[q][o] += g[i];
                                    dbias[o] += g[i];
                                }
                            }
                        }
                        for px in lit {
                            self.reach(px.p as usize, |k, q| {
                                let (d, gq) = (&mut dtaps[k], &gconv[q]);
                                for (dc, &v) in d.iter_mut().zip(&px.v) {
                                    for o in 0..COUT {
                                        dc[o] += v * gq[o];
                                    }
                                }
                            });
                        }
                    }
                });
                (dtaps, dbias)
            })
            .collect();
        let k9 = Self::K9;
        let mut gw = vec![0f32; COUT * k9];
        for (dtaps, dbias) in &groups {
            for o in 0..COUT {
                for (k, d) in dtaps.iter().enumerate() {
                    for (c, dc) in d.iter().enumerate() {
                        gw[o * k9 + c * 9 + k] += dc[o];
                    }
                }
                gw[o * k9 + k9 - 1] += dbias[o];
            }
        }
        Ok((None, Some(Tensor::from_vec(gw, (COUT, k9), w.device())?)))
    }
}
