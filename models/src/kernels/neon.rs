//! [`Neon`]: the kernels of [`super::Kernels`] in `std::arch::aarch64`
//! intrinsics. Each performs [`super::Fused`]'s operations in the same order
//! (a tile's `fmla` by element is its `mul_add`, `fmaxnm` is `f32::max`), so
//! the two give the same bits.

use std::arch::aarch64::{
    float32x4_t, float32x4x4_t, vaddq_f32, vandq_u32, vdupq_n_f32, vdupq_n_u32, vfmaq_n_f32,
    vld1q_f32, vld1q_f32_x4, vmaxnmq_f32, vmaxvq_u32, vmulq_n_f32, vorrq_u32,
    vreinterpretq_u32_f32, vst1q_f32, vst1q_f32_x4,
};

use super::{C1, C4, Kernels, Portable, TILE_C, TILE_P, Tile};

/// The NEON kernels (see the module docs).
pub(crate) struct Neon;

// Every `unsafe` call below runs a `#[target_feature(enable = "neon")]`
// function: NEON is part of the baseline of every target this module is
// compiled for (`target_feature = "neon"`, see `super`).
impl Kernels for Neon {
    #[inline(always)]
    fn conv_tile<const CIN: usize>(
        pad: &[f32],
        base: usize,
        taps: &[usize],
        wt: &[[f32; TILE_C]],
    ) -> Option<Tile> {
        // SAFETY: NEON is enabled for this target (see above).
        unsafe { conv_tile::<CIN>(pad, base, taps, wt) }
    }

    #[inline(always)]
    fn pool_relu(d: &mut [f32], s: [&[f32]; 4]) {
        // SAFETY: NEON is enabled for this target (see above).
        unsafe { pool_relu::<false>(d, s, &[]) }
    }

    #[inline(always)]
    fn pool_bias_relu(d: &mut [f32], s: [&[f32]; 4], bias: &[f32]) {
        // SAFETY: NEON is enabled for this target (see above).
        unsafe { pool_relu::<true>(d, s, bias) }
    }

    #[inline(always)]
    fn scatter(acc: &mut [f32; C1], w: &[[f32; C1]; 3], x: [f32; 3]) {
        // SAFETY: NEON is enabled for this target (see above).
        unsafe { scatter(acc, w, x) }
    }

    #[inline(always)]
    fn bias_relu_add(feat: &mut [f32; C4], px: &[f32; C4], bias: &[f32; C4]) {
        // SAFETY: NEON is enabled for this target (see above).
        unsafe { bias_relu_add(feat, px, bias) }
    }

    #[inline(always)]
    fn any_nonzero(a: &[f32; 8], b: &[f32; 8], c: &[f32; 8]) -> bool {
        // SAFETY: NEON is enabled for this target (see above).
        unsafe { any_nonzero(a, b, c) }
    }
}

/// Four lanes from `v`.
#[inline]
#[target_feature(enable = "neon")]
fn load(v: &[f32; 4]) -> float32x4_t {
    // SAFETY: `v` is four readable f32.
    unsafe { vld1q_f32(v.as_ptr()) }
}

/// `x` into `v`.
#[inline]
#[target_feature(enable = "neon")]
fn store(v: &mut [f32; 4], x: float32x4_t) {
    // SAFETY: `v` is four writable f32.
    unsafe { vst1q_f32(v.as_mut_ptr(), x) }
}

/// [`Kernels::conv_tile`]: the tile's 5 pixels × 4 vectors stay in 20
/// registers over every tap; per tap one 4-vector weight load and 20
/// `fmla` by element.
#[inline]
#[target_feature(enable = "neon")]
fn conv_tile<const CIN: usize>(
    pad: &[f32],
    base: usize,
    taps: &[usize],
    wt: &[[f32; TILE_C]],
) -> Option<Tile> {
    let zero = vdupq_n_f32(0.0);
    let mut acc = [[zero; 4]; TILE_P];
    for (w, &off) in wt.iter().zip(taps) {
        let a = pad.get(base + off..base + off + (TILE_P - 1) * CIN + 1)?;
        // SAFETY: `w` is sixteen readable f32.
        let float32x4x4_t(w0, w1, w2, w3) = unsafe { vld1q_f32_x4(w.as_ptr()) };
        for (p, accp) in acc.iter_mut().enumerate() {
            let ap = a[p * CIN];
            accp[0] = vfmaq_n_f32(accp[0], w0, ap);
            accp[1] = vfmaq_n_f32(accp[1], w1, ap);
            accp[2] = vfmaq_n_f32(accp[2], w2, ap);
            accp[3] = vfmaq_n_f32(accp[3], w3, ap);
        }
    }
    let mut out = [[0f32; TILE_C]; TILE_P];
    for (o, [a0, a1, a2, a3]) in out.iter_mut().zip(acc) {
        // SAFETY: `o` is sixteen writable f32.
        unsafe { vst1q_f32_x4(o.as_mut_ptr(), float32x4x4_t(a0, a1, a2, a3)) };
    }
    Some(out)
}

