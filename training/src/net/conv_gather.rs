//! A 3×3, padding-1 convolution over batch-innermost rows and what follows
//! it (ReLU∘max-pool, or ReLU + global average pool) as one candle op: the
//! im2col gather and the matrix product of `index_select` + `matmul`, with a
//! backward pass that returns the input and weight gradients directly.
//!
//! The same arithmetic as the candle ops, but neither the im2col matrix
//! (22 MB for conv2 at batch 64) nor the convolution output becomes a
//! candle tensor: candle would give each one's gradient a zeroed buffer, add
//! the product into it and scatter it with a generic `index_add`. Here the
//! forward keeps its im2col buffer and the pooling's winners for the
//! backward, which routes the gradient back through the pooling, overwrites
//! the im2col buffer with `Wᵀ·∂y` and adds each row back to its source row,
//! one input channel per rayon task.

use std::sync::{Arc, Mutex};

use candle_core::{CpuStorage, Layout, Result, Shape, Tensor};
use rayon::prelude::*;

use super::f32_slice;
use super::matmul::{View, matmul};

/// "No source": the pooled value was clamped to 0 by the ReLU.
const NONE: u8 = u8::MAX;

/// What follows the convolution.
pub(super) enum Epilogue {
    /// ReLU(2×2 max-pool): output rows `o·pooled + pp` from the four source
    /// rows (`o·p + pixel`) of each, then a zero and a one row. The gradient
    /// goes to the first maximal source if that maximum is positive.
    PoolRelu(Arc<Vec<[u32; 4]>>),
    /// ReLU, then the mean over the pixels: output `(cout, B)`.
    ReluMean,
}

/// What the forward keeps for the backward.
struct Saved {
    /// The im2col matrix `(9·cin + 1, p·B)`.
    col: Vec<f32>,
    /// [`Epilogue::PoolRelu`]: the winning source (0–3) of every output
    /// element, or [`NONE`]. [`Epilogue::ReluMean`]: 1 where the
    /// convolution output was positive.
    mask: Vec<u8>,
}

/// The convolution over `x (cin·p + 2, B)` (rows `c·p + pixel`, then a zero
/// and a one row) with `w_ext (cout, 9·cin + 1)` (weights, then the bias),
/// followed by its [`Epilogue`].
pub(super) struct ConvGather {
    cin: usize,
    cout: usize,
    p: usize,
    /// Source row of every im2col row (`(9·cin + 1)·p`, see `conv_gather_index`).
    index: Arc<Vec<u32>>,
    epilogue: Epilogue,
    saved: Mutex<Option<Saved>>,
}

impl ConvGather {
    /// The op for `cin` → `cout` channels over `p` pixels, gathering by `index`.
    pub fn new(
        cin: usize,
        cout: usize,
        p: usize,
        index: Arc<Vec<u32>>,
        epilogue: Epilogue,
    ) -> Self {
        Self {
            cin,
            cout,
            p,
            index,
            epilogue,
            saved: Mutex::new(None),
        }
    }

    fn k9(&self) -> usize {
        9 * self.cin + 1
    }

    /// The im2col matrix `(k9, p·B)` of `x`.
    fn gather(&self, x: &[f32], b: usize) -> Result<Vec<f32>> {
        let rows = x.len() / b.max(1);
        if self.index.iter().any(|&s| s as usize >= rows) {
            candle_core::bail!("conv-gather: source row out of range ({rows} rows)");
        }
        let mut col = vec![0f32; self.index.len() * b];
        col.par_chunks_mut(64 * b)
            .zip(self.index.par_chunks(64))
            .for_each(|(dst, idx)| {
                for (d, &s) in dst.chunks_exact_mut(b).zip(idx) {
                    d.copy_from_slice(&x[s as usize * b..(s as usize + 1) * b]);
                }
            });
        Ok(col)
    }

    /// The epilogue's output and its mask, from the convolution `y (cout·p, B)`.
    fn finish(&self, y: &[f32], b: usize) -> Result<(Vec<f32>, Vec<u8>, Shape)> {
        match &self.epilogue {
            Epilogue::PoolRelu(src) => {
                let n = src.len();
                if src
                    .iter()
                    .flatten()
                    .any(|&r| r as usize >= self.cout * self.p)
                {
                    candle_core::bail!("conv-gather: pool source out of range");
                }
                let mut out = vec![0f32; (n + 2) * b];
                let mut arg = vec![NONE; n * b];
                out[..n * b]
                    .par_chunks_mut(64 * b)
                    .zip(arg.par_chunks_mut(64 * b))
                    .zip(src.par_chunks(64))
                    .for_each(|((out, arg), src)| {
                        for ((out, arg), s) in out
                            .chunks_exact_mut(b)
                            .zip(arg.chunks_exact_mut(b))
                            .zip(src)
                        {
                            let rows = s.map(|r| &y[r as usize * b..(r as usize + 1) * b]);
                            for j in 0..b {
                                let (mut best, mut from) = (rows[0][j], 0u8);
                                for (i, row) in rows.iter().enumerate().skip(1) {
                                    if row[j] > best {
                                        (best, from) = (row[j], i as u8);
                                    }
                                }
                                let positive = best > 0.0;
                                out[j] = if positive { best } else { 0.0 };
                                arg[j] = if positive { from } else { NONE };
                            }
                        }
                    });
                out[(n + 1) * b..].fill(1.0);
                Ok((out, arg, (n + 2, b).into()))
            }
            Epilogue::ReluMean => {
                let mut out = vec![0f32; self.cout * b];
                let mask: Vec<u8> = y.iter().map(|&v| u8::from(v > 0.0)).collect();
                let scale = 1.0 / self.p as f32;
                for (o, dst) in out.chunks_exact_mut(b).enumerate() {
                    for row in y[o * self.p * b..(o + 1) * self.p * b].chunks_exact(b) {
                        for (d, &v) in dst.iter_mut().zip(row) {
                            *d += v.max(0.0);
                        }
                    }
                    dst.iter_mut().for_each(|d| *d *= scale);
                }
                Ok((out, mask, (self.cout, b).into()))
            }
        }
    }

