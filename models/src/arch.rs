//! The yaw CNN's architecture: layer sizes, variable names and the version
//! stamped into every weights manifest.
//!
//! Network (input 3×60×80, output one value):
//! conv 3→8 → ReLU → max-pool 2 → conv 8→16 → ReLU → max-pool 2 →
//! conv 16→32 → ReLU → max-pool 2 → conv 32→64 → ReLU → global average pool →
//! linear 64→32 → ReLU → 32→16 → ReLU → 16→8 → ReLU → 8→1.
//! Every convolution is 3×3 with padding 1; pooling floors (15 rows → 7).
//!
//! The network sees `image[c] * input_scale[c]` and its output `y` is a
//! normalised yaw: ψd = `y * output_scale_rad` (see [`Normalisation`]).

use serde::{Deserialize, Serialize};
use tunnel_tasks::raster::{IMAGE_CHANNELS, IMAGE_HEIGHT, IMAGE_WIDTH};

/// Architecture version written to and required from every weights manifest;
/// bump it whenever a layer, a name or the meaning of the output changes.
pub const ARCH_VERSION: u32 = 1;

/// Channels in and out of each convolution, input first.
pub const CONV_CHANNELS: [usize; 5] = [IMAGE_CHANNELS, 8, 16, 32, 64];

/// Widths of the fully connected layers, input first.
pub const MLP_WIDTHS: [usize; 5] = [64, 32, 16, 8, 1];

/// Variable-name prefixes of the four convolutions (`c1.weight`, `c1.bias`, ...).
pub const CONV_NAMES: [&str; 4] = ["c1", "c2", "c3", "c4"];

/// Variable-name prefixes of the four linear layers (`l1.weight`, ...).
pub const LINEAR_NAMES: [&str; 4] = ["l1", "l2", "l3", "l4"];

/// Height and width (pixels) of the input of each convolution.
pub const CONV_INPUT_HW: [(usize, usize); 4] = [
    (IMAGE_HEIGHT, IMAGE_WIDTH),
    (IMAGE_HEIGHT / 2, IMAGE_WIDTH / 2),
    (IMAGE_HEIGHT / 4, IMAGE_WIDTH / 4),
    (IMAGE_HEIGHT / 8, IMAGE_WIDTH / 8),
];

/// Number of trainable parameters (27,281).
pub const PARAM_COUNT: usize = {
    let mut n = 0;
    let mut i = 0;
    while i < 4 {
        n += CONV_CHANNELS[i + 1] * (CONV_CHANNELS[i] * 9 + 1);
        n += MLP_WIDTHS[i + 1] * (MLP_WIDTHS[i] + 1);
        i += 1;
    }
    n
};

/// The shape of every variable, by name: conv weights are `(out, in, 3, 3)`
/// (PyTorch/candle layout), linear weights `(out, in)`, biases `(out,)`.
pub fn var_shapes() -> Vec<(String, Vec<usize>)> {
    let mut v = Vec::with_capacity(16);
    for (i, name) in CONV_NAMES.iter().enumerate() {
        let (cin, cout) = (CONV_CHANNELS[i], CONV_CHANNELS[i + 1]);
        v.push((format!("{name}.weight"), vec![cout, cin, 3, 3]));
        v.push((format!("{name}.bias"), vec![cout]));
    }
    for (i, name) in LINEAR_NAMES.iter().enumerate() {
        let (fin, fout) = (MLP_WIDTHS[i], MLP_WIDTHS[i + 1]);
        v.push((format!("{name}.weight"), vec![fout, fin]));
        v.push((format!("{name}.bias"), vec![fout]));
    }
    v
}

/// Input and output scaling around the network, stored in the manifest.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    /// Per-channel factor applied to the raster image before the first
    /// convolution (a pure scale keeps empty pixels at zero).
    pub input_scale: [f32; IMAGE_CHANNELS],
    /// ψd in radians per unit of network output (labels are divided by it).
    pub output_scale_rad: f32,
}

impl Default for Normalisation {
    /// Unit input scale; output scaled so ±40° maps to ±1.
    fn default() -> Self {
        Self {
            input_scale: [1.0; IMAGE_CHANNELS],
            output_scale_rad: 40.0_f32.to_radians(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_count_matches_the_notes() {
        assert_eq!(PARAM_COUNT, 27_281);
        let from_shapes: usize = var_shapes()
            .iter()
            .map(|(_, s)| s.iter().product::<usize>())
            .sum();
        assert_eq!(from_shapes, PARAM_COUNT);
    }

    #[test]
    fn last_conv_is_seven_by_ten() {
        assert_eq!(CONV_INPUT_HW[3], (7, 10));
    }
}
