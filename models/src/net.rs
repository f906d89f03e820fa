//! The yaw CNN in candle, twice over the same variables:
//!
//! - [`YawCnn`]: the training model. Activations are kept channel-major with
//!   the batch innermost, `(channel · pixel, batch)`, plus one trailing zero
//!   row. Each convolution is a gather of precomputed rows (`index_select`,
//!   index tensor built once per layer) into an im2col matrix
//!   `(9·C_in, pixels · batch)` followed by one `matmul`; max-pooling is four
//!   gathers and `maximum`. Backward is therefore matmul + `index_add` over
//!   whole batch rows, with no `conv_transpose2d` and no gradient for the
//!   input image.
//! - [`ReferenceCnn`]: the same network with candle's built-in `conv2d` and
//!   `max_pool2d` on NCHW input, kept as the reference (and the "before"
//!   training speed).
//!
//! Both read the variables named in [`crate::arch`] from a `VarMap`, and both
//! return the normalised output (ψd / `output_scale_rad`), one per image.

use candle_core::{DType, Device, Module, Result, Tensor};
use candle_nn::{Conv2d, Conv2dConfig, Linear, VarBuilder, VarMap};
use tunnel_tasks::raster::{IMAGE_CHANNELS, IMAGE_HEIGHT, IMAGE_LEN, IMAGE_WIDTH};

use crate::arch::{
    CONV_CHANNELS, CONV_INPUT_HW, CONV_NAMES, LINEAR_NAMES, MLP_WIDTHS, Normalisation,
};

/// Rows of the gathered im2col matrix of one 3×3, padding-1 convolution over
/// an `h`×`w` input with `cin` channels laid out as rows `c·h·w + y·w + x`
/// (row `cin·h·w` must be zero, row `cin·h·w + 1` one): row `j·h·w + p` with
/// `j = c·9 + ky·3 + kx`, then `h·w` rows of ones (the bias column).
fn conv_gather_index(cin: usize, h: usize, w: usize) -> Vec<u32> {
    let p_len = h * w;
    let zero = (cin * p_len) as u32;
    let mut idx = Vec::with_capacity((cin * 9 + 1) * p_len);
    for c in 0..cin {
        for k in 0..9 {
            let (dy, dx) = ((k / 3) as isize - 1, (k % 3) as isize - 1);
            for y in 0..h as isize {
                for x in 0..w as isize {
                    let (yy, xx) = (y + dy, x + dx);
                    if yy < 0 || xx < 0 || yy >= h as isize || xx >= w as isize {
                        idx.push(zero);
                    } else {
                        idx.push((c * p_len) as u32 + (yy as usize * w + xx as usize) as u32);
                    }
                }
            }
        }
    }
    idx.extend(std::iter::repeat_n(zero + 1, p_len));
    idx
}

/// For each output row of a 2×2, stride-2 max-pool (floor) over `c` channels
/// of `h`×`w`, its four source rows.
fn pool_source_rows(c: usize, h: usize, w: usize) -> Vec<[u32; 4]> {
    let (ho, wo) = (h / 2, w / 2);
    let mut idx = Vec::with_capacity(c * ho * wo);
    for ch in 0..c {
        for y in 0..ho {
            for x in 0..wo {
                let r = (ch * h * w + 2 * y * w + 2 * x) as u32;
                let w = w as u32;
                idx.push([r, r + 1, r + w, r + w + 1]);
            }
        }
    }
    idx
}

