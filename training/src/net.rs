//! The yaw CNN in candle, twice over the same variables:
//!
//! - [`YawCnn`]: the training model. Activations are kept channel-major with
//!   the batch innermost, `(channel · pixel, batch)`, plus one trailing zero
//!   row. The first convolution, its ReLU and max-pool are one op over the
//!   lit pixels of each image (the image is sparse; see `conv1_pool`), with
//!   no gradient for the input image. Each later convolution is a gather of
//!   precomputed rows (`index_select`, index tensor built once per layer)
//!   into an im2col matrix `(9·C_in, pixels · batch)` followed by one
//!   `matmul`; max-pool + ReLU is one row op. Backward is therefore matmul +
//!   `index_add` over whole batch rows, with no `conv_transpose2d`.
//! - [`ReferenceCnn`]: the same network with candle's built-in `conv2d` and
//!   `max_pool2d` on NCHW input, kept as the reference (and the "before"
//!   training speed).
//!
//! Both read the variables named in [`tunnel_models::arch`] from a `VarMap`, and both
//! return the normalised output (ψd / `output_scale_rad`), one per image.

use std::sync::Arc;

use candle_core::{DType, Device, Module, Result, Tensor};
use candle_nn::{Conv2d, Conv2dConfig, Linear, VarBuilder, VarMap};
use tunnel_tasks::raster::{IMAGE_CHANNELS, IMAGE_HEIGHT, IMAGE_LEN, IMAGE_WIDTH};

mod conv1_pool;
mod conv_gather;
mod matmul;
#[cfg(test)]
mod pool_relu;

use conv_gather::{ConvGather, Epilogue};
use conv1_pool::Conv1PoolRelu;

use tunnel_models::arch::{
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

const _: () = assert!(CONV_CHANNELS[0] == conv1_pool::CIN && CONV_CHANNELS[1] == conv1_pool::COUT);

/// Which ops [`YawCnn`] builds its convolutions from.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Ops {
    /// [`Conv1PoolRelu`] over the lit pixels, then [`ConvGather`] (training).
    Fused,
    /// candle's `index_select` + `matmul` and a pooling op for every
    /// convolution (the test reference for the fused ops).
    #[cfg(test)]
    Candle,
}

/// The training model (see the module docs).
pub struct YawCnn {
    /// `(out, 9·in)` views of the weight variables.
    conv_w: Vec<Tensor>,
    /// `(out, 1)` views of the bias variables.
    conv_b: Vec<Tensor>,
    /// Per convolution, the source row of every im2col row.
    conv_rows: Vec<Arc<Vec<u32>>>,
    /// Per max-pool, the four source rows of every output row.
    pool_rows: Vec<Arc<Vec<[u32; 4]>>>,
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
            conv_rows: Vec::new(),
            pool_rows: Vec::new(),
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
            s.conv_rows.push(Arc::new(conv_gather_index(cin, h, w)));
            if i < 3 {
                s.pool_rows.push(Arc::new(pool_source_rows(cout, h, w)));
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
        self.forward_with(x, Ops::Fused)
    }

    fn forward_with(&self, x: &Tensor, ops: Ops) -> Result<Tensor> {
        let b = x.dim(1)?;
        let mut x = x.clone();
        for i in 0..4 {
            let (cin, cout) = (CONV_CHANNELS[i], CONV_CHANNELS[i + 1]);
            let (h, w) = CONV_INPUT_HW[i];
            // Built per call: the variables change under the optimizer.
            let w_ext = Tensor::cat(&[&self.conv_w[i], &self.conv_b[i]], 1)?;
            x = match ops {
                Ops::Fused if i == 0 => x.apply_op2(&w_ext, Conv1PoolRelu::new(h, w))?,
                Ops::Fused => {
                    let epilogue = match self.pool_rows.get(i) {
                        Some(rows) => Epilogue::PoolRelu(rows.clone()),
                        None => Epilogue::ReluMean,
                    };
                    let rows = self.conv_rows[i].clone();
                    x.apply_op2(&w_ext, ConvGather::new(cin, cout, h * w, rows, epilogue))?
                }
                #[cfg(test)]
                Ops::Candle => self.candle_layer(i, &x, &w_ext)?,
            };
        }
        for i in 0..4 {
            let z = self.lin_w[i].matmul(&x)?.broadcast_add(&self.lin_b[i])?;
            x = if i < 3 { z.relu()? } else { z };
        }
        x.reshape(b)
    }
}

