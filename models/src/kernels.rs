//! The inner loops of [`crate::YawNet`]'s forward pass, once per code path.
//!
//! The forward pass ([`crate::infer`]) decides *what* to compute (which
//! register tiles, which pooled pixels); a [`Kernels`] implementation computes
//! one piece of it:
//! - [`Kernels::conv_tile`]: one register tile of a direct 3×3 convolution,
//!   [`TILE_P`] pixels × [`TILE_C`] output channels over the 9·CIN taps;
//! - [`Kernels::pool_relu`], [`Kernels::pool_bias_relu`]: 2×2 max-pool
//!   (+ bias) + ReLU of one pooled pixel;
//! - [`Kernels::scatter`]: one lit input pixel's 3 channels into one conv1
//!   output pixel;
//! - [`Kernels::bias_relu_add`]: one pixel of conv4 into the global average pool;
//! - [`Kernels::any_nonzero`]: whether 8 pixels of the 3 channels are lit.
//!
//! Three implementations:
//! - [`Portable`]: plain Rust, separate multiply and add (what the compiler
//!   vectorises for the target's baseline: SSE2 on x86_64, NEON on aarch64);
//! - [`Fused`]: the same loops with fused multiply-adds in the convolution
//!   tiles; on x86_64 the forward pass compiles them for AVX2 + FMA (8-lane
//!   `vfmadd`);
//! - `Neon` (aarch64 only): `std::arch::aarch64` intrinsics, 4-lane `fmla` by
//!   element in the tiles (a tile is 5 × 4 vector accumulators, 20 of the 32
//!   NEON registers), `fmaxnm` pools. It performs the operations of [`Fused`]
//!   in the same order, so both give the same bits.
//!
//! Which path runs is a [`CodePath`]: the fastest the CPU has, or the portable
//! one when `TUNNEL_CNN_PATH=portable` is set.
//!
//! ```
//! use tunnel_models::CodePath;
//!
//! let best = CodePath::detect();
//! assert!(best.available() && CodePath::Portable.available());
//! assert_eq!(CodePath::from_name(best.name()), Some(best));
//! ```

/// Output channels of one register tile of the direct convolution (two
/// 8-lane or four 4-lane vectors).
pub(crate) const TILE_C: usize = 16;
/// Consecutive output pixels (of one row) of one register tile; every conv
/// width (40, 20, 10) is a multiple of it.
pub(crate) const TILE_P: usize = 5;
/// Channels of conv1's output.
pub(crate) const C1: usize = crate::arch::CONV_CHANNELS[1];
/// Channels of conv4's output (the global average pool's width).
pub(crate) const C4: usize = crate::arch::CONV_CHANNELS[4];

/// One register tile's accumulators: [`TILE_P`] pixels × [`TILE_C`] channels.
pub(crate) type Tile = [[f32; TILE_C]; TILE_P];

/// The environment variable that forces [`CodePath::Portable`] (value `portable`).
pub const PATH_ENV: &str = "TUNNEL_CNN_PATH";

/// The code paths of the forward pass (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CodePath {
    /// Plain Rust, separate multiply and add; any CPU.
    Portable,
    /// x86_64 with AVX2 and FMA: fused 8-lane multiply-adds.
    Avx2Fma,
    /// aarch64 NEON intrinsics: fused 4-lane multiply-adds.
    Neon,
}

impl CodePath {
    /// Every path, portable first.
    pub const ALL: [CodePath; 3] = [CodePath::Portable, CodePath::Avx2Fma, CodePath::Neon];

    /// The path [`crate::YawNet::new`] takes: [`CodePath::Portable`] when the
    /// environment variable [`PATH_ENV`] is `portable`, else the fastest this
    /// CPU has.
    pub fn detect() -> Self {
        if std::env::var(PATH_ENV).is_ok_and(|v| v == "portable") {
            return CodePath::Portable;
        }
        Self::ALL
            .into_iter()
            .rev()
            .find(|p| p.available())
            .unwrap_or(CodePath::Portable)
    }

    /// Whether this CPU can run the path.
    pub fn available(self) -> bool {
        match self {
            CodePath::Portable => true,
            CodePath::Avx2Fma => cpu_has_avx2_fma(),
            CodePath::Neon => cfg!(all(target_arch = "aarch64", target_feature = "neon")),
        }
    }

    /// The path's name: `portable`, `avx2-fma` or `neon`.
    pub fn name(self) -> &'static str {
        match self {
            CodePath::Portable => "portable",
            CodePath::Avx2Fma => "avx2-fma",
            CodePath::Neon => "neon",
        }
    }

    /// The path named `name` (see [`CodePath::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// Whether the CPU has AVX2 and FMA.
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

/// The inner loops of one code path (see the module docs). Every method is
/// bounded by its arguments' lengths, never allocates and never panics.
pub(crate) trait Kernels {
    /// The tile whose top-left tap reads `pad[base]`: for every tap `k`
    /// (weights `wt[k]`, input offset `taps[k]`) and pixel `p`, the tile's
    /// row `p` accumulates `pad[base + taps[k] + p·CIN] · wt[k]`, in tap
    /// order. `None` when a tap reads outside `pad`.
    fn conv_tile<const CIN: usize>(
        pad: &[f32],
        base: usize,
        taps: &[usize],
        wt: &[[f32; TILE_C]],
    ) -> Option<Tile>;