/// ReLU(max-pool 2×2) over rows of batch-innermost activations, as one
/// candle op: input `(rows_in, B)`, output `(N + 2, B)` with the two trailing
/// rows zero and one (padding and bias rows of the next gather). The backward
/// pass routes each gradient to the first maximal source (if positive).
struct PoolRelu {
    src: std::sync::Arc<Vec<[u32; 4]>>,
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

/// The first convolution as one candle op over batch-innermost rows:
/// inputs `x (cin·h·w + 2, B)` (rows `c·h·w + p`, then zero and one rows) and
/// `w (cout, 9·cin + 1)` (weights then bias); output `(cout·h·w, B)`. Every
/// step is a 64-wide row operation (fast without any im2col tensor), and the
/// backward pass returns only the weight gradient: the input image needs none.
struct Conv1Rows {
    cin: usize,
    cout: usize,
    h: usize,
    w: usize,
}

impl Conv1Rows {
    /// Calls `f(k, c, q, src_row)` for every tap: output pixel `q`, input row.
    #[inline(always)]
    fn for_each_tap(&self, mut f: impl FnMut(usize, usize, usize, usize)) {
        let (h, w) = (self.h as isize, self.w as isize);
        for c in 0..self.cin {
            for k in 0..9 {
                let (dy, dx) = ((k / 3) as isize - 1, (k % 3) as isize - 1);
                for y in 0..h {
                    let yy = y + dy;
                    if yy < 0 || yy >= h {
                        continue;
                    }
                    for x in 0..w {
                        let xx = x + dx;
                        if xx < 0 || xx >= w {
                            continue;
                        }
                        let src = c * self.h * self.w + (yy * w + xx) as usize;
                        f(k, c, (y * w + x) as usize, src);
                    }
                }
            }
        }
    }
}

/// Runs `f` compiled for AVX2 + FMA when the CPU has them (the closure is
/// inlined into the feature-enabled frame), else as is.
#[inline(always)]
fn simd<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2,fma")]
        fn avx2<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports the enabled features (checked above).
            return unsafe { avx2(f) };
        }
    }
    f()
}

fn f32_slice<'a>(s: &'a candle_core::CpuStorage, l: &candle_core::Layout) -> Result<&'a [f32]> {
    match (s, l.contiguous_offsets()) {
        (candle_core::CpuStorage::F32(v), Some((a, b))) => Ok(&v[a..b]),
        _ => candle_core::bail!("expected a contiguous f32 tensor"),
    }
}