    /// The gradient of the convolution output `(cout·p, B)` from that of the
    /// epilogue's output.
    fn route(&self, g: &[f32], mask: &[u8], b: usize) -> Result<Vec<f32>> {
        let mut gy = vec![0f32; self.cout * self.p * b];
        match &self.epilogue {
            Epilogue::PoolRelu(src) => {
                let n = src.len();
                if g.len() < n * b || mask.len() != n * b || n % self.cout != 0 {
                    candle_core::bail!("conv-gather: gradient of {} values", g.len());
                }
                // Each channel's pooled rows read only that channel's rows.
                let per = n / self.cout;
                let p = self.p;
                gy.par_chunks_mut(p * b).enumerate().for_each(|(o, dst)| {
                    for r in o * per..(o + 1) * per {
                        let s = &src[r];
                        for j in 0..b {
                            if let Some(&row) = s.get(usize::from(mask[r * b + j]))
                                && let Some(row) =
                                    (row as usize).checked_sub(o * p).filter(|&x| x < p)
                            {
                                dst[row * b + j] += g[r * b + j];
                            }
                        }
                    }
                });
            }
            Epilogue::ReluMean => {
                if g.len() != self.cout * b || mask.len() != gy.len() {
                    candle_core::bail!("conv-gather: gradient of {} values", g.len());
                }
                let scale = 1.0 / self.p as f32;
                for (o, gr) in g.chunks_exact(b).enumerate() {
                    let rows = o * self.p * b..(o + 1) * self.p * b;
                    for (dst, m) in gy[rows.clone()]
                        .chunks_exact_mut(b)
                        .zip(mask[rows].chunks_exact(b))
                    {
                        for ((d, &m), &gv) in dst.iter_mut().zip(m).zip(gr) {
                            *d = if m != 0 { gv * scale } else { 0.0 };
                        }
                    }
                }
            }
        }
        Ok(gy)
    }
}

impl candle_core::CustomOp2 for ConvGather {
    fn name(&self) -> &'static str {
        "conv-gather"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (rows, b) = l1.shape().dims2()?;
        if rows < self.cin * self.p + 2
            || l2.shape().dims2()? != (self.cout, self.k9())
            || self.index.len() != self.k9() * self.p
        {
            candle_core::bail!("conv-gather: bad shapes {:?} {:?}", l1.shape(), l2.shape());
        }
        let (x, wt) = (f32_slice(s1, l1)?, f32_slice(s2, l2)?);
        let col = self.gather(x, b)?;
        let n = self.p * b;
        let mut y = vec![0f32; self.cout * n];
        matmul(
            View {
                data: wt,
                rows: self.cout,
                cols: self.k9(),
                transposed: false,
            },
            View {
                data: &col,
                rows: self.k9(),
                cols: n,
                transposed: false,
            },
            &mut y,
        )?;
        let (out, mask, shape) = self.finish(&y, b)?;
        if let Ok(mut slot) = self.saved.lock() {
            *slot = Some(Saved { col, mask });
        }
        Ok((CpuStorage::F32(out), shape))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let (rows, b) = x.dims2()?;
        let (k9, n) = (self.k9(), self.p * b);
        let saved = match self.saved.lock().ok().and_then(|mut s| s.take()) {
            Some(s) if s.col.len() == k9 * n => s,
            _ => candle_core::bail!("conv-gather: backward without its forward"),
        };
        let g: Vec<f32> = grad.flatten_all()?.to_vec1()?;
        let gy = self.route(&g, &saved.mask, b)?;
        let wv: Vec<f32> = w.flatten_all()?.to_vec1()?;
        let mut col = saved.col;
        // ∂W = ∂y · colᵀ.
        let mut gw = vec![0f32; self.cout * k9];
        matmul(
            View {
                data: &gy,
                rows: self.cout,
                cols: n,
                transposed: false,
            },
            View {
                data: &col,
                rows: n,
                cols: k9,
                transposed: true,
            },
            &mut gw,
        )?;
        // ∂col = Wᵀ · ∂y, written over the im2col buffer.
        matmul(
            View {
                data: &wv,
                rows: k9,
                cols: self.cout,
                transposed: true,
            },
            View {
                data: &gy,
                rows: self.cout,
                cols: n,
                transposed: false,
            },
            &mut col,
        )?;
        // ∂x: every im2col row back onto its source row. Rows of tap
        // c·9 + k come from channel c (or the padding row), so channels are
        // independent; the padding and bias rows get no gradient.
        let mut gx = vec![0f32; rows * b];
        let (p, cin) = (self.p, self.cin);
        gx[..cin * p * b]
            .par_chunks_mut(p * b)
            .enumerate()
            .for_each(|(c, dst)| {
                for t in c * 9..c * 9 + 9 {
                    for q in 0..p {
                        let r = t * p + q;
                        let s = self.index[r] as usize;
                        if let Some(s) = s.checked_sub(c * p).filter(|&s| s < p) {
                            let src = &col[r * b..(r + 1) * b];
                            for (d, v) in dst[s * b..(s + 1) * b].iter_mut().zip(src) {
                                *d += v;
                            }
                        }
                    }
                }
            });
        Ok((
            Some(Tensor::from_vec(gx, (rows, b), x.device())?),
            Some(Tensor::from_vec(gw, (self.cout, k9), w.device())?),
        ))
    }
}