/// [`Kernels::pool_relu`] (`BIAS` false, `bias` unused) and
/// [`Kernels::pool_bias_relu`], four channels at a time; a tail of fewer
/// than four channels (none in this network) takes the portable loop.
#[inline]
#[target_feature(enable = "neon")]
fn pool_relu<const BIAS: bool>(d: &mut [f32], s: [&[f32]; 4], bias: &[f32]) {
    let [a0, a1, b0, b1] = s.map(|v| v.as_chunks::<4>().0);
    let bias4 = bias.as_chunks::<4>().0;
    let zero = vdupq_n_f32(0.0);
    let mut done = 0;
    for (i, d) in d.as_chunks_mut::<4>().0.iter_mut().enumerate() {
        let (Some(v0), Some(v1), Some(v2), Some(v3)) = (a0.get(i), a1.get(i), b0.get(i), b1.get(i))
        else {
            break;
        };
        let m = vmaxnmq_f32(
            vmaxnmq_f32(load(v0), load(v1)),
            vmaxnmq_f32(load(v2), load(v3)),
        );
        let m = match (BIAS, bias4.get(i)) {
            (false, _) => m,
            (true, Some(b)) => vaddq_f32(m, load(b)),
            (true, None) => break,
        };
        store(d, vmaxnmq_f32(m, zero));
        done += 4;
    }
    let (Some(d), s) = (d.get_mut(done..), s.map(|v| v.get(done..).unwrap_or(&[]))) else {
        return;
    };
    if BIAS {
        Portable::pool_bias_relu(d, s, bias.get(done..).unwrap_or(&[]));
    } else {
        Portable::pool_relu(d, s);
    }
}

/// [`Kernels::scatter`]: two vectors of four channels.
#[inline]
#[target_feature(enable = "neon")]
fn scatter(acc: &mut [f32; C1], w: &[[f32; C1]; 3], x: [f32; 3]) {
    let [w0, w1, w2] = w.each_ref().map(|r| r.as_chunks::<4>().0);
    for (i, a) in acc.as_chunks_mut::<4>().0.iter_mut().enumerate() {
        let (Some(w0), Some(w1), Some(w2)) = (w0.get(i), w1.get(i), w2.get(i)) else {
            return;
        };
        let t = vaddq_f32(
            vaddq_f32(vmulq_n_f32(load(w0), x[0]), vmulq_n_f32(load(w1), x[1])),
            vmulq_n_f32(load(w2), x[2]),
        );
        store(a, vaddq_f32(load(a), t));
    }
}

/// [`Kernels::bias_relu_add`]: sixteen vectors of four channels.
#[inline]
#[target_feature(enable = "neon")]
fn bias_relu_add(feat: &mut [f32; C4], px: &[f32; C4], bias: &[f32; C4]) {
    let zero = vdupq_n_f32(0.0);
    let z = px.as_chunks::<4>().0.iter().zip(bias.as_chunks::<4>().0);
    for (f, (v, b)) in feat.as_chunks_mut::<4>().0.iter_mut().zip(z) {
        let r = vmaxnmq_f32(vaddq_f32(load(v), load(b)), zero);
        store(f, vaddq_f32(load(f), r));
    }
}

/// [`Kernels::any_nonzero`]: the OR of the six vectors' bits without the sign.
#[inline]
#[target_feature(enable = "neon")]
fn any_nonzero(a: &[f32; 8], b: &[f32; 8], c: &[f32; 8]) -> bool {
    let mut bits = vdupq_n_u32(0);
    for v in [a, b, c] {
        for q in v.as_chunks::<4>().0 {
            bits = vorrq_u32(bits, vreinterpretq_u32_f32(load(q)));
        }
    }
    vmaxvq_u32(vandq_u32(bits, vdupq_n_u32(0x7fff_ffff))) != 0
}