impl candle_core::CustomOp2 for Conv1Rows {
    fn name(&self) -> &'static str {
        "conv1-rows"
    }

    fn cpu_fwd(
        &self,
        s1: &candle_core::CpuStorage,
        l1: &candle_core::Layout,
        s2: &candle_core::CpuStorage,
        l2: &candle_core::Layout,
    ) -> Result<(candle_core::CpuStorage, candle_core::Shape)> {
        let (rows, b) = l1.shape().dims2()?;
        let p = self.h * self.w;
        let k9 = 9 * self.cin + 1;
        if rows < self.cin * p || l2.shape().dims2()? != (self.cout, k9) {
            candle_core::bail!("conv1-rows: bad shapes {:?} {:?}", l1.shape(), l2.shape());
        }
        let (x, wt) = (f32_slice(s1, l1)?, f32_slice(s2, l2)?);
        let mut out = vec![0f32; self.cout * p * b];
        for o in 0..self.cout {
            let bias = wt[o * k9 + k9 - 1];
            out[o * p * b..(o + 1) * p * b].fill(bias);
        }
        simd(|| {
            self.for_each_tap(|k, c, q, src| {
                let xr = &x[src * b..(src + 1) * b];
                for o in 0..self.cout {
                    let wv = wt[o * k9 + c * 9 + k];
                    let dst = &mut out[(o * p + q) * b..(o * p + q + 1) * b];
                    for (d, v) in dst.iter_mut().zip(xr) {
                        *d += wv * v;
                    }
                }
            })
        });
        Ok((candle_core::CpuStorage::F32(out), (self.cout * p, b).into()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let b = x.dim(1)?;
        let p = self.h * self.w;
        let k9 = 9 * self.cin + 1;
        let xv: Vec<f32> = x.flatten_all()?.to_vec1()?;
        let g: Vec<f32> = grad.flatten_all()?.to_vec1()?;
        // One accumulator lane per batch column (vectorises); summed at the end.
        let mut lanes = vec![0f32; self.cout * k9 * b];
        simd(|| {
            self.for_each_tap(|k, c, q, src| {
                let xr = &xv[src * b..(src + 1) * b];
                for o in 0..self.cout {
                    let gr = &g[(o * p + q) * b..(o * p + q + 1) * b];
                    let acc = &mut lanes[(o * k9 + c * 9 + k) * b..(o * k9 + c * 9 + k + 1) * b];
                    for ((a, gv), xv) in acc.iter_mut().zip(gr).zip(xr) {
                        *a += gv * xv;
                    }
                }
            })
        });
        for o in 0..self.cout {
            let acc = &mut lanes[(o * k9 + k9 - 1) * b..(o * k9 + k9) * b];
            for gr in g[o * p * b..(o + 1) * p * b].chunks_exact(b) {
                for (a, gv) in acc.iter_mut().zip(gr) {
                    *a += gv;
                }
            }
        }
        let gw: Vec<f32> = lanes.chunks_exact(b).map(|l| l.iter().sum()).collect();
        Ok((
            None,
            Some(Tensor::from_vec(gw, (self.cout, k9), w.device())?),
        ))
    }
}

/// The training model (see the module docs).
pub struct YawCnn {
    /// `(out, 9·in)` views of the weight variables.
    conv_w: Vec<Tensor>,
    /// `(out, 1)` views of the bias variables.
    conv_b: Vec<Tensor>,
    conv_idx: Vec<Tensor>,
    pools: Vec<PoolRelu>,
    lin_w: Vec<Tensor>,
    lin_b: Vec<Tensor>,
}

impl YawCnn {
    /// Builds the model over the variables of `vm` (created there if absent)
    /// and precomputes the gather index tensors.
    pub fn new(vm: &VarMap) -> Result<Self> {
        let dev = Device::Cpu;
        let vb = VarBuilder::from_varmap(vm, DType::F32, &dev);
        let mut s = Self {
            conv_w: Vec::new(),
            conv_b: Vec::new(),
            conv_idx: Vec::new(),
            pools: Vec::new(),
            lin_w: Vec::new(),
            lin_b: Vec::new(),
        };
        for (i, name) in CONV_NAMES.iter().enumerate() {
            let (cin, cout) = (CONV_CHANNELS[i], CONV_CHANNELS[i + 1]);
            let (h, w) = CONV_INPUT_HW[i];
            let vbl = vb.pp(*name);
            let wt = vbl.get((cout, cin, 3, 3), "weight")?;
            s.conv_w.push(wt.reshape((cout, cin * 9))?);
            s.conv_b.push(vbl.get(cout, "bias")?.reshape((cout, 1))?);
            let idx = conv_gather_index(cin, h, w);
            let n = idx.len();
            s.conv_idx.push(Tensor::from_vec(idx, n, &dev)?);
            if i < 3 {
                s.pools.push(PoolRelu {
                    src: std::sync::Arc::new(pool_source_rows(cout, h, w)),
                });
            }
        }
        for (i, name) in LINEAR_NAMES.iter().enumerate() {
            let (fin, fout) = (MLP_WIDTHS[i], MLP_WIDTHS[i + 1]);
            let vbl = vb.pp(*name);
            s.lin_w.push(vbl.get((fout, fin), "weight")?);
            s.lin_b.push(vbl.get(fout, "bias")?.reshape((fout, 1))?);
        }
        Ok(s)
    }

    /// Forward pass on a batch made by [`batch_chwn`]: `(C·H·W + 2, B)` →
    /// normalised outputs `(B,)`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let b = x.dim(1)?;
        let mut x = x.clone();
        for i in 0..4 {
            let (cin, cout) = (CONV_CHANNELS[i], CONV_CHANNELS[i + 1]);
            let (h, w) = CONV_INPUT_HW[i];
            let p = h * w;
            // Built per call: the variables change under the optimizer.
            let w_ext = Tensor::cat(&[&self.conv_w[i], &self.conv_b[i]], 1)?;
            let y = if i == 0 {
                x.apply_op2(&w_ext, Conv1Rows { cin, cout, h, w })?
                    .reshape((cout, p * b))?
            } else {
                let col = x
                    .index_select(&self.conv_idx[i], 0)?
                    .reshape((cin * 9 + 1, p * b))?;
                w_ext.matmul(&col)?
            };
            x = if i < 3 {
                y.reshape((cout * p, b))?.apply_op1(PoolRelu {
                    src: self.pools[i].src.clone(),
                })?
            } else {
                y.relu()?.reshape((cout, p, b))?.mean(1)?
            };
        }
        for i in 0..4 {
            let z = self.lin_w[i].matmul(&x)?.broadcast_add(&self.lin_b[i])?;
            x = if i < 3 { z.relu()? } else { z };
        }
        x.reshape(b)
    }
}