#[cfg(test)]
impl YawCnn {
    /// Layer `i` from candle ops: `index_select` + `matmul`, then
    /// [`pool_relu::PoolRelu`] or ReLU + mean.
    fn candle_layer(&self, i: usize, x: &Tensor, w_ext: &Tensor) -> Result<Tensor> {
        let b = x.dim(1)?;
        let (cin, cout) = (CONV_CHANNELS[i], CONV_CHANNELS[i + 1]);
        let (h, w) = CONV_INPUT_HW[i];
        let p = h * w;
        let idx = Tensor::from_vec(
            self.conv_rows[i].to_vec(),
            self.conv_rows[i].len(),
            x.device(),
        )?;
        let y = w_ext.matmul(&x.index_select(&idx, 0)?.reshape((cin * 9 + 1, p * b))?)?;
        match self.pool_rows.get(i) {
            Some(rows) => y
                .reshape((cout * p, b))?
                .apply_op1(pool_relu::PoolRelu { src: rows.clone() }),
            None => y.relu()?.reshape((cout, p, b))?.mean(1),
        }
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
    use tunnel_models::testutil::random_sparse_image;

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

    /// The fused ops against candle's own (gather + matmul + `PoolRelu` for
    /// every layer): same outputs and the same gradient for every variable,
    /// on images with lit corner and edge pixels (every tap's bounds) and on
    /// an empty image.
    #[test]
    fn fused_ops_match_candle_ops() {
        let vm = init_varmap(5).unwrap();
        let net = YawCnn::new(&vm).unwrap();
        let mut imgs: Vec<Vec<f32>> = (20..37).map(|s| random_sparse_image(s, 700)).collect();
        let plane = IMAGE_HEIGHT * IMAGE_WIDTH;
        let mut edges = vec![0f32; IMAGE_LEN];
        for (i, p) in [
            0,
            IMAGE_WIDTH - 1,
            plane - IMAGE_WIDTH,
            plane - 1,
            5,
            plane - 7,
            3 * IMAGE_WIDTH,
        ]
        .into_iter()
        .enumerate()
        {
            for c in 0..IMAGE_CHANNELS {
                edges[c * plane + p] = 0.3 + 0.1 * (i + c) as f32;
            }
        }
        imgs.push(edges);
        imgs.push(vec![0f32; IMAGE_LEN]);
        let refs: Vec<&[f32]> = imgs.iter().map(|v| v.as_slice()).collect();
        let x = batch_chwn(&refs, &Normalisation::default()).unwrap();
        let sparse = net.forward_with(&x, Ops::Fused).unwrap();
        let dense = net.forward_with(&x, Ops::Candle).unwrap();
        let (a, b): (Vec<f32>, Vec<f32>) = (sparse.to_vec1().unwrap(), dense.to_vec1().unwrap());
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-5, "{x} vs {y}");
        }
        // A weighted loss so that every sample's gradient matters.
        let wts = Tensor::from_vec(
            (0..imgs.len())
                .map(|i| 1.0 + i as f32 * 0.1)
                .collect::<Vec<f32>>(),
            imgs.len(),
            &Device::Cpu,
        )
        .unwrap();
        let grads = |y: Tensor| (y * &wts).unwrap().sum_all().unwrap().backward().unwrap();
        let (gs, gd) = (grads(sparse), grads(dense));
        let data = vm.data().lock().unwrap();
        for (name, var) in data.iter() {
            let of = |g: &candle_core::backprop::GradStore| -> Vec<f32> {
                let t = g.get(var.as_tensor()).unwrap();
                t.flatten_all().unwrap().to_vec1().unwrap()
            };
            let (g1, g2) = (of(&gs), of(&gd));
            let scale = g2.iter().fold(0f32, |m, v| m.max(v.abs()));
            assert!(scale > 0.0, "{name}: zero gradient");
            for (u, v) in g1.iter().zip(&g2) {
                assert!(
                    (u - v).abs() <= 1e-4 * scale,
                    "{name}: {u} vs {v} (scale {scale})"
                );
            }
        }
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