#[cfg(test)]
mod tests {
    //! Each NEON kernel gives [`Fused`]'s bits on random data with zeros of
    //! both signs, NaN and infinities mixed in.
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::Fused;
    use super::*;

    /// `n` values in [−2, 2), with ±0, NaN and ±∞ now and then.
    fn values(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
        (0..n)
            .map(|_| match rng.random_range(0..40) {
                0 => 0.0,
                1 => -0.0,
                2 => f32::NAN,
                3 => f32::INFINITY,
                4 => f32::NEG_INFINITY,
                _ => rng.random_range(-2.0..2.0),
            })
            .collect()
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn the_conv_tile_is_fused_s_bit_for_bit() {
        const CIN: usize = 8;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let pad = values(&mut rng, 2000);
        let taps: Vec<usize> = (0..9 * CIN).map(|k| (k * 7) % 900).collect();
        let wt: Vec<[f32; TILE_C]> = (0..9 * CIN)
            .map(|_| values(&mut rng, TILE_C).try_into().unwrap())
            .collect();
        for base in [0, 17, 300] {
            let want = Fused::conv_tile::<CIN>(&pad, base, &taps, &wt).unwrap();
            let got = Neon::conv_tile::<CIN>(&pad, base, &taps, &wt).unwrap();
            assert_eq!(
                bits(want.as_flattened()),
                bits(got.as_flattened()),
                "base {base}"
            );
        }
        // A tap outside the input is refused, not read.
        assert!(Neon::conv_tile::<CIN>(&pad, 1990, &taps, &wt).is_none());
    }

    #[test]
    fn the_element_wise_kernels_are_fused_s_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for n in [8, 16, 32, 6] {
            let s: Vec<Vec<f32>> = (0..5).map(|_| values(&mut rng, n)).collect();
            let src = [&s[0][..], &s[1][..], &s[2][..], &s[3][..]];
            let (mut want, mut got) = (vec![9.0; n], vec![9.0; n]);
            Fused::pool_bias_relu(&mut want, src, &s[4]);
            Neon::pool_bias_relu(&mut got, src, &s[4]);
            assert_eq!(bits(&want), bits(&got), "pool_bias_relu, {n} channels");
            Fused::pool_relu(&mut want, src);
            Neon::pool_relu(&mut got, src);
            assert_eq!(bits(&want), bits(&got), "pool_relu, {n} channels");
        }
        let w: [[f32; C1]; 3] = std::array::from_fn(|_| values(&mut rng, C1).try_into().unwrap());
        let x = [0.5, -1.25, f32::NAN];
        for xs in [x, [0.5, -1.25, 3.0]] {
            let init: [f32; C1] = values(&mut rng, C1).try_into().unwrap();
            let (mut want, mut got) = (init, init);
            Fused::scatter(&mut want, &w, xs);
            Neon::scatter(&mut got, &w, xs);
            assert_eq!(bits(&want), bits(&got), "scatter {xs:?}");
        }
        let px: [f32; C4] = values(&mut rng, C4).try_into().unwrap();
        let bias: [f32; C4] = values(&mut rng, C4).try_into().unwrap();
        let init: [f32; C4] = values(&mut rng, C4).try_into().unwrap();
        let (mut want, mut got) = (init, init);
        Fused::bias_relu_add(&mut want, &px, &bias);
        Neon::bias_relu_add(&mut got, &px, &bias);
        assert_eq!(bits(&want), bits(&got), "bias_relu_add");
    }

    #[test]
    fn any_nonzero_sees_every_value_but_zeros_of_either_sign() {
        let zeros = [0.0f32, -0.0, 0.0, -0.0, 0.0, 0.0, -0.0, 0.0];
        assert!(!Neon::any_nonzero(&zeros, &zeros, &zeros));
        for (i, v) in [1e-45f32, f32::NAN, -3.0, f32::INFINITY]
            .into_iter()
            .enumerate()
        {
            for which in 0..3 {
                let mut m = [zeros; 3];
                m[which][(i * 3 + which) % 8] = v;
                assert!(
                    Neon::any_nonzero(&m[0], &m[1], &m[2]),
                    "{v} in slice {which}"
                );
                assert!(Fused::any_nonzero(&m[0], &m[1], &m[2]));
            }
        }
    }
}