/// Packs images (CHW, [`IMAGE_LEN`] values each) into the `(C·H·W + 2, B)`
/// layout of [`YawCnn::forward`], scaling each channel by
/// `norm.input_scale`; the two last rows are zero and one.
pub fn batch_chwn(images: &[&[f32]], norm: &Normalisation) -> Result<Tensor> {
    let b = images.len();
    let mut data = vec![0f32; (IMAGE_LEN + 2) * b];
    data[(IMAGE_LEN + 1) * b..].fill(1.0);
    let plane = IMAGE_HEIGHT * IMAGE_WIDTH;
    for (j, img) in images.iter().enumerate() {
        if img.len() != IMAGE_LEN {
            return Err(candle_core::Error::Msg(format!(
                "image {j} has {} values, expected {IMAGE_LEN}",
                img.len()
            )));
        }
        for (r, &v) in img.iter().enumerate() {
            if v != 0.0 {
                data[r * b + j] = v * norm.input_scale[r / plane];
            }
        }
    }
    Tensor::from_vec(data, (IMAGE_LEN + 2, b), &Device::Cpu)
}

/// Packs images (CHW) into the NCHW tensor of [`ReferenceCnn::forward`],
/// scaling each channel by `norm.input_scale`.
pub fn batch_nchw(images: &[&[f32]], norm: &Normalisation) -> Result<Tensor> {
    let b = images.len();
    let plane = IMAGE_HEIGHT * IMAGE_WIDTH;
    let mut data = Vec::with_capacity(IMAGE_LEN * b);
    for (j, img) in images.iter().enumerate() {
        if img.len() != IMAGE_LEN {
            return Err(candle_core::Error::Msg(format!(
                "image {j} has {} values, expected {IMAGE_LEN}",
                img.len()
            )));
        }
        data.extend(
            img.iter()
                .enumerate()
                .map(|(r, &v)| v * norm.input_scale[r / plane]),
        );
    }
    Tensor::from_vec(
        data,
        (b, IMAGE_CHANNELS, IMAGE_HEIGHT, IMAGE_WIDTH),
        &Device::Cpu,
    )
}

/// The reference model: candle's built-in `conv2d` / `max_pool2d` on NCHW.
pub struct ReferenceCnn {
    convs: Vec<Conv2d>,
    linears: Vec<Linear>,
}

impl ReferenceCnn {
    /// Builds the model over the variables of `vm` (created there if absent).
    pub fn new(vm: &VarMap) -> Result<Self> {
        let vb = VarBuilder::from_varmap(vm, DType::F32, &Device::Cpu);
        Self::from_var_builder(&vb)
    }

    /// Builds the model from any `VarBuilder` (e.g. over loaded safetensors).
    pub fn from_var_builder(vb: &VarBuilder) -> Result<Self> {
        let cfg = Conv2dConfig {
            padding: 1,
            ..Default::default()
        };
        let mut convs = Vec::with_capacity(4);
        for (i, name) in CONV_NAMES.iter().enumerate() {
            convs.push(candle_nn::conv2d(
                CONV_CHANNELS[i],
                CONV_CHANNELS[i + 1],
                3,
                cfg,
                vb.pp(*name),
            )?);
        }
        let mut linears = Vec::with_capacity(4);
        for (i, name) in LINEAR_NAMES.iter().enumerate() {
            linears.push(candle_nn::linear(
                MLP_WIDTHS[i],
                MLP_WIDTHS[i + 1],
                vb.pp(*name),
            )?);
        }
        Ok(Self { convs, linears })
    }

