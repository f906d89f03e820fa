//! Smooth, seeded 3D noise displacing the tunnel wall radially.

use noise::{NoiseFn, Perlin};

/// Seeded wall noise in [−1, 1]: two octaves of Perlin noise, blobs of about 1.5·R (which
/// pinch the whole section: the narrow spots) plus bumps of about 0.5·R.
pub struct WallNoise {
    coarse: Perlin,
    fine: Perlin,
    coarse_freq: f64,
    fine_freq: f64,
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl WallNoise {
    /// Noise for a tunnel of nominal radius `radius_m` from `seed`.
    pub fn new(seed: u64, radius_m: f64) -> WallNoise {
        let a = splitmix(seed);
        let b = splitmix(a);
        WallNoise {
            coarse: Perlin::new((a >> 32) as u32),
            fine: Perlin::new((b >> 32) as u32),
            coarse_freq: 1.0 / (1.5 * radius_m),
            fine_freq: 1.0 / (0.5 * radius_m),
        }
    }

    /// Noise value at a world point (m), in [−1, 1].
    pub fn at(&self, p: [f64; 3]) -> f64 {
        let c = self.coarse.get([
            p[0] * self.coarse_freq,
            p[1] * self.coarse_freq,
            p[2] * self.coarse_freq,
        ]);
        let f = self.fine.get([
            p[0] * self.fine_freq,
            p[1] * self.fine_freq,
            p[2] * self.fine_freq,
        ]);
        // Perlin values rarely pass ±0.7: the gain makes the peak amplitude reachable.
        (1.6 * (0.7 * c + 0.3 * f)).clamp(-1.0, 1.0)
    }
}