    /// `d = max(max(max(s0, s1), max(s2, s3)), 0)`, element by element over
    /// the shortest of the slices.
    fn pool_relu(d: &mut [f32], s: [&[f32]; 4]);

    /// `d = max(max(max(s0, s1), max(s2, s3)) + bias, 0)`, element by
    /// element over the shortest of the slices.
    fn pool_bias_relu(d: &mut [f32], s: [&[f32]; 4], bias: &[f32]);

    /// `acc += w[0]·x[0] + w[1]·x[1] + w[2]·x[2]` (left to right, unfused).
    fn scatter(acc: &mut [f32; C1], w: &[[f32; C1]; 3], x: [f32; 3]);

    /// `feat += max(px + bias, 0)`.
    fn bias_relu_add(feat: &mut [f32; C4], px: &[f32; C4], bias: &[f32; C4]);

    /// Whether some value of the three 8-value slices is neither +0 nor −0
    /// (NaN included).
    fn any_nonzero(a: &[f32; 8], b: &[f32; 8], c: &[f32; 8]) -> bool;
}

/// `a·b + c`, fused when `FMA`.
#[inline(always)]
fn madd<const FMA: bool>(a: f32, b: f32, c: f32) -> f32 {
    if FMA { a.mul_add(b, c) } else { a * b + c }
}

/// The plain-Rust loops, fused multiply-adds in the tiles when `FMA`.
pub(crate) struct Scalar<const FMA: bool>;

/// Separate multiply and add (see the module docs).
pub(crate) type Portable = Scalar<false>;
/// Fused multiply-adds in the tiles (see the module docs).
#[cfg_attr(
    not(target_arch = "x86_64"),
    allow(
        dead_code,
        reason = "the x86_64 AVX2 path; elsewhere the tests' reference"
    )
)]
pub(crate) type Fused = Scalar<true>;

impl<const FMA: bool> Kernels for Scalar<FMA> {
    #[inline(always)]
    fn conv_tile<const CIN: usize>(
        pad: &[f32],
        base: usize,
        taps: &[usize],
        wt: &[[f32; TILE_C]],
    ) -> Option<Tile> {
        let mut acc = [[0f32; TILE_C]; TILE_P];
        for (w, &off) in wt.iter().zip(taps) {
            // The tap's value for the tile's pixels, `CIN` apart.
            let a = pad.get(base + off..base + off + (TILE_P - 1) * CIN + 1)?;
            for (p, accp) in acc.iter_mut().enumerate() {
                let ap = a[p * CIN];
                for (s, &wj) in accp.iter_mut().zip(w) {
                    *s = madd::<FMA>(ap, wj, *s);
                }
            }
        }
        Some(acc)
    }

    #[inline(always)]
    fn pool_relu(d: &mut [f32], s: [&[f32]; 4]) {
        let [a0, a1, b0, b1] = s;
        let z = a0.iter().zip(a1).zip(b0.iter().zip(b1));
        for (d, ((&v0, &v1), (&v2, &v3))) in d.iter_mut().zip(z) {
            *d = v0.max(v1).max(v2.max(v3)).max(0.0);
        }
    }

    #[inline(always)]
    fn pool_bias_relu(d: &mut [f32], s: [&[f32]; 4], bias: &[f32]) {
        let [a0, a1, b0, b1] = s;
        let z = a0.iter().zip(a1).zip(b0.iter().zip(b1));
        for ((d, ((&v0, &v1), (&v2, &v3))), &bc) in d.iter_mut().zip(z).zip(bias) {
            *d = (v0.max(v1).max(v2.max(v3)) + bc).max(0.0);
        }
    }

    #[inline(always)]
    fn scatter(acc: &mut [f32; C1], w: &[[f32; C1]; 3], x: [f32; 3]) {
        for (((a, w0), w1), w2) in acc.iter_mut().zip(&w[0]).zip(&w[1]).zip(&w[2]) {
            *a += w0 * x[0] + w1 * x[1] + w2 * x[2];
        }
    }

    #[inline(always)]
    fn bias_relu_add(feat: &mut [f32; C4], px: &[f32; C4], bias: &[f32; C4]) {
        for ((f, &v), &bc) in feat.iter_mut().zip(px).zip(bias) {
            *f += (v + bc).max(0.0);
        }
    }

    #[inline(always)]
    fn any_nonzero(a: &[f32; 8], b: &[f32; 8], c: &[f32; 8]) -> bool {
        // The OR of the bits without the sign.
        let bits = a.iter().zip(b).zip(c).fold(0u32, |m, ((&x, &y), &z)| {
            m | x.to_bits() | y.to_bits() | z.to_bits()
        });
        bits & 0x7fff_ffff != 0
    }
}

#[cfg(all(target_arch = "aarch64", target_feature = "neon"))]
pub(crate) use neon::Neon;

#[cfg(all(target_arch = "aarch64", target_feature = "neon"))]
mod neon;