    /// Forward pass on `(B, 3, 60, 80)` → normalised outputs `(B,)`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let b = x.dim(0)?;
        let mut x = x.clone();
        for (i, conv) in self.convs.iter().enumerate() {
            x = conv.forward(&x)?.relu()?;
            if i < 3 {
                x = x.max_pool2d(2)?;
            }
        }
        let mut x = x.mean((2, 3))?;
        for (i, lin) in self.linears.iter().enumerate() {
            x = lin.forward(&x)?;
            if i < 3 {
                x = x.relu()?;
            }
        }
        x.reshape(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::init::init_varmap;
    use crate::testutil::random_sparse_image;

    #[test]
    fn fast_and_reference_forward_agree() {
        let vm = init_varmap(3).unwrap();
        let fast = YawCnn::new(&vm).unwrap();
        let reference = ReferenceCnn::new(&vm).unwrap();
        let imgs: Vec<Vec<f32>> = (0..5).map(|s| random_sparse_image(s, 720)).collect();
        let refs: Vec<&[f32]> = imgs.iter().map(|v| v.as_slice()).collect();
        let norm = Normalisation {
            input_scale: [1.0, 2.0, 0.5],
            output_scale_rad: 1.0,
        };
        let a: Vec<f32> = fast
            .forward(&batch_chwn(&refs, &norm).unwrap())
            .unwrap()
            .to_vec1()
            .unwrap();
        let b: Vec<f32> = reference
            .forward(&batch_nchw(&refs, &norm).unwrap())
            .unwrap()
            .to_vec1()
            .unwrap();
        assert_eq!(a.len(), 5);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-4, "{x} vs {y}");
        }
        // Different images give different outputs (the test is not vacuous).
        assert!((a[0] - a[1]).abs() > 1e-6);
    }

    /// Central finite differences of the summed output against the analytic
    /// gradient of the gather model. (candle 0.11's `max_pool2d` backward
    /// scales the gradient by count/4 instead of 1/count, so the reference
    /// model's gradient is not a valid yardstick.)
    #[test]
    fn gradients_match_finite_differences() {
        let vm = init_varmap(4).unwrap();
        let fast = YawCnn::new(&vm).unwrap();
        let imgs: Vec<Vec<f32>> = (10..13).map(|s| random_sparse_image(s, 900)).collect();
        let refs: Vec<&[f32]> = imgs.iter().map(|v| v.as_slice()).collect();
        let x = batch_chwn(&refs, &Normalisation::default()).unwrap();
        let f = || -> f64 {
            fast.forward(&x)
                .unwrap()
                .to_dtype(DType::F64)
                .unwrap()
                .sum_all()
                .unwrap()
                .to_scalar()
                .unwrap()
        };
        let grads = fast
            .forward(&x)
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        let data = vm.data().lock().unwrap();
        let mut checked = 0;
        for name in [
            "c1.weight",
            "c2.weight",
            "c3.bias",
            "c4.weight",
            "l1.weight",
            "l3.bias",
        ] {
            let var = &data[name];
            let g: Vec<f32> = grads
                .get(var.as_tensor())
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1()
                .unwrap();
            // The entry with the largest gradient.
            let (k, &gk) = g
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
                .unwrap();
            let orig = var.as_tensor().copy().unwrap();
            let shape = orig.dims().to_vec();
            let mut vals: Vec<f32> = orig.flatten_all().unwrap().to_vec1().unwrap();
            let eps = 1e-2f32;
            vals[k] += eps;
            var.set(&Tensor::from_vec(vals.clone(), shape.as_slice(), &Device::Cpu).unwrap())
                .unwrap();
            let fp = f();
            vals[k] -= 2.0 * eps;
            var.set(&Tensor::from_vec(vals, shape.as_slice(), &Device::Cpu).unwrap())
                .unwrap();
            let fm = f();
            var.set(&orig).unwrap();
            let num = (fp - fm) / (2.0 * eps as f64);
            assert!(gk.abs() > 1e-5, "{name}: vanishing gradient");
            assert!(
                (num - gk as f64).abs() < 0.05 * (gk.abs() as f64) + 1e-5,
                "{name}[{k}]: analytic {gk} vs numeric {num}"
            );
            checked += 1;
        }
        assert_eq!(checked, 6);
    }
}
