//! A checked, safe front to the `gemm` crate's matrix product (the kernel
//! candle's own `matmul` runs on), for the fused training ops that multiply
//! buffers they own instead of candle tensors.

use candle_core::Result;

/// A row-major `rows × cols` matrix in `data`, or its transpose when
/// `transposed` (then `data` holds the `cols × rows` matrix row-major).
#[derive(Clone, Copy)]
pub(super) struct View<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
    pub transposed: bool,
}

impl View<'_> {
    /// (row stride, column stride) in elements.
    fn strides(&self) -> (isize, isize) {
        if self.transposed {
            (1, self.rows as isize)
        } else {
            (self.cols as isize, 1)
        }
    }
}

/// `dst (a.rows × b.cols, row-major) = a · b`, on rayon's threads.
pub(super) fn matmul(a: View<'_>, b: View<'_>, dst: &mut [f32]) -> Result<()> {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    if b.rows != k
        || a.data.len() < m * k
        || b.data.len() < k * n
        || dst.len() < m * n
        || m == 0
        || n == 0
        || k == 0
    {
        candle_core::bail!(
            "matmul: ({m}×{k}, {} values) · ({}×{n}, {} values) into {} values",
            a.data.len(),
            b.rows,
            b.data.len(),
            dst.len()
        );
    }
    let ((a_rs, a_cs), (b_rs, b_cs)) = (a.strides(), b.strides());
    let threads = rayon::current_num_threads();
    let parallelism = if threads > 1 {
        gemm::Parallelism::Rayon(threads)
    } else {
        gemm::Parallelism::None
    };
    // SAFETY: the checks above make every element the strides address lie
    // inside `a.data`, `b.data` and `dst` (row-major extents m·k, k·n, m·n),
    // `dst` is borrowed mutably and does not alias the inputs.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            false,
            a.data.as_ptr(),
            a_cs,
            a_rs,
            b.data.as_ptr(),
            b_cs,
            b_rs,
            0.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: View<'_>, b: View<'_>) -> Vec<f32> {
        let at = |i: usize, j: usize, v: &View<'_>| {
            let (rs, cs) = v.strides();
            v.data[i * rs as usize + j * cs as usize]
        };
        let mut out = vec![0f32; a.rows * b.cols];
        for i in 0..a.rows {
            for j in 0..b.cols {
                out[i * b.cols + j] = (0..a.cols).map(|l| at(i, l, &a) * at(l, j, &b)).sum();
            }
        }
        out
    }

    #[test]
    fn all_transpose_combinations_match_the_naive_product() {
        let (m, k, n) = (5, 7, 3);
        let x: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let y: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
        for (ta, tb) in [(false, false), (true, false), (false, true), (true, true)] {
            let a = View {
                data: &x,
                rows: m,
                cols: k,
                transposed: ta,
            };
            let b = View {
                data: &y,
                rows: k,
                cols: n,
                transposed: tb,
            };
            let mut d = vec![f32::NAN; m * n];
            matmul(a, b, &mut d).unwrap();
            for (u, v) in d.iter().zip(naive(a, b)) {
                assert!((u - v).abs() < 1e-5, "{ta} {tb}: {u} vs {v}");
            }
        }
    }

    #[test]
    fn mismatched_shapes_are_errors() {
        let x = vec![0f32; 6];
        let a = View {
            data: &x,
            rows: 2,
            cols: 3,
            transposed: false,
        };
        let b = View {
            data: &x,
            rows: 2,
            cols: 3,
            transposed: false,
        };
        assert!(matmul(a, b, &mut [0f32; 9]).is_err());
        let b = View {
            data: &x,
            rows: 3,
            cols: 2,
            transposed: false,
        };
        assert!(matmul(a, b, &mut [0f32; 3]).is_err());
        assert!(matmul(a, b, &mut [0f32; 4]).is_ok());
    }
}
