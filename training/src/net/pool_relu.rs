//! The pooling of the candle-op reference path ([`super::YawCnn`] with
//! `Ops::Candle`): the fused ops are tested against it.

use candle_core::{Result, Tensor};

use super::simd;

/// ReLU(max-pool 2×2) over rows of batch-innermost activations, as one
/// candle op: input `(rows_in, B)`, output `(N + 2, B)` with the two trailing
/// rows zero and one (padding and bias rows of the next gather). The backward
/// pass routes each gradient to the first maximal source (if positive).
pub(super) struct PoolRelu {
    pub src: std::sync::Arc<Vec<[u32; 4]>>,
}

impl PoolRelu {
    #[inline(always)]
    fn first_max(x: &[f32], b: usize, j: usize, src: &[u32; 4]) -> (usize, f32) {
        let mut best = (src[0] as usize, x[src[0] as usize * b + j]);
        for &r in &src[1..] {
            let v = x[r as usize * b + j];
            if v > best.1 {
                best = (r as usize, v);
            }
        }
        best
    }
}

impl candle_core::CustomOp1 for PoolRelu {
    fn name(&self) -> &'static str {
        "pool-relu-rows"
    }

    fn cpu_fwd(
        &self,
        storage: &candle_core::CpuStorage,
        layout: &candle_core::Layout,
    ) -> Result<(candle_core::CpuStorage, candle_core::Shape)> {
        let (rows, b) = layout.shape().dims2()?;
        let x = match (storage, layout.contiguous_offsets()) {
            (candle_core::CpuStorage::F32(v), Some((o1, o2))) => &v[o1..o2],
            _ => candle_core::bail!("pool-relu-rows needs a contiguous f32 tensor"),
        };
        let n = self.src.len();
        if self
            .src
            .iter()
            .any(|s| s.iter().any(|&r| r as usize >= rows))
        {
            candle_core::bail!("pool-relu-rows: source row out of range");
        }
        let mut out = vec![0f32; (n + 2) * b];
        simd(|| {
            for (dst, src) in out.chunks_exact_mut(b).zip(self.src.iter()) {
                let rows = src.map(|r| &x[r as usize * b..(r as usize + 1) * b]);
                for (j, d) in dst.iter_mut().enumerate() {
                    *d = rows[0][j]
                        .max(rows[1][j])
                        .max(rows[2][j].max(rows[3][j]))
                        .max(0.0);
                }
            }
        });
        out[(n + 1) * b..].fill(1.0);
        Ok((candle_core::CpuStorage::F32(out), (n + 2, b).into()))
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        let (rows, b) = arg.dims2()?;
        let x: Vec<f32> = arg.flatten_all()?.to_vec1()?;
        let g: Vec<f32> = grad_res.flatten_all()?.to_vec1()?;
        let mut ga = vec![0f32; rows * b];
        simd(|| {
            for (gr, src) in g.chunks_exact(b).zip(self.src.iter()) {
                for (j, &gv) in gr.iter().enumerate() {
                    let (r, v) = Self::first_max(&x, b, j, src);
                    if v > 0.0 {
                        ga[r * b + j] += gv;
                    }
                }
            }
        });
        Ok(Some(Tensor::from_vec(ga, (rows, b), arg.device())?))
    }
}
